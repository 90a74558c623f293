"""The adam route of `make bench`: eq. (15) composed from adam-robotics' CasADi dynamics.

adam (``adam.casadi.KinDynComputations``) turns a URDF into CasADi Functions of the mass
matrix, the bias force, the frame Jacobian and J̇; this is what a CasADi user would pick
instead of impgen. ``adam_law`` composes the same law as impgen (DESIGN.md, eq. 15
regrouped; for n > 6 the dynamically consistent form with the spec's null-space posture
impedance, as bench/straightforward.py) from those Functions, and bench/run.py generates C
from it with CasADi's own code generator, compiled and timed like the other routes.

How adam's model is made to agree with impgen's:

- adam models a floating base: its matrices have 6 + n rows, the first 6 the base's. The
  base is held still (zero base velocity) and only the joint blocks are used: I = M[6:, 6:],
  h = bias[6:], J = J[:, 6:], G = J̇[:, 6:]·qd;
- frames: the MIXED representation (adam's default), whose frame velocity is the frame
  origin's linear velocity and the angular velocity, both in the world axes: with the
  world put at the spec's base frame (the root link's transform ``H`` is the inverse of
  the base's placement in the root, the identity where the base is the root), that is
  impgen's base-frame geometric J, and J̇·qd is the classical end-point acceleration G;
  gravity is the spec's, in the base frame;
- the Panda's fingers: adam treats a movable joint left out of its joint list as fixed at
  zero and keeps the links below it, where impgen drops links below movable joints off
  the base→tip chain (impgen/spec/urdf.py). ``chain_urdf`` removes those subtrees from the URDF
  text before adam reads it, so both carry the same masses;
- friction: adam computes none; V(qd) = damping·qd + friction·tanh(qd/ε) from the URDF's
  ``<dynamics>`` (read with urdf_parser_py, adam's own URDF reader) with impgen's ε;
- the orientation error is the rotation vector of R0·Rᵀ from the matrix (angle by atan2,
  a series near zero). liecasadi's ``SO3.from_matrix`` is not used for it: it takes every
  quaternion component from its own square root, which loses half the digits where a
  component is small (about 1e-8 in double).
"""

import xml.etree.ElementTree as ET

import casadi as cs
import numpy as np

COULOMB_EPS_DEFAULT = 0.01  # rad/s, impgen's default (impgen/spec/read.py)


def chain_urdf(urdf_text, base, tip):
    """The URDF text without the subtrees hanging below movable joints off the base→tip
    chain (the Panda's fingers); returns (text, names of the joints removed)."""
    root = ET.fromstring(urdf_text)
    joints = root.findall("joint")
    parent_of = {j.find("child").get("link"): j for j in joints}
    chain, link = set(), tip
    while link != base:
        if link not in parent_of:
            raise ValueError(f"no chain from {base!r} to {tip!r} in the URDF")
        joint = parent_of[link]
        chain.add(joint.get("name"))
        link = joint.find("parent").get("link")
    children = {}
    for j in joints:
        children.setdefault(j.find("parent").get("link"), []).append(j)
    removed_joints, removed_links = [], set()

    def drop(link_name):
        removed_links.add(link_name)
        for j in children.get(link_name, []):
            removed_joints.append(j)
            drop(j.find("child").get("link"))

    for j in joints:
        if j.get("type") != "fixed" and j.get("name") not in chain:
            if j in removed_joints:
                continue
            removed_joints.append(j)
            drop(j.find("child").get("link"))
    for j in removed_joints:
        root.remove(j)
    for element in root.findall("link"):
        if element.get("name") in removed_links:
            root.remove(element)
    moved = [j.get("name") for j in removed_joints if j.get("type") != "fixed"]
    return ET.tostring(root, encoding="unicode"), moved


def _friction(urdf_text, names):
    """(viscous, Coulomb) per joint of ``names`` from the URDF's <dynamics> (0 if absent)."""
    from urdf_parser_py.urdf import URDF

    robot = URDF.from_xml_string(urdf_text)
    by_name = {j.name: j for j in robot.joints}
    visc, coul = [], []
    for name in names:
        dyn = by_name[name].dynamics
        visc.append(float(dyn.damping or 0.0) if dyn is not None else 0.0)
        coul.append(float(dyn.friction or 0.0) if dyn is not None else 0.0)
    return np.array(visc), np.array(coul)


