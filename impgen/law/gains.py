"""The impedance parameters a law reads: compile-time matrices as constants, run-time
ones as inputs with the checks that give BAD_IMPEDANCE."""

import casadi as cs

from ..contracts import Precision
from ..arm.linalg import ldl

__all__ = ["GAIN_TOL", "gain", "gains_ok"]

# Run-time M, B, K: |A_ij - A_ji| <= GAIN_TOL·s and, for B and K, A + GAIN_TOL·s·1 positive
# definite, s = max_i A_ii (which bounds every |A_ij| of a semidefinite A). A matrix built
# in firmware from symmetric factors (R·diag·Rᵀ) is symmetric to rounding, a few 1e-16
# relative in double and a few 1e-7 in float; 1e-5 accepts both with margin and refuses a
# transposed, half-written or garbage matrix. What passes is used as given (B, K in full,
# M factored from its lower triangle): a non-symmetric or indefinite part of 1e-5 relative
# moves the commanded force by 1e-5 relative, far below what any actuator realises.
GAIN_TOL = 1e-5


def gain(spec, key, sym):
    """Compile-time matrix as DM, or the run-time m×m symbol (row-major input) as SX."""
    value = getattr(spec.impedance, key)
    if key in spec.impedance.runtime:
        return sym[key]
    return cs.DM(value)


# The shift that lets an all-zero B or K pass (below): a normal number of the build's
# precision, far below any gain's rounding.
_TINY = {Precision.DOUBLE: 1e-300, Precision.SINGLE: 1e-30}


def gains_ok(sym, keys, precision=Precision.DOUBLE):
    """SX true when every run-time matrix among ``keys`` passes the checks of GAIN_TOL:
    symmetric, M positive definite, B and K positive semidefinite (None: no run-time one)."""
    ok = None
    for key in keys:
        if key not in sym or key not in "MBK":
            continue
        A = sym[key]
        k = A.shape[0]
        scale = A[0, 0]
        for i in range(1, k):
            scale = cs.fmax(scale, A[i, i])
        tol = GAIN_TOL * scale
        conds = [cs.fabs(A[i, j] - A[j, i]) <= tol for i in range(k) for j in range(i + 1, k)]
        # M: the same factor the law solves with; B, K: shifted by tol (a zero A passes,
        # as 0 + tiny > 0 and its factor is exact zeros)
        shifted = A if key == "M" else A + (tol + _TINY[precision]) * cs.SX.eye(k)
        conds += [d > 0 for d in ldl(shifted)[1]]
        for c in conds:
            ok = c if ok is None else cs.logic_and(ok, c)
    return ok
