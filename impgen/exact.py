"""Compile-time constants that come out bit for bit the same on every machine.

The rule for every number that reaches a generated file (link poses, inertias, the tool
frame, M⁻¹, ...): it is computed from the spec's doubles by exact rational arithmetic
(:class:`fractions.Fraction`: sums, products and quotients of doubles are exact), and
sines, cosines, arc tangents and square roots by mpmath at :data:`BITS` bits, then rounded
once to the nearest double. Nothing goes through BLAS, LAPACK, numpy's SIMD ufuncs or the C
library's transcendental functions: those choose kernels by CPU (OpenBLAS's dgemm and ddot,
numpy's AVX-512 sin and cos, glibc's FMA variants of sin, cos and atan2), so their last bit
depends on the machine. Rounding once from exact values also makes the constants
independent of the Python and numpy versions.

Functions take and return float64 numpy arrays (or Python floats); Fractions stay inside.
"""

from fractions import Fraction
from functools import reduce

import mpmath
import numpy as np

__all__ = ["BITS", "cos_sin", "atan2", "rpy_matrix", "axis_angle", "pose", "matmul", "dot", "inv",
           "unit", "congruence"]

BITS = 160  # working precision of mpmath: 107 bits past double, so rounding once to double
#             is correct except for results within 2^-160 relative of a rounding boundary

_CTX = mpmath.MPContext()
_CTX.prec = BITS


def _round(x):
    """The double nearest the mpmath number ``x`` (ties to even), +0.0 for zero."""
    sign, man, exp, _ = _CTX.mpf(x)._mpf_
    if not man:
        return 0.0
    man = -man if sign else man
    return float(Fraction(man * 2 ** exp) if exp >= 0 else Fraction(man, 2 ** -exp)) + 0.0


def cos_sin(angle, snap=0.0):
    """(cos, sin) of ``angle`` (rad), correctly rounded, exact at multiples of π/2.

    An angle within ``snap`` rad (and always within rounding, 1e-15 relative) of k·π/2 is
    taken as exactly k·π/2, so that axis-aligned frames keep exact zeros and ones (URDFs
    write 1.570796325 or 1.57079632679 for π/2).
    """
    angle = float(angle)
    x = _CTX.mpf(angle)
    k = int(_CTX.nint(x / (_CTX.pi / 2)))
    if abs(x - k * _CTX.pi / 2) <= max(snap, 1e-15 * max(1.0, abs(angle))):
        return ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[k % 4]
    return _round(_CTX.cos(x)), _round(_CTX.sin(x))


def atan2(y, x):
    """atan2(y, x) (rad) of two doubles, correctly rounded; +0.0 for a zero result."""
    return _round(_CTX.atan2(_CTX.mpf(float(y)), _CTX.mpf(float(x))))


def _fractions(a):
    return np.vectorize(Fraction, otypes=[object])(np.asarray(a, dtype=float))


def _doubles(a):
    return np.vectorize(lambda f: float(f) + 0.0, otypes=[float])(a)


def matmul(*arrays):
    """The product of float arrays (matrices or vectors, left to right), rounded once."""
    return _doubles(reduce(np.matmul, (_fractions(a) for a in arrays)))


def dot(a, b):
    """Σ a_i·b_i of two float vectors, rounded once."""
    return float(sum((Fraction(float(x)) * Fraction(float(y)) for x, y in zip(a, b)),
                     Fraction(0))) + 0.0


def congruence(R, A):
    """R·A·Rᵀ (3×3, e.g. an inertia tensor in a rotated frame), rounded once and
    symmetric: the upper triangle is computed, the lower one mirrors it."""
    R, A = _fractions(R), _fractions(A)
    exact = R @ A @ R.T
    out = _doubles(exact)
    return np.triu(out) + np.triu(out, 1).T


def inv(A):
    """A⁻¹ of a square float matrix by Gauss–Jordan in exact arithmetic, rounded once.

    Raises ZeroDivisionError if A is exactly singular."""
    n = len(A)
    work = [[Fraction(float(v)) for v in row] + [Fraction(int(i == j)) for j in range(n)]
            for i, row in enumerate(np.asarray(A, dtype=float))]
    for col in range(n):
        pivot = next(r for r in range(col, n + 1) if r == n or work[r][col] != 0)
        if pivot == n:
            raise ZeroDivisionError("singular matrix")
        work[col], work[pivot] = work[pivot], work[col]
        p = work[col][col]
        work[col] = [v / p for v in work[col]]
        for r in range(n):
            if r != col and work[r][col] != 0:
                f = work[r][col]
                work[r] = [v - f * w for v, w in zip(work[r], work[col])]
    return np.array([[float(v) + 0.0 for v in row[n:]] for row in work])


def unit(v):
    """v/‖v‖ of a non-zero float vector, each component correctly rounded."""
    v = [float(x) for x in v]
    norm = _CTX.sqrt(_CTX.fsum(_CTX.mpf(x) ** 2 for x in v))
    return np.array([_round(_CTX.mpf(x) / norm) for x in v])


def rpy_matrix(rpy, snap=0.0):
    """Rotation matrix of URDF roll-pitch-yaw (fixed axes x, y, z): Rz(y)·Ry(p)·Rx(r),
    from the correctly rounded cosines and sines, each entry rounded once."""
    (cr, sr), (cp, sp), (cy, sy) = (cos_sin(a, snap) for a in rpy)
    Rz = [[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]]
    Ry = [[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]]
    Rx = [[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]]
    return matmul(Rz, Ry, Rx)


def axis_angle(axis, angle):
    """Rotation matrix by ``angle`` (rad) about the unit vector ``axis`` (Rodrigues:
    c·1 + s·[axis]× + (1 − c)·axis·axisᵀ), from the correctly rounded cosine and sine, each
    entry rounded once."""
    c, s = (Fraction(v) for v in cos_sin(angle))
    k = [Fraction(float(v)) for v in axis]
    cross = [[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]]
    return _doubles(np.array([[c * (i == j) + s * cross[i][j] + (1 - c) * k[i] * k[j]
                               for j in range(3)] for i in range(3)], dtype=object))


def pose(xyz, rpy, snap=0.0):
    """4×4 homogeneous transform of a frame at ``xyz`` (m) rotated by roll-pitch-yaw ``rpy``
    (rad, :func:`rpy_matrix`)."""
    t = np.eye(4)
    t[:3, :3] = rpy_matrix(rpy, snap)
    t[:3, 3] = xyz
    return t