def _rotation_of(u):
    """Rotation matrix of the unit quaternion u = (w, x, y, z) (written here, not imported
    from impgen.law.task: the peer shares no code with the law its torques are compared
    with)."""
    w, x, y, z = u[0], u[1], u[2], u[3]
    return cs.vertcat(
        cs.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        cs.horzcat(2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        cs.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def _rotation_vector(E):
    """Rotation vector (axis·angle, 3×1) of the rotation matrix E, angle below π."""
    vee = cs.vertcat(E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1])
    s2 = cs.norm_2(vee)                    # 2·sin(angle)
    angle = cs.atan2(s2, cs.trace(E) - 1)  # atan2(2 sin, 2 cos)
    return cs.if_else(s2 > 1e-6, angle / s2, 0.5 + s2 * s2 / 48) * vee


def adam_law(urdf_text, base, tip, joint_names, gravity, gains, runtime, null_space=None,
             coulomb_eps=COULOMB_EPS_DEFAULT):
    """eq. (15) from adam's CasADi Functions, with the impedance law's inputs.

    ``joint_names``: the n chain joints in impgen's order; ``gravity`` (3) in the base frame;
    ``gains``: constant "M", "B", "K" (m×m); ``runtime``: the names of those passed as
    run-time inputs instead (m·m each, row-major, after f_int); ``null_space``: (K_n, B_n,
    q_rest) for n > 6 or None. Returns (casadi.Function q, qd, x0, v0, f_int[, M, B, K] ->
    tau, the joints removed from the URDF).
    """
    from adam.casadi import KinDynComputations
    from adam.core.constants import Representations

    from urdf_parser_py.xml_reflection import core

    text, removed = chain_urdf(urdf_text, base, tip)
    n, m = len(joint_names), 6
    # urdf_parser_py (adam's URDF reader) prints a line for every attribute it does not
    # model (the Panda's <dynamics K mu_coulomb ...>, 21 lines); none of them is used here
    core.on_error = lambda message: None
    kd = KinDynComputations(text, list(joint_names), gravity=np.r_[np.asarray(gravity, float),
                                                                  np.zeros(3)])
    kd.set_frame_velocity_representation(Representations.MIXED_REPRESENTATION)
    q, qd = cs.SX.sym("q", n), cs.SX.sym("qd", n)
    x0, v0, f = cs.SX.sym("x0", 7), cs.SX.sym("v0", m), cs.SX.sym("f_int", m)
    ins, names = [q, qd, x0, v0, f], ["q", "qd", "x0", "v0", "f_int"]
    K = {}
    for key in ("M", "B", "K"):
        if key in runtime:
            sym = cs.SX.sym(key, m * m)
            ins.append(sym)
            names.append(key)
            K[key] = cs.reshape(sym, m, m).T
        else:
            K[key] = cs.SX(cs.DM(np.asarray(gains[key], float)))
    # the root link's pose in the world = base frame: the inverse of the base in the root
    base_in_root = np.array(kd.forward_kinematics_fun(base)(np.eye(4), np.zeros(n)))
    H = cs.DM(np.linalg.inv(base_in_root))
    zero6 = cs.DM.zeros(6)
    T = kd.forward_kinematics_fun(tip)(H, q)
    p, R = T[:3, 3], T[:3, :3]
    J = kd.jacobian_fun(tip)(H, q)[:, 6:]
    G = cs.mtimes(kd.jacobian_dot_fun(tip)(H, q, zero6, qd)[:, 6:], qd)
    inertia = kd.mass_matrix_fun()(H, q)[6:, 6:]
    visc, coul = _friction(text, joint_names)  # the stripped text: no XML declaration
    h = (kd.bias_force_fun()(H, q, zero6, qd)[6:] + cs.DM(visc) * qd
         + cs.DM(coul) * cs.tanh(qd / coulomb_eps))
    quat = x0[3:7] / cs.norm_2(x0[3:7])
    e = cs.vertcat(x0[:3] - p, _rotation_vector(cs.mtimes(_rotation_of(quat), R.T)))
    a = cs.solve(K["M"], cs.mtimes(K["K"], e) + cs.mtimes(K["B"], v0 - cs.mtimes(J, qd)) + f)
    if n == m:
        tau = cs.mtimes(inertia, cs.solve(J, a - G)) + h - cs.mtimes(J.T, f)
    else:
        tau0 = cs.SX.zeros(n, 1)
        if null_space is not None:
            Kn, Bn, q_rest = (cs.DM(np.asarray(x, float)) for x in null_space)
            tau0 = cs.mtimes(Kn, q_rest - q) - cs.mtimes(Bn, qd)
        YJt = cs.solve(inertia, J.T)
        lam = cs.solve(cs.mtimes(J, YJt), a - G - cs.mtimes(J, cs.solve(inertia, tau0)))
        tau = cs.mtimes(J.T, lam) + h - cs.mtimes(J.T, f) + tau0
    return cs.Function("adam", ins, [tau], names, ["tau"], {"cse": True}), removed
