"""impgen.spec.matrix, the one reader of "a number, a diagonal or a matrix → a checked m×m"
(the spec's M, B, K, simulate's run-time gains, analyze's stiffnesses): the spellings, the
two definiteness rules, scale invariance, and the command line's one syntax with its
deprecated ';' alias."""

import numpy as np
import pytest

from support.cases import close
from impgen.errors import ImpgenError
from impgen.spec import matrix
from impgen.spec.matrix import DEFINITE, SEMIDEFINITE


class Refused(Exception):
    pass


def _square(value, m=2, rule=DEFINITE):
    return matrix.square(value, m, rule, Refused)


def test_the_spellings_of_a_matrix():
    assert np.array_equal(_square(5.0, 3), 5 * np.eye(3))
    assert np.array_equal(_square([1.0, 2.0]), np.diag([1.0, 2.0]))
    assert np.array_equal(_square([2.0, 1.0, 1.0, 3.0]), [[2, 1], [1, 3]])  # row-major
    assert np.array_equal(_square([[2.0, 1.0], [1.0, 3.0]]), [[2, 1], [1, 3]])
    assert np.array_equal(_square(np.array([[2.0, 1.0], [1.0, 3.0]])), [[2, 1], [1, 3]])
    assert np.array_equal(_square([4.0], 1), [[4.0]])
    with pytest.raises(Refused, match=r"expected a number, 2 diagonal values or the 4 values "
                                      r"of a 2x2 matrix \(row-major\); got 3 values"):
        _square([1.0, 2.0, 3.0])
    with pytest.raises(Refused, match="got 3 rows of 3"):
        _square(np.eye(3))
    with pytest.raises(Refused, match="2 rows of 2 numbers"):
        _square([[1.0, 2.0], [3.0]])


def test_definite_and_semidefinite():
    psd = [[1.0, 1.0], [1.0, 1.0]]  # eigenvalues 0 and 2
    assert close(_square(psd, rule=SEMIDEFINITE), psd)
    with pytest.raises(Refused, match=r"must be positive definite \(eigenvalues 0, 2\)"):
        _square(psd)
    assert np.array_equal(_square(0.0, rule=SEMIDEFINITE), np.zeros((2, 2)))
    with pytest.raises(Refused, match="must be positive definite"):
        _square(0.0)
    with pytest.raises(Refused, match=r"must be positive semidefinite \(eigenvalues -1, 3\)"):
        _square([[1.0, 2.0], [2.0, 1.0]], rule=SEMIDEFINITE)
    with pytest.raises(Refused, match="must be symmetric"):
        _square([[1.0, 0.1], [0.0, 1.0]], rule=SEMIDEFINITE)
    for bad in (np.nan, np.inf, [1.0, -np.inf]):
        with pytest.raises(Refused, match="must be finite"):
            _square(bad, rule=SEMIDEFINITE)


def test_the_rules_do_not_depend_on_the_scale():
    """Judged on the matrix over its largest entry: 1e300 and 1e-300 multiples of the same
    matrix get the same answer, and nothing overflows."""
    base = np.array([[2.0, 1.0], [1.0, 3.0]])
    for scale in (1e-300, 1.0, 1e300):
        assert close(_square(scale * base) / scale, base)
    near = np.array([[1.0, 1.0], [1.0, 1.0 + 1e-13]])  # smallest eigenvalue 5e-14: rounding
    for scale in (1e-300, 1.0, 1e300):
        with pytest.raises(Refused, match="definite"):
            _square(scale * near)
        assert close(_square(scale * near, rule=SEMIDEFINITE) / scale, near)
    # asymmetry below 1e-12 of the largest entry is rounding: kept, as the symmetric part
    got = _square([[1.0, 0.5 + 1e-14], [0.5, 1.0]])
    assert np.array_equal(got, got.T) and close(got, [[1.0, 0.5], [0.5, 1.0]])


def test_command_line_spelling(capsys):
    assert close(matrix.parse("5", 3, SEMIDEFINITE, "--kx"), 5 * np.eye(3))
    assert close(matrix.parse("1,2", 2, SEMIDEFINITE, "--kx"), np.diag([1.0, 2.0]))
    assert close(matrix.parse("2,1,1,3", 2, SEMIDEFINITE, "--kx"), [[2, 1], [1, 3]])
    assert capsys.readouterr().err == ""
    for bad in ("1,2,3", "2,1;0,3", "a", "1,2;3", "", "-1"):
        with pytest.raises(ImpgenError, match="^--kx: "):
            matrix.parse(bad, 2, SEMIDEFINITE, "--kx")
    with pytest.raises(ImpgenError, match="^--gain K: must be positive definite"):
        matrix.parse("0", 2, DEFINITE, "--gain K")


def test_rows_with_semicolons_are_a_deprecated_alias(capsys):
    """``a,b;c,d`` still reads as the matrix it always meant, with one line on stderr that
    gives the new spelling."""
    assert close(matrix.parse("2,1;1,3", 2, SEMIDEFINITE, "--kx"), [[2, 1], [1, 3]])
    err = capsys.readouterr().err
    assert err == ("warning: --kx: rows separated by ';' are deprecated; give the values "
                   "row-major, comma-separated: 2,1,1,3\n")
    assert matrix.numbers("400,0; 0,300", "--gain K") == [[400.0, 0.0], [0.0, 300.0]]
    assert capsys.readouterr().err.count("\n") == 1
    assert matrix.numbers("1,2;", "--kx") == [1.0, 2.0]  # one row: the plain spelling
