"""Small dense factorisations written out in ``casadi.SX``, without data-dependent pivoting.

Symbolic ``inv`` or a generic ``solve`` would make the expressions grow fast; these stay
O(k³) and are accurate for the matrices impgen meets: LDLᵀ for symmetric positive
definite matrices (stable without pivoting, no square roots) and Householder QR for the
Jacobian (backward stable without pivoting, whatever the conditioning).
"""

import casadi as cs

__all__ = ["ldl", "ldl_solve", "householder", "qr_solve_transposed", "spd_solve"]


def ldl(A):
    """LDLᵀ of the symmetric k×k SX ``A``: returns (L as a list of rows, d as a list)."""
    k = A.shape[0]
    L = [[None] * k for _ in range(k)]
    d = [None] * k
    for j in range(k):
        dj = A[j, j]
        for s in range(j):
            dj = dj - L[j][s] * L[j][s] * d[s]
        d[j] = dj
        for i in range(j + 1, k):
            v = A[i, j]
            for s in range(j):
                v = v - L[i][s] * L[j][s] * d[s]
            L[i][j] = v / dj
    return L, d


def ldl_solve(factor, b):
    """Solve A·x = b (b a k×c SX) with ``factor = ldl(A)``."""
    L, d = factor
    k = len(d)
    cols = []
    for c in range(b.shape[1]):
        y = [None] * k
        for i in range(k):
            v = b[i, c]
            for s in range(i):
                v = v - L[i][s] * y[s]
            y[i] = v
        x = [None] * k
        for i in reversed(range(k)):
            v = y[i] / d[i]
            for s in range(i + 1, k):
                v = v - L[s][i] * x[s]
            x[i] = v
        cols.append(cs.vertcat(*x))
    return cs.horzcat(*cols)


def spd_solve(A, b):
    """x = A⁻¹·b for a symmetric positive definite A, via LDLᵀ."""
    return ldl_solve(ldl(A), b)


def householder(A):
    """Householder QR of the k×c SX ``A`` (k ≥ c): returns (reflectors, R diagonal, R).

    Each reflector is (k0, v, beta) with H = 1 − beta·v·vᵀ acting on rows k0…; the sign
    of each diagonal entry is chosen against cancellation (a cheap branch on data).
    """
    k, c = A.shape
    rows = [[A[i, j] for j in range(c)] for i in range(k)]
    reflectors, diag = [], []
    for j in range(c):
        x = [rows[i][j] for i in range(j, k)]
        norm = cs.sqrt(sum(xi * xi for xi in x[1:]) + x[0] * x[0]) if len(x) > 1 else cs.fabs(x[0])
        alpha = cs.if_else(x[0] >= 0, -norm, norm)
        v = [x[0] - alpha] + x[1:]
        beta = 1 / (norm * (norm + cs.fabs(x[0])))  # 2 / vᵀv
        reflectors.append((j, v, beta))
        diag.append(alpha)
        for jj in range(j + 1, c):
            dot = sum(v[t] * rows[j + t][jj] for t in range(len(v)))
            scale = beta * dot
            for t in range(len(v)):
                rows[j + t][jj] = rows[j + t][jj] - scale * v[t]
    R = [[(diag[i] if i == j else (rows[i][j] if j > i else 0)) for j in range(c)]
         for i in range(c)]
    return reflectors, diag, R


def qr_solve_transposed(qr, b, k):
    """With ``qr = householder(Jᵀ)`` for a k×c Jᵀ (so J is c×k, c ≤ k), the minimum-norm
    solution x (k×1) of J·x = b (b c×1): x = Q·[R⁻ᵀ·b; 0]. Exact inverse when k = c."""
    reflectors, diag, R = qr
    c = len(diag)
    y = [None] * c
    for i in range(c):  # Rᵀ·y = b, forward substitution
        v = b[i]
        for s in range(i):
            v = v - R[s][i] * y[s]
        y[i] = v / diag[i]
    x = y + [cs.SX(0)] * (k - c)
    for j0, v, beta in reversed(reflectors):
        dot = sum(v[t] * x[j0 + t] for t in range(len(v)))
        scale = beta * dot
        for t in range(len(v)):
            x[j0 + t] = x[j0 + t] - scale * v[t]
    return cs.vertcat(*x)
