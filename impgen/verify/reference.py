"""Independent numeric reference for every quantity impgen generates (numpy, float64, SI).

This is the standard the symbolic CasADi path is tested against, so it deliberately uses
different algorithms from recursive Newton–Euler / CRBA: geometric Jacobians built column by
column, the joint-space inertia summed link by link from link Jacobians, its derivative taken
analytically from the column formulas, and Coriolis torques from Christoffel symbols of the
first kind. Nothing here uses finite differences, CasADi, ``impgen.arm.dynamics`` or
``impgen.law``; functions take an :class:`impgen.arm.model.Model` and import nothing from impgen
but :mod:`impgen.verify.refexpr`, its own interpreter of the impedance expressions (nonlinear K[·],
B[·] and command-dependent matrices, with exact forward-mode derivatives). It keeps its own
tables of task rows, joint kinds and status codes on purpose, rather than asking
:mod:`impgen.contracts`: a shared table would be checked against itself.

Conventions (docs/conventions.md): everything is in the base frame unless said; joint
``j``'s axis ``z_j`` and origin ``o_j`` are fixed in link ``j − 1`` (the base for ``j = 0``); the plant
is eq. (14) ``I·qdd + C + V + S = tau + Jᵀ·F_int`` with ``F_int`` the wrench of the
environment on the end-point.

The laws take ``(model, params, q, qd, x0, v0, f_int, c=None)``. ``params`` is a dict or an
object with attributes, for a spec for example::

    params = SimpleNamespace(M=imp.M, B=imp.B, K=imp.K, runtime=imp.runtime,  # imp = spec.impedance
                             commands=spec.commands, null_space=spec.null_space,
                             gravity_compensation=spec.gravity_compensation,
                             singular_threshold=spec.singular_threshold, hold_damping=D)
    tau, status = reference.impedance(model, params, q, qd, x0, v0, f_int, c=c)

(a run-time matrix in place of its None), where

- ``K``, ``B``, ``M``: an m×m array (compile-time or run-time; m² numbers row-major, as the
  C takes them, are read as m×m), or for K and B an object with
  ``kind`` and ``exprs`` (impgen.spec.description.Nonlinear; each expression a string or has
  ``.text``): "potential" P(e) (F_K = ∂P/∂e), "dissipation" D(de) (F_B = ∂D/∂de), "force"
  (m expressions F_K(e) or F_B(de)) or "matrix" (m×m row-major expressions of the commands:
  F_K = K(c)·e, F_B = B(c)·de). M may be a "matrix" form too.
- ``commands``: the command set, objects with ``name``, ``default``, ``low``, ``high`` (None:
  open side), in the order of ``c``; absent or () for a spec without commands.
- ``runtime``: names among "M", "B", "K" passed at run time; those are checked as the C
  checks them (status BAD_IMPEDANCE); absent: no check.
- ``gravity_compensation``, ``null_space``, ``singular_threshold``, ``hold_damping``.
- ``torque_limits``: n positive numbers (N·m or N), or absent/None. Every torque a law
  returns (its own, the hold, the singular fallback) is clipped to ±limit; an OK status
  becomes SATURATED where a component was clipped, the others stay.
- ``joint_limit_potential``: an object with ``margin``, ``gain``, ``lower``, ``upper`` (n
  numbers each) and ``null_space_only`` (impgen.spec.description.JointLimitPotential), or
  absent/None. Every law's torque (the singular fallback's too, not the hold) gets
  :func:`joint_limit_torque`.

``c`` (len(commands),) is the command vector; None means the commands' defaults. A law reads
``c`` only when one of its K, B, M (stiffness: K; damping: B; the others all they use) names
a command; then it checks every entry: NaN/inf gives NONFINITE_INPUT, one outside its
[low, high] BAD_COMMAND. Statuses rank NONFINITE_INPUT, BAD_QUATERNION, ORIENTATION_FLIP,
BAD_COMMAND, BAD_IMPEDANCE, SINGULAR (impedance only), then NONFINITE_OUTPUT, then
SATURATED.
:func:`stiffness_force`, :func:`damping_force`, :func:`local_stiffness`,
:func:`local_damping` and :func:`target_energy` evaluate the target impedance alone.
"""

import math

import numpy as np

from . import refexpr

__all__ = [
    "link_frames", "tool_frame", "task_x", "jacobian", "jdot_qd", "mass_matrix",
    "mass_matrix_dq", "coriolis_matrix", "bias", "gravity_torque", "friction",
    "forward_dynamics", "task_error", "stiffness", "damping", "stiffness_damping",
    "impedance", "stiffness_force", "damping_force", "local_stiffness", "local_damping",
    "target_energy", "joint_limit_energy", "joint_limit_torque", "STATUS_OK", "STATUS_NONFINITE_INPUT", "STATUS_BAD_QUATERNION",
    "STATUS_ORIENTATION_FLIP", "STATUS_SINGULAR", "STATUS_NONFINITE_OUTPUT",
    "STATUS_BAD_IMPEDANCE", "STATUS_BAD_COMMAND", "STATUS_SATURATED", "STATUS_MEANINGS",
]

