"""The structured LU kernel (impgen/codegen/lu.py, planned by impgen/law/lu_plan.py), compiled alone and checked against numpy on
random structures: pivoting where it matters, exact zeros skipped, singular cases."""

import ctypes
import itertools
import subprocess

import numpy as np
import pytest
import sympy

from impgen.codegen import lu
from impgen.law import lu_plan
from impgen.codegen.real import REAL
from impgen.law import hadamard_ratio

THRESHOLD = 1e-4


def build(tmp_path, pattern, tag="k"):
    n = len(pattern)
    src = tmp_path / f"{tag}.c"
    src.write_text("\n".join(["#include <math.h>", *lu.c_kernel("t", n, THRESHOLD, pattern, REAL["double"]),
                              "int solve(const double *J, const double *b, double *x) {",
                              f"  return t_lu_solve{n}(J, b, x);", "}", ""]))
    lib = tmp_path / f"{tag}.so"
    subprocess.run(["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror",
                    "-shared", "-fPIC", "-o", str(lib), str(src)], check=True)
    fn = ctypes.CDLL(str(lib)).solve
    fn.restype = ctypes.c_int
    fn.argtypes = [ctypes.POINTER(ctypes.c_double)] * 3

    def solve(J, b):
        Jc = np.ascontiguousarray(np.asarray(J, float).T).ravel()  # column-major
        bc = np.ascontiguousarray(b, float)
        x = np.full(n, np.nan)
        ptr = ctypes.POINTER(ctypes.c_double)
        ok = fn(Jc.ctypes.data_as(ptr), bc.ctypes.data_as(ptr), x.ctypes.data_as(ptr))
        return ok, x
    return solve


def random_pattern(rng, n):
    """Entries zero (40 %), constant (10 %, 1 or a random value) or varying; a nonzero
    diagonal after a random permutation keeps it structurally regular."""
    kinds = rng.choice(3, size=(n, n), p=[0.4, 0.1, 0.5])
    perm = rng.permutation(n)
    kinds[np.arange(n), perm] = 2
    const = np.where(rng.random((n, n)) < 0.5, 1.0, rng.normal(size=(n, n)))
    return tuple(tuple(0.0 if kinds[i, j] == 0 else (float(const[i, j]) if kinds[i, j] == 1
                                                      else None) for j in range(n))
                 for i in range(n))


def matrix(rng, pattern, scale=None):
    n = len(pattern)
    A = rng.normal(size=(n, n)) * (scale if scale is not None else 1.0)
    return np.array([[A[i, j] if pattern[i][j] is None else pattern[i][j] for j in range(n)]
                     for i in range(n)])


@pytest.mark.parametrize("seed", [*range(4), *(pytest.param(s, marks=pytest.mark.slow)
                                                for s in range(4, 12))])
def test_random_structures_match_numpy(tmp_path, seed):
    # backward-stable solve: |x - x_np| / |x_np| within a few ulps times cond(J)
    rng = np.random.default_rng(seed)
    n = 1 + seed % 6
    pattern = random_pattern(rng, n)
    solve = build(tmp_path, pattern)
    checked = 0
    for _ in range(200):
        # rows of very different size make partial pivoting choose rows out of order
        J = matrix(rng, pattern, scale=10.0 ** rng.uniform(-3, 3, size=(n, 1)))
        b = rng.normal(size=n)
        ok, x = solve(J, b)
        assert ok == (hadamard_ratio(J) >= THRESHOLD)
        if not ok:
            assert np.all(x == 0)
            continue
        x_np = np.linalg.solve(J, b)
        cond = np.linalg.cond(J)
        assert np.linalg.norm(x - x_np) <= 1e-14 * cond * np.linalg.norm(x_np) + 1e-300
        checked += 1
    assert checked > 20


def test_pivoting_is_needed_and_done(tmp_path):
    # a tiny leading entry: elimination without row exchanges loses every digit here
    pattern = ((None, None, 0.0), (None, None, None), (0.0, None, None))
    solve = build(tmp_path, pattern)
    J = np.array([[1e-18, 1.0, 0.0], [1.0, 1.0, 2.0], [0.0, 3.0, 1.0]])
    b = np.array([1.0, 2.0, 3.0])
    ok, x = solve(J, b)
    assert ok
    # against the exact solution (rational arithmetic); x[1] is 0 in exact arithmetic, so
    # the bound is normwise: partial pivoting is backward stable, |x - x*| <= c·u·cond(J)·|x*|
    # with c a small multiple of n (8 here); without the exchanges x[0] is off by ~1
    def rational(a):
        return sympy.Matrix(len(a), a.size // len(a),
                            [sympy.Rational(*float(v).as_integer_ratio()) for v in a.ravel()])
    exact = np.array(rational(J).LUsolve(rational(b)).evalf(30).tolist(), dtype=float).ravel()
    bound = 8 * np.finfo(float).eps * np.linalg.cond(J, np.inf) * np.abs(exact).max()
    assert np.abs(x - exact).max() <= bound


def test_every_permutation_matrix(tmp_path):
    # J a permutation matrix (all varying): each needs its own sequence of exchanges
    n = 4
    solve = build(tmp_path, tuple(tuple(None for _ in range(n)) for _ in range(n)))
    b = np.arange(1.0, n + 1)
    for perm in itertools.permutations(range(n)):
        J = np.eye(n)[list(perm)]
        ok, x = solve(J, b)
        assert ok and np.array_equal(x, np.linalg.solve(J, b))


def test_singular_cases_return_zero(tmp_path):
    n = 3
    dense = tuple(tuple(None for _ in range(n)) for _ in range(n))
    solve = build(tmp_path, dense)
    b = np.ones(n)
    for J in (np.zeros((n, n)),  # every column zero
              np.array([[1.0, 0, 2], [0, 0, 1], [3, 0, 1]]),  # one zero column
              np.array([[1.0, 2, 3], [2, 4, 6], [1, 0, 1]]),  # rank 2
              np.array([[1.0, 1, 0], [1, 1 + 1e-9, 0], [0, 0, 1]])):  # nearly rank 2
        ok, x = solve(J, b)
        assert ok == (hadamard_ratio(J) >= THRESHOLD) and not ok
        assert np.all(x == 0)
    # a column zero for every q: the kernel still compiles and always reports singular
    solve0 = build(tmp_path, ((None, 0.0), (None, 0.0)), "z")
    ok, x = solve0(np.array([[1.0, 0], [2, 0]]), np.ones(2))
    assert not ok and np.all(x == 0)


def test_threshold_is_the_hadamard_ratio(tmp_path):
    # J = rotation · diag(1, s): Hadamard ratio s / sqrt(...) crosses the threshold
    solve = build(tmp_path, ((None, None), (None, None)))
    c, s = np.cos(0.3), np.sin(0.3)
    for eps in (0.5e-4, 0.99e-4, 1.01e-4, 2e-4):
        J = np.array([[c, -s], [s, c]]) @ np.array([[1.0, 1.0], [0.0, eps]])
        ok, _ = solve(J, np.ones(2))
        assert ok == (hadamard_ratio(J) >= THRESHOLD)


def test_plan_skips_structural_zeros():
    # a lower-triangular J needs no exchange and no fill: fewer operations than dense
    n = 6
    lower = tuple(tuple(None if j <= i else 0.0 for j in range(n)) for i in range(n))
    dense = tuple(tuple(None for _ in range(n)) for _ in range(n))
    assert lu_plan.cost(lower) < lu_plan.cost(dense) / 3
    assert lu_plan.plan(dense) == tuple(range(n))
