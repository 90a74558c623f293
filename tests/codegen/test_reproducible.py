"""Generated files do not depend on the machine: the same bytes under every OpenBLAS kernel
and thread count, equal to the committed ``generated/``; impgen.exact's constants are the
correctly rounded values of their exact expressions."""

import os
import signal
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from fractions import Fraction

import numpy as np
import pytest
import sympy

from impgen import exact

from support.cases import ROOT  # noqa: E402
SPECS = sorted((ROOT / "specs").glob("*.yaml"))
# OpenBLAS kernels with different dgemm/ddot code (SSE3, AVX2, AVX-512, Zen's AVX2 tuning)
CORES = ("Prescott", "Haswell", "SkylakeX", "Zen")
THREADS = ("1", "2")

_COMPILE_ALL = """
import sys
from pathlib import Path
from impgen.pipeline import compile_spec
out = Path(sys.argv[1])
for spec in sys.argv[2:]:
    compile_spec(spec, out / Path(spec).stem)
"""
_PROBE = "import numpy as np; a = np.random.rand(64, 64); a @ a; np.linalg.inv(a + 64 * np.eye(64))"


def _env(core, threads):
    env = dict(os.environ, OPENBLAS_CORETYPE=core, OPENBLAS_NUM_THREADS=threads,
               OPENBLAS_VERBOSE="0", PYTHONPATH=str(ROOT))
    return env


def _runnable(core):
    """False only when this CPU cannot execute the kernel (it dies of SIGILL)."""
    proc = subprocess.run([sys.executable, "-c", _PROBE], env=_env(core, "1"),
                          capture_output=True)
    assert proc.returncode in (0, -signal.SIGILL), proc.stderr.decode()
    return proc.returncode == 0


def _regenerate(core, threads, out):
    subprocess.run([sys.executable, "-c", _COMPILE_ALL, str(out), *map(str, SPECS)],
                   env=_env(core, threads), cwd=ROOT, check=True, capture_output=True)
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*"))
            if p.is_file()}


@pytest.mark.slow
@pytest.mark.parametrize("every", [False, pytest.param(True, marks=pytest.mark.campaign)],
                         ids=["two", "every"])
def test_same_bytes_under_every_blas_kernel(tmp_path, every):
    """make test: the last kernel of CORES this CPU runs other than the baseline, on two
    threads (the baseline's bytes: test_committed_generated_is_current, in-process); the
    campaign: every kernel on one and on two threads."""
    committed = {f"{s.stem}/{p.name}": p.read_bytes() for s in SPECS
                 for p in sorted((ROOT / "generated" / s.stem).iterdir()) if p.is_file()}
    cores = [c for c in CORES if _runnable(c)]
    assert "Prescott" in cores  # the baseline kernel runs on every x86-64 processor
    runs = ([(c, t) for c in cores for t in THREADS] if every
            else [(cores[-1], "2")])
    with ThreadPoolExecutor(max_workers=2) as pool:
        outs = list(pool.map(lambda ct: _regenerate(*ct, tmp_path / "-".join(ct)), runs))
    for (core, threads), files in zip(runs, outs):
        changed = sorted(k for k in committed.keys() | files.keys()
                         if committed.get(k) != files.get(k))
        assert not changed, f"OPENBLAS_CORETYPE={core} OPENBLAS_NUM_THREADS={threads}: {changed}"


# ---------------------------------------------------------------- impgen.exact

def _nearest(value):
    """The double nearest a sympy number (evaluated to 60 digits), by the Fraction route."""
    return float(Fraction(str(sympy.N(value, 60))))


def test_cos_sin_and_atan2_correctly_rounded():
    rng = np.random.default_rng(0)
    for x in np.concatenate([rng.uniform(-10, 10, 200), [1e-8, 3.0, 1e4, -1e-14]]):
        c, s = exact.cos_sin(x)
        X = sympy.Rational(Fraction(float(x)))
        assert (c, s) == (_nearest(sympy.cos(X)), _nearest(sympy.sin(X)))
        y = rng.normal()
        assert exact.atan2(y, x) == _nearest(sympy.atan2(sympy.Rational(Fraction(y)), X))


def test_cos_sin_snaps_quarter_turns():
    assert exact.cos_sin(np.pi / 2) == (0.0, 1.0)
    assert exact.cos_sin(-np.pi) == (-1.0, 0.0)
    assert exact.cos_sin(1.5707963, snap=1e-6) == (0.0, 1.0)
    assert exact.cos_sin(1.5707963) != (0.0, 1.0)


def test_matmul_inv_dot_unit_are_rounded_once():
    rng = np.random.default_rng(1)
    for _ in range(20):
        A, B = rng.normal(size=(4, 4)), rng.normal(size=(4, 3))
        exactA = sympy.Matrix(4, 4, [sympy.Rational(Fraction(v)) for v in A.ravel()])
        exactB = sympy.Matrix(4, 3, [sympy.Rational(Fraction(v)) for v in B.ravel()])
        want = np.array((exactA * exactB).applyfunc(_nearest).tolist(), dtype=float)
        assert np.array_equal(exact.matmul(A, B), want)
        want = np.array(exactA.inv().applyfunc(_nearest).tolist(), dtype=float)
        assert np.array_equal(exact.inv(A), want)
        a, b = A[0], A[1]
        assert exact.dot(a, b) == _nearest(sum(sympy.Rational(Fraction(u)) * sympy.Rational(
            Fraction(v)) for u, v in zip(a, b)))
        norm = sympy.sqrt(sum(sympy.Rational(Fraction(u)) ** 2 for u in a))
        assert np.array_equal(exact.unit(a), [_nearest(sympy.Rational(Fraction(u)) / norm)
                                              for u in a])
    with pytest.raises(ZeroDivisionError):
        exact.inv([[1.0, 2.0], [2.0, 4.0]])


def test_congruence_is_symmetric_and_rounded_once():
    rng = np.random.default_rng(2)
    R = exact.rpy_matrix(rng.uniform(-3, 3, 3))
    A = rng.normal(size=(3, 3))
    A = A + A.T
    out = exact.congruence(R, A)
    assert np.array_equal(out, out.T)
    Rs = sympy.Matrix(3, 3, [sympy.Rational(Fraction(v)) for v in R.ravel()])
    As = sympy.Matrix(3, 3, [sympy.Rational(Fraction(v)) for v in A.ravel()])
    want = np.array((Rs * As * Rs.T).applyfunc(_nearest).tolist(), dtype=float)
    assert np.array_equal(np.triu(out), np.triu(want))