STATUS_OK = 0
STATUS_NONFINITE_INPUT = 1
STATUS_BAD_QUATERNION = 2
STATUS_ORIENTATION_FLIP = 3
STATUS_SINGULAR = 4
STATUS_NONFINITE_OUTPUT = 5
STATUS_BAD_IMPEDANCE = 6
STATUS_BAD_COMMAND = 7
STATUS_SATURATED = 8
STATUS_MEANINGS = {
    STATUS_OK: "ok",
    STATUS_NONFINITE_INPUT: "an input is NaN or infinite; tau = hold (0 if q or qd is not)",
    STATUS_BAD_QUATERNION: "desired quaternion norm differs from 1 by more than 1e-3; tau = hold",
    STATUS_ORIENTATION_FLIP: "orientation error within 1e-3 rad of 180 degrees; tau = hold",
    STATUS_SINGULAR: "Jacobian near singular; tau = stiffness + damping + C + V + S",
    STATUS_NONFINITE_OUTPUT: "the torque came out NaN or infinite; tau = hold (0 if not finite)",
    STATUS_BAD_IMPEDANCE: "a run-time M, B or K is not symmetric to 1e-5 of its largest "
                          "diagonal entry, M not positive definite or B, K not semidefinite; "
                          "tau = hold",
    STATUS_BAD_COMMAND: "a command is outside its [min, max]; tau = hold",
    STATUS_SATURATED: "ok, but a torque exceeded its limit; tau = the law, clipped",
}
QUATERNION_TOLERANCE = 1e-3  # allowed | ‖quat‖ − 1 |
FLIP_MARGIN = 1e-3  # rad; orientation errors above π − FLIP_MARGIN are flagged
GAIN_TOLERANCE = 1e-5  # run-time M, B, K: asymmetry and indefiniteness allowed, × max A_ii

# rows of the 6-row geometric Jacobian (v, ω) that each task keeps
_ROWS = {"planar": [0, 1], "planar_pose": [0, 1, 5], "position": [0, 1, 2],
         "pose": [0, 1, 2, 3, 4, 5]}


# ---------------------------------------------------------------- kinematics

def _skew(v):
    """3×3 matrix with ``_skew(a) @ b == a × b``."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _motion(body, qi):
    """4×4 joint motion: Rodrigues rotation by ``qi`` rad about, or ``qi`` m along, the axis."""
    t = np.eye(4)
    if body.kind == "revolute":
        k = _skew(body.axis)
        t[:3, :3] += np.sin(qi) * k + (1.0 - np.cos(qi)) * (k @ k)
    else:
        t[:3, 3] = qi * np.asarray(body.axis)
    return t


def link_frames(model, q):
    """Link frames ``T_i = T_{i−1}·origin_i·motion(axis_i, q_i)`` (4×4, base), i = 1..n."""
    frames, t = [], np.eye(4)
    for body, qi in zip(model.bodies, np.asarray(q, dtype=float)):
        t = t @ body.origin @ _motion(body, qi)
        frames.append(t)
    return frames


def tool_frame(model, q):
    """4×4 tool frame in the base frame: ``T_n · model.tool``."""
    return link_frames(model, q)[-1] @ model.tool


def _axes(model, q):
    """Link frames, joint axes ``z`` (n×3, unit, base) and joint origins ``o`` (n×3, m, base)."""
    frames = link_frames(model, q)
    z, o = np.empty((model.n, 3)), np.empty((model.n, 3))
    parent = np.eye(4)
    for j, body in enumerate(model.bodies):
        joint = parent @ body.origin
        z[j], o[j] = joint[:3, :3] @ body.axis, joint[:3, 3]
        parent = frames[j]
    return frames, z, o


def _kinds(model):
    return ["R" if body.kind == "revolute" else "P" for body in model.bodies]


def _point_jacobian(kinds, z, o, p, link):
    """6×n geometric Jacobian (v; ω) of point ``p`` (base) fixed in link ``link`` (0-based,
    −1 = base): column j ≤ link is [z_j × (p − o_j); z_j] (revolute) or [z_j; 0] (prismatic)."""
    jac = np.zeros((6, len(kinds)))
    for j in range(link + 1):
        if kinds[j] == "R":
            jac[:3, j], jac[3:, j] = np.cross(z[j], p - o[j]), z[j]
        else:
            jac[:3, j] = z[j]
    return jac


def _quat_from_rot(r):
    """Unit quaternion (w, x, y, z), w >= 0, of rotation matrix ``r`` (Shepperd's method)."""
    tr = np.trace(r)
    i = int(np.argmax([tr, r[0, 0], r[1, 1], r[2, 2]]))
    if i == 0:
        s = 2.0 * np.sqrt(1.0 + tr)
        quat = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s,
                (r[1, 0] - r[0, 1]) / s]
    elif i == 1:
        s = 2.0 * np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        quat = [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s,
                (r[0, 2] + r[2, 0]) / s]
    elif i == 2:
        s = 2.0 * np.sqrt(1.0 - r[0, 0] + r[1, 1] - r[2, 2])
        quat = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s,
                (r[1, 2] + r[2, 1]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 - r[0, 0] - r[1, 1] + r[2, 2])
        quat = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s,
                0.25 * s]
    quat = np.array(quat)
    quat /= np.linalg.norm(quat)
    return -quat if quat[0] < 0 else quat


