"""The plan of the J·x = b solve that runs between the two halves of a square impedance law
(emitted as C by :mod:`impgen.codegen.lu`): at generation time, on J's structure (which
entries are exactly zero or constant whatever q), which rows take part in the pivot choice
and the elimination of each column, the column order that needs the fewest operations, and
what that costs, so that :mod:`impgen.law.function` can compare it with a CasADi solve.
"""

import functools
import itertools
import re

__all__ = ["plan", "cost"]


def _step_sets(masks, k, n):
    """Rows (≥ k) that can be nonzero in column k, given row masks (bit j: column j)."""
    return [i for i in range(k, n) if masks[i] >> k & 1]


def _simulate(masks, n):
    """Operation count of the elimination on row masks already in column order, or None
    when some column is structurally zero (J is singular for every q)."""
    masks = list(masks)
    ops = 0
    tail = (1 << (n + 1)) - 1
    for k in range(n):
        rows = _step_sets(masks, k, n)
        if not rows:
            return None
        f = rows[0]
        masks[k], masks[f] = masks[f], masks[k]
        rows = [k] + rows[1:] if f != k else rows
        upper = tail & ~((1 << k) - 1)
        for i in rows[1:]:  # blends: 6 operations per exchanged entry
            both = (masks[k] | masks[i]) & upper
            ops += 6 * bin(both).count("1") + 3
            masks[k] = masks[i] = both | (masks[k] & ~upper)
        right = masks[k] & tail & ~((1 << (k + 1)) - 1)
        for i in rows[1:]:  # elimination: one multiplier, a multiply and a subtract per entry
            ops += 1 + 2 * bin(right).count("1")
            masks[i] = (masks[i] | right) & ~(1 << k)
    return ops


def _ops(pattern, cols):
    n = len(pattern)
    masks = [sum(1 << k for k, j in enumerate(cols) if pattern[i][j] != 0.0) | 1 << n
             for i in range(n)]
    return _simulate(masks, n)


@functools.lru_cache(maxsize=None)
def plan(pattern):
    """Column order of J (a tuple of n column indices) for the kernel: the one whose
    structured elimination needs the fewest operations (ties: the first in lexicographic
    order, so the choice is deterministic). ``pattern[i][j]`` is None where J_ij varies,
    else its constant value. n ≤ 6 (the task dimension), so every order is tried; the
    laws of every candidate frame ask again, hence the cache."""
    n = len(pattern)
    best = None
    for cols in itertools.permutations(range(n)):
        ops = _ops(pattern, cols)
        if ops is not None and (best is None or ops < best[0]):
            best = (ops, cols)
    if best is None:  # structurally singular: the dense order (every solve reports 0)
        return tuple(range(n))
    return best[1]


def cost(pattern):
    """Arithmetic operations of the planned elimination (blends and updates), to compare
    with a CasADi instruction count; 0 for a structurally singular J."""
    return _ops(pattern, plan(pattern)) or 0
