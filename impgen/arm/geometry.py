"""Rotations in numpy, one implementation for the package (:mod:`impgen.verify.reference` keeps its
own on purpose: it checks this code). Rotation matrices are 3×3, base frame; quaternions are
(w, x, y, z); rotation vectors are angle·axis in rad.
"""

import numpy as np

__all__ = ["skew", "expm", "dexpinv", "quaternion", "quaternion_matrix", "slerp", "rotvec",
           "rot_z", "planar_angle", "wrap"]


def skew(v):
    """[v]×, the 3×3 matrix with [v]×·u = v × u."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def expm(w):
    """Rotation matrix exp([w]×) of the rotation vector ``w`` (Rodrigues)."""
    a = np.linalg.norm(w)
    k = skew(w)
    if a < 1e-8:
        return np.eye(3) + k + 0.5 * k @ k
    return np.eye(3) + np.sin(a) / a * k + (1.0 - np.cos(a)) / (a * a) * k @ k


def dexpinv(theta, w):
    """Inverse left Jacobian of SO(3): Θ̇ such that d/dt exp(Θ) = [w]×·exp(Θ)."""
    a = np.linalg.norm(theta)
    c = np.cross(theta, w)
    if a < 1e-4:
        beta = 1.0 / 12.0 + a * a / 720.0
    else:
        beta = (1.0 - 0.5 * a / np.tan(0.5 * a)) / (a * a)
    return w - 0.5 * c + beta * np.cross(theta, c)


def quaternion(r):
    """Unit quaternion (w, x, y, z), w >= 0, of rotation matrix ``r`` (Shepperd's method)."""
    tr = np.trace(r)
    i = int(np.argmax([tr, r[0, 0], r[1, 1], r[2, 2]]))
    if i == 0:
        s = 2.0 * np.sqrt(1.0 + tr)
        u = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif i == 1:
        s = 2.0 * np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        u = [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif i == 2:
        s = 2.0 * np.sqrt(1.0 - r[0, 0] + r[1, 1] - r[2, 2])
        u = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 - r[0, 0] - r[1, 1] + r[2, 2])
        u = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
    u = np.array(u) / np.linalg.norm(u)
    return -u if u[0] < 0 else u


def quaternion_matrix(u):
    """Rotation matrix of the unit quaternion ``u`` (w, x, y, z)."""
    w, x, y, z = u
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def slerp(a, b, s):
    """The unit quaternion a fraction ``s`` in [0, 1] of the way from unit ``a`` to unit
    ``b`` along the great arc (constant angular rate): ``(sin((1 − s)θ)·a + sin(sθ)·b) /
    sin θ``, θ the angle between them (2θ the rotation between a and b when a·b >= 0)."""
    theta = 2.0 * np.arctan2(np.linalg.norm(a - b), np.linalg.norm(a + b))
    if theta < 1e-12:  # the same point (to rounding): no arc to follow
        return a + s * (b - a)
    return (np.sin((1.0 - s) * theta) * a + np.sin(s * theta) * b) / np.sin(theta)


def rotvec(r):
    """Rotation vector (angle·axis, angle in [0, π]) of rotation matrix ``r``."""
    u = quaternion(r)
    s = np.linalg.norm(u[1:])
    return np.zeros(3) if s == 0.0 else u[1:] * (2.0 * np.arctan2(s, u[0]) / s)


def rot_z(phi):
    """Rotation by ``phi`` rad about z."""
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def planar_angle(r):
    """The angle φ (rad, in (−π, π]) of a rotation about z: atan2(R[1,0], R[0,0])."""
    return np.arctan2(r[..., 1, 0], r[..., 0, 0])


def wrap(a):
    """Angle(s) ``a`` wrapped into (−π, π] (rad); the double nearest −π stays −π (its sine
    rounds below zero)."""
    return np.arctan2(np.sin(a), np.cos(a))
