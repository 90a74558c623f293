"""Kinematics of the numeric reference: link frames, the tool pose and task coordinates,
geometric Jacobians built column by column, J̇·qd analytically, and the task error. Base
frame, SI."""

import numpy as np


_ROWS = {"planar": [0, 1], "planar_pose": [0, 1, 5], "position": [0, 1, 2],
         "pose": [0, 1, 2, 3, 4, 5]}


# ---------------------------------------------------------------- kinematics

def skew_matrix(v):
    """3×3 matrix with ``skew_matrix(a) @ b == a × b``."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _motion(body, qi):
    """4×4 joint motion: Rodrigues rotation by ``qi`` rad about, or ``qi`` m along, the axis."""
    t = np.eye(4)
    if body.kind == "revolute":
        k = skew_matrix(body.axis)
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


def joint_axes(model, q):
    """Link frames, joint axes ``z`` (n×3, unit, base) and joint origins ``o`` (n×3, m, base)."""
    frames = link_frames(model, q)
    z, o = np.empty((model.n, 3)), np.empty((model.n, 3))
    parent = np.eye(4)
    for j, body in enumerate(model.bodies):
        joint = parent @ body.origin
        z[j], o[j] = joint[:3, :3] @ body.axis, joint[:3, 3]
        parent = frames[j]
    return frames, z, o


def joint_kinds(model):
    return ["R" if body.kind == "revolute" else "P" for body in model.bodies]


def point_jacobian(kinds, z, o, p, link):
    """6×n geometric Jacobian (v; ω) of point ``p`` (base) fixed in link ``link`` (0-based,
    −1 = base): column j ≤ link is [z_j × (p − o_j); z_j] (revolute) or [z_j; 0] (prismatic)."""
    jac = np.zeros((6, len(kinds)))
    for j in range(link + 1):
        if kinds[j] == "R":
            jac[:3, j], jac[3:, j] = np.cross(z[j], p - o[j]), z[j]
        else:
            jac[:3, j] = z[j]
    return jac


def quat_from_rot(r):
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


def rot_from_quat(quat):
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
    return np.concatenate([p, quat_from_rot(r)])


def jacobian(model, q):
    """m×n task Jacobian J(q) (eq. 2), geometric, of the tool point in the base frame.

    Rows: planar (vx, vy); planar_pose (vx, vy, ωz); position v; pose (v, ω).
    Units: m/s per rad/s or per m/s (linear rows), rad/s per joint unit (angular rows).
    """
    _, z, o = joint_axes(model, q)
    p = tool_frame(model, q)[:3, 3]
    return point_jacobian(joint_kinds(model), z, o, p, model.n - 1)[_ROWS[model.task]]


def jdot_qd(model, q, qd):
    """G = J̇(q, qd)·qd (m,), the velocity-product end-point acceleration, base frame.

    Differentiates the column formulas in time: ż_j = ω_{j−1} × z_j, ȯ_j the velocity of
    o_j as a point of link j − 1, ṗ = J_v·qd, so d/dt[z_j × (p − o_j)] =
    ż_j × (p − o_j) + z_j × (ṗ − ȯ_j).  No finite differences.
    """
    qd = np.asarray(qd, dtype=float)
    kinds = joint_kinds(model)
    _, z, o = joint_axes(model, q)
    p = tool_frame(model, q)[:3, 3]
    pdot = point_jacobian(kinds, z, o, p, model.n - 1)[:3] @ qd
    g = np.zeros(6)
    for j in range(model.n):
        parent = point_jacobian(kinds, z, o, o[j], j - 1) @ qd  # (ȯ_j, ω_{j−1})
        zdot = np.cross(parent[3:], z[j])
        if kinds[j] == "R":
            g[:3] += qd[j] * (np.cross(zdot, p - o[j]) + np.cross(z[j], pdot - parent[:3]))
            g[3:] += qd[j] * zdot
        else:
            g[:3] += qd[j] * zdot
    return g[_ROWS[model.task]]


# ---------------------------------------------------------------- task error

def _rotation_vector(r):
    """Rotation vector (angle·axis, angle in [0, π]) of rotation matrix ``r``, via its
    quaternion (Shepperd) with w >= 0: angle = 2·atan2(|v|, w)."""
    quat = quat_from_rot(r)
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
        rot = _rotation_vector(rot_from_quat(x0[3:7]) @ t[:3, :3].T)
        return np.concatenate([x0[:3] - t[:3, 3], rot])
    e = x0 - task_x(model, q)
    if model.task == "planar_pose":
        e[2] = np.arctan2(np.sin(e[2]), np.cos(e[2]))
    return e
