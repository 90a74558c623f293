"""MuJoCo model (MJCF) of an impgen :class:`~impgen.arm.model.Model`, and MuJoCo as a plant of
the closed loop (:mod:`impgen.sim.plant`): an independent check of eq. (14) that shares no
code with impgen's dynamics or its reference.

The MJCF is written from the Model's data only: one body per joint, placed by the joint
origin (a transform from the parent link frame; the body frame is the link frame, after
the joint motion, as in :mod:`impgen.arm.model`), a hinge or slide joint at the body origin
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

from ..contracts import JointKind
from ..errors import ImpgenError
from .fast import Fast
from .integrate import ROS_D, rk4, ros2
from .taskspace import lift

__all__ = ["MASS_FLOOR", "INERTIA_FLOOR", "realisable", "to_mjcf", "load_model",
           "mass_matrix", "bias", "tool_pose", "MujocoPlant"]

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


class MujocoPlant:
    """MuJoCo's dynamics as the plant (the interface of :mod:`impgen.sim.plant`).

    The state is (qpos, qvel). At every stage of the run's integrator (RK4, or the ros2
    W-method with MuJoCo's own mass matrix) the held torque, the environment wrench (applied
    at the tool site through ``mj_applyFT``) and Coulomb friction ``f_c·tanh(qd/ε)`` go into
    ``qfrc_applied`` explicitly and ``mj_forward`` gives qacc; joint damping is MuJoCo's
    passive force. No process-wide ``mjcb_control`` callback is installed: ``mj_step`` with
    a fixed ``qfrc_applied`` would hold the environment and friction over a whole step,
    while they must follow the state within it. For hinge and slide joints this is the
    scheme of MuJoCo's own RK4 (``integrator="RK4"`` in the MJCF).
    """

    name = "mujoco"

    def __init__(self, model, scenario, stepping, substeps):
        self._mj = _mujoco()
        self.model, self.n = model, model.n
        self.stepping, self.substeps = stepping, substeps
        self.mj = load_model(model, stepping.h)
        self.data = self._mj.MjData(self.mj)
        self.site = self.mj.site("tool").id
        self.body = int(self.mj.site_bodyid[self.site])
        self.P = lift(model.task)
        self.force = Fast(scenario.force)
        self.fc = np.array([b.coulomb for b in model.bodies])
        self.eps = np.array([b.eps for b in model.bodies])
        self.viscous = np.array([b.viscous for b in model.bodies])

    def _at(self, t, x):
        d = self.data
        d.time, d.qpos[:], d.qvel[:] = t, x[:self.n], x[self.n:]
        self._mj.mj_forward(self.mj, d)  # kinematics and velocities of this state
        return d

    def _wrench(self, d):
        vel = np.zeros(6)
        self._mj.mj_objectVelocity(self.mj, d, self._mj.mjtObj.mjOBJ_SITE, self.site, vel, 0)
        twist = np.concatenate([vel[3:], vel[:3]])  # MuJoCo gives (ω, v)
        return self.force(d.time, d.site_xpos[self.site], twist)[0]

    def start(self, q_init):
        return np.concatenate([q_init, np.zeros(self.n)])

    def sense(self, t, x):
        return self._wrench(self._at(t, x))

    def derivative(self, t, x, tau, f=None):
        """(qvel, qacc) with ``tau`` held and the environment and friction at (t, x)."""
        d = self._at(t, x)
        w = self.P @ self._wrench(d)
        qfrc = np.zeros(self.mj.nv)
        self._mj.mj_applyFT(self.mj, d, w[:3].copy(), w[3:].copy(),
                            d.site_xpos[self.site].copy(), self.body, qfrc)
        d.qfrc_applied[:] = tau + qfrc - self.fc * np.tanh(d.qvel / self.eps)
        self._mj.mj_forward(self.mj, d)
        return np.concatenate([d.qvel, d.qacc])

    def advance(self, t, x, tau):
        h, n = self.stepping.h, self.n

        def f(tt, y):
            return self.derivative(tt, y, tau)

        for i in range(self.substeps):
            ti = t + i * h
            if self.stepping.method == "rk4":
                x = rk4(f, ti, x, h)
            else:
                hd = h * ROS_D
                Iq = mass_matrix(self.mj, x[:n])
                th = np.tanh(x[n:] / self.eps)
                A = Iq + np.diag(hd * (self.viscous + self.fc / self.eps * (1 - th * th)))

                def wsolve(r):
                    kv = np.linalg.solve(A, Iq @ r[n:])
                    return np.concatenate([r[:n] + hd * kv, kv])

                x = ros2(f, wsolve, ti, x, h)
        self.data.qfrc_applied[:] = 0.0
        return x

    def tool(self, x):
        d = self._at(0.0, x)
        return d.site_xpos[self.site].copy(), d.site_xmat[self.site].reshape(3, 3).copy()