def _rot_from_quat(quat):
    """Rotation matrix of the quaternion (w, x, y, z), normalised first."""
    w, x, y, z = np.asarray(quat, dtype=float) / np.linalg.norm(quat)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def task_x(model, q):
    """Task coordinates X = L(q) of the tool frame, base frame (m, rad).

    planar (x, y); planar_pose (x, y, φ) with φ = atan2(R[1,0], R[0,0]); position (x, y, z);
    pose 7 numbers: position then unit quaternion (w, x, y, z) with w >= 0.
    """
    t = tool_frame(model, q)
    p, r = t[:3, 3], t[:3, :3]
    if model.task == "planar":
        return p[:2].copy()
    if model.task == "planar_pose":
        return np.array([p[0], p[1], np.arctan2(r[1, 0], r[0, 0])])
    if model.task == "position":
        return p.copy()
    return np.concatenate([p, _quat_from_rot(r)])


def jacobian(model, q):
    """m×n task Jacobian J(q) (eq. 2), geometric, of the tool point in the base frame.

    Rows: planar (vx, vy); planar_pose (vx, vy, ωz); position v; pose (v, ω).
    Units: m/s per rad/s or per m/s (linear rows), rad/s per joint unit (angular rows).
    """
    _, z, o = _axes(model, q)
    p = tool_frame(model, q)[:3, 3]
    return _point_jacobian(_kinds(model), z, o, p, model.n - 1)[_ROWS[model.task]]


def jdot_qd(model, q, qd):
    """G = J̇(q, qd)·qd (m,), the velocity-product end-point acceleration, base frame.

    Differentiates the column formulas in time: ż_j = ω_{j−1} × z_j, ȯ_j the velocity of
    o_j as a point of link j − 1, ṗ = J_v·qd, so d/dt[z_j × (p − o_j)] =
    ż_j × (p − o_j) + z_j × (ṗ − ȯ_j).  No finite differences.
    """
    qd = np.asarray(qd, dtype=float)
    kinds = _kinds(model)
    _, z, o = _axes(model, q)
    p = tool_frame(model, q)[:3, 3]
    pdot = _point_jacobian(kinds, z, o, p, model.n - 1)[:3] @ qd
    g = np.zeros(6)
    for j in range(model.n):
        parent = _point_jacobian(kinds, z, o, o[j], j - 1) @ qd  # (ȯ_j, ω_{j−1})
        zdot = np.cross(parent[3:], z[j])
        if kinds[j] == "R":
            g[:3] += qd[j] * (np.cross(zdot, p - o[j]) + np.cross(z[j], pdot - parent[:3]))
            g[3:] += qd[j] * zdot
        else:
            g[:3] += qd[j] * zdot
    return g[_ROWS[model.task]]


# ---------------------------------------------------------------- dynamics

def _links(model, q):
    """Per link: (mass, 6×n Jacobian of its centre of mass, 3×3 inertia about it in base
    axes R·I·Rᵀ, com position in base), with the axes ``z`` and origins ``o``."""
    frames, z, o = _axes(model, q)
    kinds, out = _kinds(model), []
    for i, (body, t) in enumerate(zip(model.bodies, frames)):
        r = t[:3, :3]
        pc = r @ body.com + t[:3, 3]
        out.append((body.mass, _point_jacobian(kinds, z, o, pc, i), r @ body.inertia @ r.T, pc))
    return out, z, o


def mass_matrix(model, q):
    """Joint-space inertia I(q) (n×n, SI) of eq. (14), summed link by link:
    I = Σ_i m_i·Jv_iᵀ·Jv_i + Jω_iᵀ·(R_i·I_i·R_iᵀ)·Jω_i, with Jv_i of link i's centre of mass."""
    links, _, _ = _links(model, q)
    return sum(mass * jac[:3].T @ jac[:3] + jac[3:].T @ ine @ jac[3:]
               for mass, jac, ine, _ in links)


