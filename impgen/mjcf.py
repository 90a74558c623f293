"""MuJoCo model (MJCF) of an impgen :class:`~impgen.model.Model`, and the closed loop with
MuJoCo as the plant: an independent check of eq. (14) that shares no code with impgen's
dynamics or its reference.

The MJCF is written from the Model's data only: one body per joint, placed by the joint
origin (a transform from the parent link frame; the body frame is the link frame, after
the joint motion, as in :mod:`impgen.model`), a hinge or slide joint at the body origin
along the Model's axis, an inertial (mass, centre of mass, full inertia about it in link
axes), a site ``tool`` at the tool frame, the spec's gravity, RK4. No geoms (so no contacts;
contacts are also disabled), joint limits off, no armature, joint ``damping`` = the viscous
friction; Coulomb friction ``f_c·tanh(qd/ε)`` is applied through ``qfrc_applied``.

Massless links: MuJoCo refuses a moving body whose mass or any principal moment of inertia
is below 1e-15 (``mjMINVAL``). :func:`realisable` raises such values to a floor,
``MASS_FLOOR`` (relative to the arm's total mass) and ``INERTIA_FLOOR`` (relative to the
largest principal moment of any link), which changes I(q) by about 1e-9 of its size; the
MJCF describes ``realisable(model)``, and the tests compare MuJoCo with the reference on
that same model (exact), and bound its difference from the original.
"""

import dataclasses
from xml.sax.saxutils import quoteattr

import numpy as np

from .contracts import JointKind
from .errors import ImpgenError

__all__ = ["MASS_FLOOR", "INERTIA_FLOOR", "realisable", "to_mjcf", "load_model",
           "mass_matrix", "bias", "tool_pose", "run_closed_loop"]

MASS_FLOOR = 1e-9  # × total mass, kg
INERTIA_FLOOR = 1e-9  # × largest principal moment of any link, kg·m²
_MIN = 1e-14  # absolute floors stay above MuJoCo's mjMINVAL (1e-15)


def _mujoco():
    try:
        import mujoco
    except ImportError:
        raise ImpgenError("the MuJoCo plant needs the 'mujoco' package "
                          "(pip install mujoco)") from None
    return mujoco


def realisable(model):
    """``model`` with every mass at least ``MASS_FLOOR`` × the total mass and every principal
    moment of inertia at least ``INERTIA_FLOOR`` × the largest one (links already above the
    floors are returned unchanged, bit for bit)."""
    total = sum(b.mass for b in model.bodies)
    biggest = max(np.linalg.eigvalsh(b.inertia)[-1] for b in model.bodies)
    m_floor = max(MASS_FLOOR * total, _MIN)
    i_floor = max(INERTIA_FLOOR * max(biggest, total * 1e-4), _MIN)
    bodies = []
    for b in model.bodies:
        mass, inertia = b.mass, b.inertia
        if mass < m_floor:
            mass = m_floor
        lam, vec = np.linalg.eigh(inertia)
        if lam[0] < i_floor:
            inertia = vec @ np.diag(np.maximum(lam, i_floor)) @ vec.T
            inertia = 0.5 * (inertia + inertia.T)
            inertia.setflags(write=False)
        bodies.append(dataclasses.replace(b, mass=float(mass), inertia=inertia))
    return dataclasses.replace(model, bodies=tuple(bodies))


def _num(values):
    return " ".join(repr(float(v)) for v in np.ravel(values))


def _quat(rot):
    mujoco = _mujoco()
    out = np.zeros(4)
    mujoco.mju_mat2Quat(out, np.ascontiguousarray(rot, dtype=float).ravel())
    return out


def to_mjcf(model, timestep=1e-3):
    """MJCF text of ``realisable(model)`` with an RK4 step of ``timestep`` s."""
    model = realisable(model)
    out = [f"<mujoco model={quoteattr(model.name)}>",
           '  <compiler angle="radian" inertiafromgeom="false" autolimits="false"/>',
           f'  <option timestep="{float(timestep)!r}" integrator="RK4" '
           f'gravity="{_num(model.gravity)}">',
           '    <flag contact="disable"/>',
           "  </option>",
           "  <worldbody>"]
    depth = 2
    for b in model.bodies:
        pad = "  " * depth
        out.append(f"{pad}<body name={quoteattr('link_' + b.name)} "
                   f'pos="{_num(b.origin[:3, 3])}" quat="{_num(_quat(b.origin[:3, :3]))}">')
        kind = "hinge" if b.kind is JointKind.REVOLUTE else "slide"
        out.append(f"{pad}  <joint name={quoteattr(b.name)} type=\"{kind}\" pos=\"0 0 0\" "
                   f'axis="{_num(b.axis)}" damping="{float(b.viscous)!r}" limited="false" '
                   'armature="0" frictionloss="0"/>')
        I = b.inertia
        full = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
        out.append(f'{pad}  <inertial pos="{_num(b.com)}" mass="{float(b.mass)!r}" '
                   f'fullinertia="{_num(full)}"/>')
        depth += 1
    pad = "  " * depth
    out.append(f'{pad}<site name="tool" pos="{_num(model.tool[:3, 3])}" '
               f'quat="{_num(_quat(model.tool[:3, :3]))}"/>')
    for d in range(depth - 1, 1, -1):
        out.append("  " * d + "</body>")
    out += ["  </worldbody>", "</mujoco>", ""]
    return "\n".join(out)


