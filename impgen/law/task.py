"""The task error e = X0 ⊖ X and the task coordinates X = L(q) (docs/conventions.md,
"Tasks and errors"), in ``casadi.SX``."""

import casadi as cs
import numpy as np

from ..contracts import Status

__all__ = ["QUAT_TOL", "FLIP_TOL", "task_x", "task_error"]

QUAT_TOL = 1e-3
FLIP_TOL = 1e-3


def task_x(model, arm):
    """Task coordinates X = L(q) (m×1, or 7×1 (p, quaternion) for ``pose``)."""
    p, R, task = arm.p_tool, arm.R_tool, model.task
    if task.angular == 0:
        return p[0:task.linear]
    if task.angular == 1:  # the angle about base z
        return cs.vertcat(p[0:task.linear], cs.atan2(R[1, 0], R[0, 0]))
    return cs.vertcat(p, _quaternion(R))


def _quaternion(R):
    """Unit quaternion (w, x, y, z), w ≥ 0, of rotation matrix R, by Shepperd's method.

    4w² = 1 + tr R, 4x² = 1 + R00 − R11 − R22 and so on; the largest of the four (it is at
    least 1, as they sum to 4) gives its component by one square root and the other three
    from sums and differences of off-diagonal entries divided by it. Taking every
    component from its own square root instead loses half the digits where it is small
    (√ε: 3e-4 in single precision, 1e-8 in double). Branch-free: selects, one sqrt.
    """
    t = [1 + R[0, 0] + R[1, 1] + R[2, 2], 1 + R[0, 0] - R[1, 1] - R[2, 2],
         1 - R[0, 0] + R[1, 1] - R[2, 2], 1 - R[0, 0] - R[1, 1] + R[2, 2]]
    a, b, c = R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]
    u, v, w = R[0, 1] + R[1, 0], R[0, 2] + R[2, 0], R[1, 2] + R[2, 1]
    rows = [(t[0], a, b, c), (a, t[1], u, v), (b, u, t[2], w), (c, v, w, t[3])]
    # the row of the largest t_k: k = 0 unless some later t_k is larger than all before it
    pick, best = list(rows[0]), t[0]
    for k in (1, 2, 3):
        larger = t[k] > best
        pick = [cs.if_else(larger, new, old) for new, old in zip(rows[k], pick)]
        best = cs.fmax(best, t[k])
    scale = 0.5 / cs.sqrt(best)  # 1/(4·|q_k|), q_k = 0.5·√t_k
    scale = cs.if_else(pick[0] < 0, -scale, scale)  # w ≥ 0
    return cs.vertcat(*[e * scale for e in pick])


def _rotation_of(u):
    """Rotation matrix of the unit quaternion u = (w, x, y, z)."""
    w, x, y, z = u[0], u[1], u[2], u[3]
    return cs.vertcat(
        cs.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        cs.horzcat(2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        cs.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def task_error(model, arm, x0):
    """e = X0 ⊖ X (m×1) and a status (0, 2 or 3) for pose inputs (docs/conventions.md)."""
    p, R = arm.p_tool, arm.R_tool
    task = model.task
    if task.angular == 0:
        return x0 - p[0:task.linear], cs.SX(0)
    if task.angular == 1:  # planar angle, wrapped into (−π, π]
        c, s = R[0, 0], R[1, 0]
        c0, s0 = cs.cos(x0[2]), cs.sin(x0[2])
        dphi = cs.atan2(s0 * c - c0 * s, c0 * c + s0 * s)
        return cs.vertcat(x0[0:2] - p[0:2], dphi), cs.SX(0)
    quat = x0[3:7]
    norm = cs.sqrt(cs.sumsqr(quat))
    E = cs.mtimes(_rotation_of(quat / norm), R.T)  # R0·Rᵀ
    vee = cs.vertcat(E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1])
    s2 = cs.sqrt(cs.sumsqr(vee))  # 2·sin(angle)
    c2 = E[0, 0] + E[1, 1] + E[2, 2] - 1  # 2·cos(angle)
    angle = cs.atan2(s2, c2)
    # rotation vector = angle/(2 sin angle)·vee; series near zero angle (exact to 1e-17)
    factor = cs.if_else(s2 > 1e-6, angle / s2, 0.5 + s2 * s2 / 48)
    status = cs.if_else(cs.fabs(norm - 1) > QUAT_TOL, Status.BAD_QUATERNION,
                        cs.if_else(angle > np.pi - FLIP_TOL, Status.ORIENTATION_FLIP, Status.OK))
    return cs.vertcat(x0[0:3] - p, factor * vee), status