def mass_matrix_dq(model, q):
    """∂I/∂q as an (n, n, n) array ``d`` with ``d[k] = ∂I/∂q_k`` (``d[k, i, j] = ∂I_ij/∂q_k``).

    Analytic: for a point p or vector v fixed in link a, ∂p/∂q_k = z_k × (p − o_k)
    (revolute) or z_k (prismatic) and ∂v/∂q_k = z_k × v (revolute) when k <= a, else 0;
    applied to every column of every link Jacobian and to R_i·I_i·R_iᵀ.
    """
    kinds, n = _kinds(model), model.n
    links, z, o = _links(model, q)

    def dpoint(k, p, a):
        if k > a:
            return np.zeros(3)
        return np.cross(z[k], p - o[k]) if kinds[k] == "R" else z[k]

    def dvec(k, v, a):
        return np.cross(z[k], v) if (k <= a and kinds[k] == "R") else np.zeros(3)

    d = np.zeros((n, n, n))
    for i, (mass, jac, ine, pc) in enumerate(links):
        for k in range(n):
            djac = np.zeros((6, n))
            for j in range(i + 1):
                dz = dvec(k, z[j], j - 1)
                if kinds[j] == "R":
                    djac[:3, j] = (np.cross(dz, pc - o[j])
                                   + np.cross(z[j], dpoint(k, pc, i) - dpoint(k, o[j], j - 1)))
                    djac[3:, j] = dz
                else:
                    djac[:3, j] = dz
            w = _skew(z[k]) if (k <= i and kinds[k] == "R") else np.zeros((3, 3))
            dine = w @ ine - ine @ w
            lin = mass * djac[:3].T @ jac[:3]
            ang = djac[3:].T @ ine @ jac[3:]
            d[k] += lin + lin.T + ang + ang.T + jac[3:].T @ dine @ jac[3:]
    return d


def coriolis_matrix(model, q, qd):
    """Coriolis/centrifugal matrix C(q, qd) (n×n) from Christoffel symbols of the first kind:
    C_ij = Σ_k ½(∂I_ij/∂q_k + ∂I_ik/∂q_j − ∂I_jk/∂q_i)·qd_k, so that İ − 2C is skew."""
    qd = np.asarray(qd, dtype=float)
    d = mass_matrix_dq(model, q)
    return 0.5 * (np.einsum("kij,k->ij", d, qd) + np.einsum("jik,k->ij", d, qd)
                  - np.einsum("ijk,k->ij", d, qd))


def bias(model, q, qd):
    """C(q, qd) of eq. (14) as a torque vector C·qd (n,; N·m or N), without gravity/friction."""
    return coriolis_matrix(model, q, qd) @ np.asarray(qd, dtype=float)


def gravity_torque(model, q):
    """Gravity torques S(q) = −Σ_i Jv_iᵀ·m_i·g (n,) of eq. (14), g = model.gravity (base)."""
    links, _, _ = _links(model, q)
    g = np.asarray(model.gravity, dtype=float)
    return -sum(mass * jac[:3].T @ g for mass, jac, _, _ in links)


def friction(model, qd):
    """Joint friction V(qd) (n,) of eq. (14): viscous·qd + coulomb·tanh(qd/eps)."""
    qd = np.asarray(qd, dtype=float)
    viscous = np.array([b.viscous for b in model.bodies], dtype=float)
    coulomb = np.array([b.coulomb for b in model.bodies], dtype=float)
    eps = np.array([b.eps for b in model.bodies], dtype=float)
    return viscous * qd + coulomb * np.tanh(qd / eps)


def forward_dynamics(model, q, qd, tau, f_int):
    """Joint accelerations qdd (n,) of the plant, eq. (14):
    I·qdd + C + V + S = tau + Jᵀ·f_int, f_int the wrench on the tool point (base frame)."""
    rhs = (np.asarray(tau, dtype=float) + jacobian(model, q).T @ np.asarray(f_int, dtype=float)
           - bias(model, q, qd) - friction(model, qd) - gravity_torque(model, q))
    return np.linalg.solve(mass_matrix(model, q), rhs)


# ---------------------------------------------------------------- task error

def _rotation_vector(r):
    """Rotation vector (angle·axis, angle in [0, π]) of rotation matrix ``r``, via its
    quaternion (Shepperd) with w >= 0: angle = 2·atan2(|v|, w)."""
    quat = _quat_from_rot(r)
    s = np.linalg.norm(quat[1:])
    if s == 0.0:
        return np.zeros(3)
    return quat[1:] * (2.0 * np.arctan2(s, quat[0]) / s)


def task_error(model, x0, q):
    """Task error e = X0 ⊖ L(q) (m,), base frame (m, rad), as in docs/conventions.md.

    planar: X0 − X; planar_pose: (x0 − x, y0 − y, φ0 − φ wrapped by atan2(sin, cos));
    position: X0 − p; pose: x0 = (p0, quaternion w, x, y, z), normalised here, error
    (p0 − p, rotation vector of R0·Rᵀ).
    """
    x0 = np.asarray(x0, dtype=float)
    if model.task == "pose":
        t = tool_frame(model, q)
        rot = _rotation_vector(_rot_from_quat(x0[3:7]) @ t[:3, :3].T)
        return np.concatenate([x0[:3] - t[:3, 3], rot])
    e = x0 - task_x(model, q)
    if model.task == "planar_pose":
        e[2] = np.arctan2(np.sin(e[2]), np.cos(e[2]))
    return e


# ---------------------------------------------------------------- the laws

def _param(params, key, default=None):
    """``params[key]`` for a dict, ``params.key`` otherwise (``default`` when absent)."""
    if isinstance(params, dict):
        return params.get(key, default)
    return getattr(params, key, default)


def _mat(params, key):
    return np.asarray(_param(params, key), dtype=float)


# ---------------------------------------------------------------- nonlinear impedance

