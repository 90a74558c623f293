"""One-dimensional root finding for the feasibility sweep: bisection, golden section, and
the zeros of a sampled function including touching (double) zeros.
"""

import math

import numpy as np

__all__ = ["bisect", "golden_min", "zeros_along", "merge"]


def bisect(f, a, b, iters=60):
    """A sign change of f in [a, b] (f(a), f(b) of opposite signs), by bisection."""
    fa = f(a)
    for _ in range(iters):
        c = 0.5 * (a + b)
        fc = f(c)
        if (fc > 0) == (fa > 0):
            a, fa = c, fc
        else:
            b = c
    return 0.5 * (a + b)


def golden_min(f, a, b, iters=60):
    """argmin of f on [a, b] by golden-section search (f unimodal there)."""
    r = (math.sqrt(5) - 1) / 2
    c, d = b - r * (b - a), a + r * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iters):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - r * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + r * (b - a)
            fd = f(d)
    return c if fc < fd else d


def zeros_along(f, grid, vals, scale, tol):
    """The zeros of f on the span of the sorted 1-D ``grid``, given its samples ``vals``
    and tolerance scales ``scale`` there: sampled zeros (|f| ≤ tol·scale), sign changes
    refined by bisection, and touching zeros (local minima of |f| refined by golden
    section, kept if |f| ≤ tol·scale there). ``f(t)`` returns (value, scale)."""
    roots = [t for t, v, s in zip(grid, vals, scale) if abs(v) <= tol * s]
    value = lambda t: f(t)[0]  # noqa: E731
    change = np.sign(vals[:-1]) * np.sign(vals[1:]) < 0
    for k in np.flatnonzero(change):
        roots.append(bisect(value, grid[k], grid[k + 1]))
    mag = np.abs(vals)
    for k in range(len(grid)):
        lo, hi = max(k - 1, 0), min(k + 1, len(grid) - 1)
        if mag[k] <= tol * scale[k] or mag[k] > min(mag[lo], mag[hi]) or change[lo:hi].any():
            continue
        t = golden_min(lambda u: abs(value(u)), grid[lo], grid[hi])
        v, s = f(t)
        if abs(v) <= tol * s:
            roots.append(t)
    return merge(sorted(roots), lambda t: abs(f(t)[0]) / max(f(t)[1], 1e-300),
                  math.sqrt(tol) * (grid[-1] - grid[0]))


def merge(roots, badness, gap):
    """Sorted ``roots`` with each cluster (neighbours within ``gap``) reduced to its member
    of least ``badness``. Near a touching zero |f| stays under the tolerance over a width
    of about √tol, and rounding there can fake sign changes: one zero, several finds."""
    out, cluster = [], []
    for t in roots + [math.inf]:
        if cluster and t - cluster[-1] > gap:
            out.append(min(cluster, key=badness))
            cluster = []
        cluster.append(t)
    return out