def load_model(model, timestep=1e-3):
    """The compiled ``mujoco.MjModel`` of :func:`to_mjcf`."""
    return _mujoco().MjModel.from_xml_string(to_mjcf(model, timestep))


def _state(mj, q, qd=None):
    mujoco = _mujoco()
    d = mujoco.MjData(mj)
    d.qpos[:] = q
    d.qvel[:] = 0.0 if qd is None else qd
    mujoco.mj_forward(mj, d)
    return d


def mass_matrix(mj, q):
    """MuJoCo's joint-space inertia (n×n) at q (``mj_fullM``)."""
    d = _state(mj, q)
    out = np.zeros((mj.nv, mj.nv))
    mujoco = _mujoco()
    if hasattr(d, "qM"):  # MuJoCo < 3.4: mj_fullM(m, dst, qM)
        mujoco.mj_fullM(mj, out, d.qM)
    else:
        mujoco.mj_fullM(mj, d, out)
    return out


def bias(mj, q, qd):
    """MuJoCo's ``qfrc_bias`` (n,): Coriolis, centrifugal and gravity torques C + S."""
    return _state(mj, q, qd).qfrc_bias.copy()


def tool_pose(mj, q):
    """Tool site position (3,) and orientation (3×3), base frame, from MuJoCo."""
    d = _state(mj, q)
    site = mj.site("tool").id
    return d.site_xpos[site].copy(), d.site_xmat[site].reshape(3, 3).copy()


def run_closed_loop(S, law, rec, progress=None):
    """The closed loop with MuJoCo as the plant (called by :func:`impgen.simulate.simulate`).

    MuJoCo steps the arm with RK4 at ``S.h``; every control period (``S.substeps`` MuJoCo
    steps) the generated C law gets ``qpos``, ``qvel`` and the environment wrench measured
    at the MuJoCo tool site, and its torque is held in ``qfrc_applied``. The environment
    wrench (through ``mj_applyFT`` at the site) and Coulomb friction are physics, so a
    control callback re-evaluates them at every RK4 stage. Returns (rec, p (N, 3),
    R (N, 3, 3)), the tool pose read from MuJoCo.
    """
    mujoco = _mujoco()
    from .simulate import _Fast, _lift

    model, sc = S.model, S.scenario
    mj = load_model(model, S.h)
    d = mujoco.MjData(mj)
    d.qpos[:], d.qvel[:] = sc.q_init, 0.0
    site = mj.site("tool").id
    body = int(mj.site_bodyid[site])
    P = _lift(model.task)
    force = _Fast(sc.force)
    fc = np.array([b.coulomb for b in model.bodies])
    eps = np.array([b.eps for b in model.bodies])
    held = np.zeros(mj.nv)
    vel = np.zeros(6)
    errors = []

    def environment(m, data):
        mujoco.mj_objectVelocity(m, data, mujoco.mjtObj.mjOBJ_SITE, site, vel, 0)
        twist = np.concatenate([vel[3:], vel[:3]])  # MuJoCo gives (ω, v)
        return force(data.time, data.site_xpos[site], twist)[0]

    def callback(m, data):
        try:
            w = P @ environment(m, data)
            qfrc = np.zeros(m.nv)
            mujoco.mj_applyFT(m, data, w[:3].copy(), w[3:].copy(),
                              data.site_xpos[site].copy(), body, qfrc)
            data.qfrc_applied[:] = held + qfrc - fc * np.tanh(data.qvel / eps)
        except Exception as exc:  # surfaced after the step; MuJoCo cannot propagate it
            errors.append(exc)

    N = len(rec.t)
    p, R = np.zeros((N, 3)), np.zeros((N, 3, 3))
    period = 1.0 / S.rate
    mujoco.set_mjcb_control(callback)
    try:
        for k in range(N):
            t = k * period
            d.time = t
            mujoco.mj_forward(mj, d)  # kinematics and velocities of the current state
            f = environment(mj, d)
            tau, status = law(d.qpos.copy(), d.qvel.copy(), sc.x0(t), sc.v0(t), f)
            rec.seen(status)
            rec.row(k, t, d.qpos, d.qvel, tau, status, f)
            p[k], R[k] = d.site_xpos[site], d.site_xmat[site].reshape(3, 3)
            held[:] = tau
            if k < N - 1:
                for _ in range(S.substeps):
                    mujoco.mj_step(mj, d)
            if errors:
                raise errors[0]
            if progress and k % 20 == 0:
                progress(k / (N - 1))
    finally:
        mujoco.set_mjcb_control(None)
    return rec, p, R