def _is_expr(gain):
    """True for a K, B or M given by expressions (an object with ``kind`` and ``exprs``)."""
    return hasattr(gain, "kind") and hasattr(gain, "exprs")


def _texts(gain):
    return [getattr(x, "text", x) for x in gain.exprs]


def _command_env(params, c):
    """{command name: value} at the command vector ``c`` (None: the defaults)."""
    commands = tuple(_param(params, "commands", ()) or ())
    if c is None:
        return {cmd.name: float(cmd.default) for cmd in commands}
    c = np.asarray(c, dtype=float).ravel()
    if c.size != len(commands):
        raise ValueError(f"c has {c.size} entries, the spec declares {len(commands)} commands")
    return {cmd.name: float(v) for cmd, v in zip(commands, c)}


def _square(a):
    """An m×m array as given; m² numbers (a row-major run-time matrix) as m×m."""
    a = np.asarray(a, dtype=float)
    if a.ndim == 1:
        size = math.isqrt(a.size)
        return a.reshape(size, size)
    return a


def _gain(params, key, env):
    """The m×m matrix M, B or K: constant, run-time, or a matrix form at the commands."""
    gain = _param(params, key)
    if not _is_expr(gain):
        return _square(gain)
    if gain.kind != "matrix":
        raise ValueError(f"{key} is a {gain.kind!r} form, not a matrix")
    return _square([refexpr.value(t, env) for t in _texts(gain)])


_VARIABLE = {"K": "e", "B": "de"}  # what F_K and F_B are functions of


def _force(params, key, x, env, order=1):
    """F_K(e) (``key`` "K", ``x`` = e) or F_B(de) (``key`` "B", ``x`` = de), (m,), at the
    commands ``env``; with ``order=2`` also its Jacobian ∂F/∂x (m×m), exact to rounding."""
    gain, var = _param(params, key), _VARIABLE[key]
    x = np.asarray(x, dtype=float)
    if not _is_expr(gain) or gain.kind == "matrix":
        mat = _gain(params, key, env)
        return (mat @ x, mat) if order == 2 else mat @ x
    env = dict(env, **{var: x})
    if gain.kind in ("potential", "dissipation"):  # F = ∇P, ∂F/∂x = ∇²P
        _, grad, hess = refexpr.hessian(_texts(gain)[0], env, var)
        return (grad, hess) if order == 2 else grad
    if gain.kind != "force":
        raise ValueError(f"unknown kind {gain.kind!r} of {key}")
    rows = [refexpr.gradient(t, env, var) for t in _texts(gain)]
    force = np.array([v for v, _ in rows])
    return (force, np.array([g for _, g in rows])) if order == 2 else force


def stiffness_force(params, e, c=None):
    """F_K(e, c) (m,; N or N·m per task row): K·e, K(c)·e, ∂P/∂e or the force form, at the
    task error ``e`` = X0 ⊖ X (m,; rotation vector for pose) and commands ``c``."""
    return _force(params, "K", e, _command_env(params, c))


def damping_force(params, de, c=None):
    """F_B(de, c) (m,): B·de, B(c)·de, ∂D/∂de or the force form, at ``de`` = V0 − V (m,)."""
    return _force(params, "B", de, _command_env(params, c))


def local_stiffness(params, e, c=None):
    """The local stiffness ∂F_K/∂e (m×m) at ``e`` and ``c``: the Hessian of P for a
    potential, the Jacobian of F_K for a force form, K(c) or K for a matrix."""
    return _force(params, "K", e, _command_env(params, c), order=2)[1]


def local_damping(params, de, c=None):
    """The local damping ∂F_B/∂de (m×m) at ``de`` and ``c`` (Hessian of D, Jacobian, B)."""
    return _force(params, "B", de, _command_env(params, c), order=2)[1]


def target_energy(params, e, v, c=None):
    """The target's energy P(e) + ½·vᵀ·M·v (J) at the task error ``e`` and the end-point
    velocity ``v`` (m,; V − V0 for a moving target), with P = ½·eᵀ·K·e for a matrix K (K(c)
    at the commands). A force-form K has no potential: ValueError."""
    env, gain = _command_env(params, c), _param(params, "K")
    e, v = np.asarray(e, dtype=float), np.asarray(v, dtype=float)
    if _is_expr(gain) and gain.kind == "potential":
        energy = refexpr.value(_texts(gain)[0], dict(env, e=e))
    elif _is_expr(gain) and gain.kind != "matrix":
        raise ValueError(f"a {gain.kind!r} stiffness has no potential energy")
    else:
        energy = 0.5 * e @ _gain(params, "K", env) @ e
    return float(energy + 0.5 * v @ _gain(params, "M", env) @ v)


def _reads_commands(law, params):
    """True when one of the gains ``law`` reads is written with a command name."""
    used = set()
    for key in _PARAMS[law]:
        gain = _param(params, key)
        if _is_expr(gain):
            used.update(*(refexpr.names(t) for t in _texts(gain)))
    return bool(used)


