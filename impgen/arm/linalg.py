"""Small dense factorisations written out in ``casadi.SX``, without data-dependent pivoting.

Symbolic ``inv`` or a generic ``solve`` would make the expressions grow fast; these stay
O(k³) and are accurate for the matrices impgen meets: LDLᵀ for symmetric positive
definite matrices (stable without pivoting, no square roots) and Householder QR, here
for a redundant arm's singularity measure and its least-norm solution and null-space
basis (backward stable without pivoting). The square
Jacobian is solved by a pivoted LU in C instead (:class:`impgen.law.Kernel`).
"""

import casadi as cs

__all__ = ["tree_sum", "ldl", "ldl_solve", "ldl_half", "householder", "householder_q", "qr_regular",
           "cheapest"]


def tree_sum(terms):
    """Sum of SX ``terms`` added pairwise: depth log2(k) instead of k, so that the
    latency-bound chains of a factorisation stay short (same operation count)."""
    terms = list(terms)
    while len(terms) > 1:
        terms = [terms[i] + terms[i + 1] if i + 1 < len(terms) else terms[i]
                 for i in range(0, len(terms), 2)]
    return terms[0]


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
    """Solve A·x = b (b a k×c SX) with ``factor = ldl(A)``.

    The divisions by D are multiplications by 2/D_i (computed once, with the factor, off
    the chain that carries b) and a 0.5: CasADi would turn a plain x·(1/D_i) back into a
    division on that chain.
    """
    L, d = factor
    k = len(d)
    inv2 = [2 / di for di in d]
    Z, _ = ldl_half(factor, b)  # L⁻¹·b
    cols = []
    for c in range(b.shape[1]):
        x = [None] * k
        for i in reversed(range(k)):
            x[i] = Z[i, c] * inv2[i] * 0.5 - tree_sum([L[s][i] * x[s] for s in range(i + 1, k)]
                                                      or [0])
        cols.append(cs.vertcat(*x))
    return cs.horzcat(*cols)


def ldl_half(factor, B):
    """(Z, d) with Z = L⁻¹·B for ``factor = ldl(A)``, so that Bᵀ·A⁻¹·C = Zᵀ·D⁻¹·(L⁻¹·C):
    the products of the form J·I⁻¹·Jᵀ need forward substitution only."""
    L, d = factor
    k = len(d)
    cols = []
    for c in range(B.shape[1]):
        z = [None] * k
        for i in range(k):
            z[i] = B[i, c] - tree_sum([L[i][s] * z[s] for s in range(i)] or [0])
        cols.append(cs.vertcat(*z))
    return cs.horzcat(*cols), d


def householder(A):
    """Householder QR of the k×c SX ``A`` without pivoting: returns (reflectors, diag, R).

    A = Q·R with R upper triangular (trapezoidal if c > k); ``diag`` holds R_jj for
    j < min(k, c). Reflector j is the tuple (j, v, beta2, half) for H_j = 1 − beta·v·vᵀ
    acting on rows j…k−1, with beta2 = 2·beta and half = v/2 (so H_j = 1 − beta2·v·halfᵀ).
    The sign of each R_jj is chosen against cancellation with ``copysign`` (no branch).
    For a square A, |R_jj| do not change when A is rotated from the left.
    """
    k, c = A.shape
    rows = [[A[i, j] for j in range(c)] for i in range(k)]
    reflectors, diag = [], []
    for j in range(min(k, c)):
        x = [rows[i][j] for i in range(j, k)]
        if len(x) == 1:  # last row: nothing to eliminate
            diag.append(x[0])
            continue
        norm = cs.sqrt(tree_sum(xi * xi for xi in x))
        alpha = -cs.copysign(norm, x[0])
        v = [x[0] - alpha] + x[1:]
        # H = 1 − beta·v·vᵀ with beta = 2/vᵀv = 1/(norm·(norm + |x0|)). Kept as
        # beta2 = 2·beta and v/2: CasADi rewrites x·(1/d) into x/d, which would put a
        # division after every dot product on the latency-critical chain.
        beta2 = 2 / (norm * (norm + cs.fabs(x[0])))
        half = [0.5 * vt for vt in v]
        reflectors.append((j, v, beta2, half))
        diag.append(alpha)
        for jj in range(j + 1, c):
            scale = beta2 * tree_sum(v[t] * rows[j + t][jj] for t in range(len(v)))
            for t in range(len(v)):
                rows[j + t][jj] = rows[j + t][jj] - scale * half[t]
    R = [[(diag[i] if i == j else (rows[i][j] if j > i else 0)) for j in range(c)]
         for i in range(min(k, c))]
    return reflectors, diag, R


def householder_q(reflectors, x):
    """Q·x for the ``reflectors`` of :func:`householder` (x a list of k SX): the
    reflections applied last to first, since Q = H_0·H_1·…"""
    x = list(x)
    for j, v, beta2, half in reversed(reflectors):
        scale = beta2 * tree_sum(v[t] * x[j + t] for t in range(len(v)))
        x[j:] = [x[j + t] - scale * half[t] for t in range(len(v))]
    return x


def qr_regular(diag, threshold):
    """SX true when min_j |diag_j| >= ``threshold``·max_j |diag_j|, ``diag`` the R_jj of
    :func:`householder` (for Jᵀ: a redundant arm's singularity measure, NaN-safe: false)."""
    size = [cs.fabs(d) for d in diag]
    big = size[0]
    for d in size[1:]:
        big = cs.fmax(big, d)
    limit = threshold * big
    regular = size[0] >= limit
    for d in size[1:]:
        regular = cs.logic_and(regular, d >= limit)
    return regular


def cheapest(candidates, also=()):
    """Of candidates equal in exact arithmetic (SX expressions, or tuples of them with None
    for absent parts), the one whose CasADi Function with ``also`` (expressions computed
    anyway, their shared work counted once) has the fewest instructions; the first of
    equals."""
    def count(candidate):
        parts = candidate if isinstance(candidate, tuple) else (candidate,)
        outs = [*also, *(p for p in parts if p is not None)]
        return cs.Function("c", cs.symvar(cs.veccat(*outs)), outs,
                           {"cse": True}).n_instructions()
    return min(candidates, key=count)
