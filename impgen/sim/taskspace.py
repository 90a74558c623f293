"""The task's end-point quantities in numpy: the lift of task rows into a twist, the task
coordinates X as the C takes them, and the task difference A ⊖ B (docs/conventions.md).
Everything is in the base frame, SI units; ``task`` is a :class:`~impgen.contracts.Task`.
"""

import numpy as np

from ..contracts import Task
from ..arm.geometry import planar_angle, quaternion, rotvec, wrap

__all__ = ["lift", "axes", "coords", "velocities", "forces", "task_x", "difference", "is_angular"]

_NAMES = ("x", "y", "z", "rx", "ry", "rz")


def lift(task):
    """6×m matrix P with twist (v, ω) = P·V and task wrench F = Pᵀ·(f, τ)."""
    P = np.zeros((6, task.m))
    P[list(task.rows), range(task.m)] = 1.0
    return P


def axes(task):
    """Names of the task coordinates of V, F_int and the deviation: x, y, z, then phi (planar
    angle) or rx, ry, rz."""
    return tuple("phi" if task.planar and r == 5 else _NAMES[r] for r in task.rows)


def is_angular(axis):
    """True for the names of angular axes (rad, N*m)."""
    return axis in ("phi", "rx", "ry", "rz")


def coords(task):
    """Names of the numbers of X (7 for pose: x, y, z, qw, qx, qy, qz)."""
    if task is Task.POSE:
        return ("x", "y", "z", "qw", "qx", "qy", "qz")
    return axes(task)


def velocities(task):
    """Names of the entries of V: vx, vy, vz, then wz (planar) or wx, wy, wz."""
    return tuple(("vx", "vy", "vz", "wx", "wy", "wz")[r] for r in task.rows)


def forces(task):
    """Names of the entries of F_int: fx, fy, fz, then tz (planar) or tx, ty, tz."""
    return tuple(("f" + a) if not is_angular(a) else ("tz" if a == "phi" else "t" + a[1])
                 for a in axes(task))


def task_x(task, p, r):
    """Task coordinates X (task.nx,) of the tool position p (3,) and orientation r (3×3)."""
    lin = p[:task.linear]
    if task is Task.POSE:
        return np.concatenate([lin, quaternion(r)])
    if task.angular:
        return np.append(lin, planar_angle(r))
    return lin.copy()


def difference(task, p_a, r_a, p_b, r_b):
    """A ⊖ B per task axis (task error): linear p_a − p_b (m); the planar angle difference
    wrapped (rad); for pose the rotation vector of R_a·R_bᵀ (rad, base frame)."""
    lin = p_a[:task.linear] - p_b[:task.linear]
    if task is Task.POSE:
        return np.concatenate([lin, rotvec(r_a @ r_b.T)])
    if task.angular:
        return np.append(lin, wrap(planar_angle(r_a) - planar_angle(r_b)))
    return lin