def _commands_ok(params, env):
    """True when every command in ``env`` lies in its [low, high] (None: open side)."""
    for cmd in tuple(_param(params, "commands", ()) or ()):
        x = env.get(cmd.name, cmd.default)
        if (cmd.low is not None and x < cmd.low) or (cmd.high is not None and x > cmd.high):
            return False
    return True


def _runtime_gain_ok(key, a):
    """A run-time M, B or K as the C accepts it (docs/spec.md): with s = max_i A_ii,
    |A_ij − A_ji| <= 1e-5·s; M's lower triangle positive definite; B, K plus 1e-5·s·1
    (plus 1e-300, so that zero passes) positive definite. By eigenvalues, not LDLᵀ."""
    s = np.max(np.diag(a))
    tol = GAIN_TOLERANCE * s
    if not np.all(np.abs(a - a.T) <= tol):
        return False
    shift = 0.0 if key == "M" else tol + 1e-300
    return bool(np.linalg.eigvalsh(a + shift * np.eye(len(a)), UPLO="L").min() > 0)


# ---------------------------------------------------------------- the torques

def _stiffness_torque(model, params, q, x0, env):
    """Eq. (4): Jᵀ·F_K[X0 − L(q)]."""
    return jacobian(model, q).T @ _force(params, "K", task_error(model, x0, q), env)


def _damping_torque(model, params, q, qd, v0, env):
    """Eq. (7): Jᵀ·F_B[V0 − J·qd]."""
    jac = jacobian(model, q)
    return jac.T @ _force(params, "B", np.asarray(v0, dtype=float) - jac @ qd, env)


def _impedance_torque(model, params, q, qd, x0, v0, f_int, env):
    """Eq. (15) regrouped; for m < n the task-space form with a projected posture torque."""
    jac, f_int = jacobian(model, q), np.asarray(f_int, dtype=float)
    force = (_force(params, "K", task_error(model, x0, q), env)
             + _force(params, "B", np.asarray(v0, dtype=float) - jac @ qd, env) + f_int)
    accel = np.linalg.solve(_gain(params, "M", env), force) - jdot_qd(model, q, qd)  # a* − G
    inertia = mass_matrix(model, q)
    gravity = gravity_torque(model, q) if _param(params, "gravity_compensation", True) else 0.0
    rest = bias(model, q, qd) + friction(model, qd) + gravity - jac.T @ f_int
    if model.m == model.n:
        return inertia @ np.linalg.solve(jac, accel) + rest
    null = _param(params, "null_space")
    tau0 = np.zeros(model.n)
    if null is not None:
        tau0 = (np.asarray(_param(null, "K"), dtype=float)
                @ (np.asarray(_param(null, "q_rest"), dtype=float) - q)
                - np.asarray(_param(null, "B"), dtype=float) @ qd)
    mobility = jac @ np.linalg.solve(inertia, jac.T)  # W = J·Y·Jᵀ
    accel = accel - jac @ np.linalg.solve(inertia, tau0)
    return jac.T @ np.linalg.solve(mobility, accel) + rest + tau0


def _singularity_measure(jac):
    """The impedance law's measure of how regular J is, in [0, 1].

    Square J: the Hadamard ratio |det J| / Π_j ‖J_j‖ over its columns. Wide (redundant) J:
    min |R_ii| / max |R_ii| of the unpivoted QR factorisation Jᵀ = Q·R. NaN if J = 0.
    """
    if jac.shape[0] == jac.shape[1]:
        return abs(np.linalg.det(jac)) / np.prod(np.linalg.norm(jac, axis=0))
    diag = np.abs(np.diag(np.linalg.qr(jac.T, mode="r")))
    return diag.min() / diag.max()


# ---------------------------------------------------------------- joint-limit potential

LIMIT_REACH = 0.99  # the barrier holds to this fraction of the margin, a quadratic beyond


def _limit_energy(potential, q):
    """U_i (n,; J) at q (n,, real or complex: the complex step differentiates it).

    With d the depth of q_i into the margin at either limit and s = d/margin:
    U_i = gain·margin²/6 · s³/(1 − s)² up to s = LIMIT_REACH, beyond it the value, slope and
    curvature there continued as a quadratic in d; 0 outside the margins."""
    out = []
    for qi, lo, hi, margin, gain in zip(q, potential.lower, potential.upper,
                                        potential.margin, potential.gain):
        if qi.real > hi - margin:
            d = qi - (hi - margin)
        elif qi.real < lo + margin:
            d = (lo + margin) - qi
        else:
            out.append(0.0 * qi)
            continue
        s = d / margin
        scale = gain * margin * margin / 6.0
        if s.real <= LIMIT_REACH:
            out.append(scale * s ** 3 / (1.0 - s) ** 2)
            continue
        u = 1.0 - LIMIT_REACH  # U = scale·(1/u² − 3/u + 2 + s), u = 1 − s: its derivatives
        value = scale * LIMIT_REACH ** 3 / u ** 2
        slope = scale * (2.0 / u ** 3 - 3.0 / u ** 2 + 1.0) / margin
        curvature = scale * (6.0 / u ** 4 - 6.0 / u ** 3) / margin ** 2
        e = d - LIMIT_REACH * margin
        out.append(value + slope * e + 0.5 * curvature * e * e)
    return np.array(out)


def joint_limit_energy(params, q):
    """The potential U(q) = Σ_i U_i (J) of ``params.joint_limit_potential`` at ``q`` (n,)."""
    return float(np.sum(_limit_energy(_param(params, "joint_limit_potential"),
                                      np.asarray(q, dtype=float))))


def joint_limit_torque(model, params, q):
    """−∂U/∂q (n,; N·m or N), by the complex step (exact to rounding: U_i depends on q_i
    alone); with ``null_space_only`` projected as the posture torque is, (1 − Jᵀ·Λ·J·Y)·τ
    (Y = I⁻¹, Λ = (J·Y·Jᵀ)⁻¹), and zero where J is singular (the impedance law's measure
    below the threshold). Zeros without ``params.joint_limit_potential``."""
    potential = _param(params, "joint_limit_potential")
    if potential is None:
        return np.zeros(model.n)
    step = 1e-100
    q = np.asarray(q, dtype=float)
    tau = -_limit_energy(potential, q + 1j * step).imag / step
    if not _param(potential, "null_space_only", False):
        return tau
    jac = jacobian(model, q)
    if not _singularity_measure(jac) >= float(_param(params, "singular_threshold", 1e-4)):
        return np.zeros(model.n)
    # (1 − Jᵀ·Λ·J·Y)·τ = I·N·(Nᵀ·I·N)⁻¹·Nᵀ·τ for any basis N of J's null space (here
    # from the SVD); the Λ form would square J's condition number
    null = np.linalg.svd(jac)[2][model.m:].T
    inertia = mass_matrix(model, q)
    return inertia @ null @ np.linalg.solve(null.T @ inertia @ null, null.T @ tau)


# inputs each law reads, and the parameters it reads
_INPUTS = {"stiffness": ("q", "x0"), "damping": ("q", "qd", "v0"),
           "stiffness_damping": ("q", "qd", "x0", "v0"),
           "impedance": ("q", "qd", "x0", "v0", "f_int")}
_PARAMS = {"stiffness": ("K",), "damping": ("B",), "stiffness_damping": ("K", "B"),
           "impedance": ("K", "B", "M")}


def _hold(law, model, params, q, qd):
    """The safe hold (n,): S(q) where ``law`` compensates gravity, minus D·qd where it
    reads qd, D = ``params.hold_damping`` (n,; absent: no damping); zeros where q or that
    qd is not finite or the hold is not (docs/conventions.md, "Status codes")."""
    zeros = np.zeros(model.n)
    q = np.asarray(q, dtype=float)
    if not np.all(np.isfinite(q)):
        return zeros
    with np.errstate(all="ignore"):
        gravity = law != "damping" and _param(params, "gravity_compensation", True)
        hold = gravity_torque(model, q) if gravity else zeros
        if "qd" in _INPUTS[law]:
            qd = np.asarray(qd, dtype=float)
            if not np.all(np.isfinite(qd)):
                return zeros
            hold = hold - np.asarray(_param(params, "hold_damping", zeros), dtype=float) * qd
    return hold if np.all(np.isfinite(hold)) else zeros


def _run(law, model, params, inputs):
    """:func:`_unlimited`, then the torque limits: returns (tau (n,), status)."""
    tau, status = _unlimited(law, model, params, inputs)
    limits = _param(params, "torque_limits")
    if limits is None:
        return tau, status
    limits = np.asarray(limits, dtype=float)
    over = np.abs(tau) > limits
    if np.any(over):
        tau = np.where(over, np.sign(tau) * limits, tau)
        status = STATUS_SATURATED if status == STATUS_OK else status
    return tau, status


def _unlimited(law, model, params, inputs):
    """Shared status logic of the laws; returns (tau (n,), status) before torque limits.

    Checked in priority order: non-finite input (the law's inputs, its K/B/M arrays, the
    null-space parameters for impedance, and c where the law reads it), bad quaternion and
    orientation flip (pose tasks, laws that read x0), a command out of range (laws that read
    c), a run-time M, B or K refused (those in ``params.runtime`` the law reads), singular
    Jacobian (impedance only: fall back to stiffness + damping + C + V + S, the inverse
    dynamics at zero commanded acceleration), non-finite output. Every status but OK and
    SINGULAR returns the safe hold (:func:`_hold`) instead of tau; a torque that would be
    returned non-finite gives status 5, whatever else applies.
    """
    hold = _hold(law, model, params, inputs["q"], inputs["qd"])
    reads_c = _reads_commands(law, params)
    env = _command_env(params, inputs["c"]) if reads_c else {}
    values = [np.asarray(inputs[k], dtype=float) for k in _INPUTS[law]]
    values += [_mat(params, k) for k in _PARAMS[law] if not _is_expr(_param(params, k))]
    values += [np.array(list(env.values()))]
    null = _param(params, "null_space")
    if law == "impedance" and null is not None and model.m < model.n:
        values += [np.asarray(_param(null, k), dtype=float) for k in ("K", "B", "q_rest")]
    if not all(np.all(np.isfinite(v)) for v in values):
        return hold, STATUS_NONFINITE_INPUT
    q, qd, x0, v0 = (None if inputs[k] is None else np.asarray(inputs[k], dtype=float)
                     for k in ("q", "qd", "x0", "v0"))
    if model.task == "pose" and "x0" in _INPUTS[law]:
        if abs(np.linalg.norm(x0[3:7]) - 1.0) > QUATERNION_TOLERANCE:
            return hold, STATUS_BAD_QUATERNION
        if np.linalg.norm(task_error(model, x0, q)[3:]) > np.pi - FLIP_MARGIN:
            return hold, STATUS_ORIENTATION_FLIP
    if not _commands_ok(params, env):
        return hold, STATUS_BAD_COMMAND
    runtime = tuple(_param(params, "runtime", ()) or ())
    if not all(_runtime_gain_ok(k, _gain(params, k, env)) for k in _PARAMS[law] if k in runtime):
        return hold, STATUS_BAD_IMPEDANCE
    status = STATUS_OK
    with np.errstate(all="ignore"):
        if law == "impedance":
            threshold = float(_param(params, "singular_threshold", 1e-4))
            if not _singularity_measure(jacobian(model, q)) >= threshold:
                status = STATUS_SINGULAR
                tau = (_stiffness_torque(model, params, q, x0, env)
                       + _damping_torque(model, params, q, qd, v0, env)
                       + bias(model, q, qd) + friction(model, qd))
                if _param(params, "gravity_compensation", True):
                    tau = tau + gravity_torque(model, q)
            else:
                tau = _impedance_torque(model, params, q, qd, x0, v0, inputs["f_int"], env)
        else:
            tau = np.zeros(model.n)
            if "x0" in _INPUTS[law]:
                tau = tau + _stiffness_torque(model, params, q, x0, env)
            if "v0" in _INPUTS[law]:
                tau = tau + _damping_torque(model, params, q, qd, v0, env)
            if law != "damping" and _param(params, "gravity_compensation", True):
                tau = tau + gravity_torque(model, q)
        tau = tau + joint_limit_torque(model, params, q)
    if not np.all(np.isfinite(tau)):
        return hold, STATUS_NONFINITE_OUTPUT
    return tau, status


def stiffness(model, params, q, qd, x0, v0, f_int, c=None):
    """Eq. (4): tau = Jᵀ·F_K[X0 − L(q)] (+ S(q) if ``params.gravity_compensation``), F_K = K·e
    for a matrix K.

    Reads q (n,), x0 (task coordinates; 7 numbers for pose), K and c (module docstring); qd,
    v0 and f_int are unused (may be None). Returns (tau (n,), N·m or N; status code).
    """
    return _run("stiffness", model, params,
                dict(q=q, qd=qd, x0=x0, v0=v0, f_int=f_int, c=c))


def damping(model, params, q, qd, x0, v0, f_int, c=None):
    """Eq. (7): tau = Jᵀ·F_B[V0 − J·qd], F_B = B·de for a matrix B; no gravity compensation.

    Reads q, qd (n,), v0 (m,, base frame), B and c; x0 and f_int are unused.
    Returns (tau (n,), status code).
    """
    return _run("damping", model, params, dict(q=q, qd=qd, x0=x0, v0=v0, f_int=f_int, c=c))


def stiffness_damping(model, params, q, qd, x0, v0, f_int, c=None):
    """Eqs. (4) + (7): Jᵀ·(F_K[X0 − L(q)] + F_B[V0 − J·qd]) (+ S(q) if gravity compensation).

    f_int is unused. Returns (tau (n,), status code).
    """
    return _run("stiffness_damping", model, params,
                dict(q=q, qd=qd, x0=x0, v0=v0, f_int=f_int, c=c))


def impedance(model, params, q, qd, x0, v0, f_int, c=None):
    """Eq. (15): the full impedance law, needs m <= n.

    a* = M⁻¹·(F_K(e) + F_B(V0 − J·qd) + F_int). Square (m = n): qdd* = J⁻¹·(a* − G),
    tau = I·qdd* + C + V + S − Jᵀ·F_int. Redundant (m < n): with Y = I⁻¹, Λ = (J·Y·Jᵀ)⁻¹
    and tau0 = K_n·(q_rest − q) − B_n·qd (0 without ``params.null_space``),
    tau = Jᵀ·Λ·(a* − G − J·Y·tau0) + C + V + S − Jᵀ·F_int + tau0, so that J·qdd + G = a*
    and tau0 adds no end-point acceleration. S(q) is in the torque (and in the hold and
    the singular fallback) unless ``params.gravity_compensation`` is false.
    Returns (tau (n,), status code); status 4 (singular) returns the stiffness + damping +
    C + V + S torque instead.
    """
    if model.m > model.n:
        raise ValueError(f"law 'impedance' needs m <= n (task {model.task!r}, n = {model.n})")
    return _run("impedance", model, params,
                dict(q=q, qd=qd, x0=x0, v0=v0, f_int=f_int, c=c))
