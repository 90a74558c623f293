"""One reader for "a number, a diagonal or a matrix → a checked m×m": the spec's M, B, K
and null-space K, B (:mod:`.behaviour`, errors at the spec's file and line), the run-time
gains of ``impgen simulate`` and ``simulate(gains=...)``, and the stiffnesses of ``impgen
analyze``, with the definiteness a caller asks for as a parameter.

The command line spells a matrix one way (:func:`numbers`): a number (times the identity),
m comma-separated values (a diagonal) or m·m comma-separated values (row-major, as the C
takes it), so that no shell needs quoting. Rows separated by ';' (``a,b;c,d``) are an
accepted, deprecated alias that prints one warning line on stderr.
"""

import sys

import numpy as np

from ..errors import ImpgenError

__all__ = ["DEFINITE", "SEMIDEFINITE", "square", "numbers", "parse"]

DEFINITE, SEMIDEFINITE = "positive definite", "positive semidefinite"
# Relative to the largest entry: symmetric to rounding, and an eigenvalue that rounding
# alone could move across zero counts as zero (not definite, still semidefinite).
TOL = 1e-12


def _fmt(values):
    return ", ".join(f"{v:.6g}" for v in values)


def square(value, m, rule, fail):
    """``value`` as a symmetric m×m float array, checked.

    ``value``: a number (value·1), m numbers (a diagonal), m·m numbers (row-major) or m
    rows of m numbers (nested lists or an m×m array). It must be finite, symmetric to
    ``TOL`` of its largest entry and ``rule`` (:data:`DEFINITE` or :data:`SEMIDEFINITE`);
    otherwise ``fail(message)`` (an exception, e.g. a SpecError at the value's line) is
    raised. The checks work on the matrix divided by its largest entry, so that nothing
    overflows."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise fail(f"expected a number, {m} diagonal values or {m} rows of {m} numbers") from None
    if a.ndim == 0:
        mat = np.diag(np.full(m, float(a)))
    elif a.shape == (m,):
        mat = np.diag(a)
    elif a.shape in ((m * m,), (m, m)):
        mat = a.reshape(m, m)
    else:
        count = a.size
        got = (f"{len(a)} row{'' if len(a) == 1 else 's'} of {a.shape[1]}" if a.ndim == 2
               else f"{count} value{'' if count == 1 else 's'}")
        raise fail(f"expected a number, {m} diagonal values or the {m * m} values of a "
                   f"{m}x{m} matrix (row-major); got {got}")
    if not np.all(np.isfinite(mat)):
        raise fail("must be finite")
    scale = np.abs(mat).max()
    unit = mat / scale if scale > 0 else mat
    if np.abs(unit - unit.T).max() > TOL:
        raise fail("must be symmetric")
    unit = 0.5 * unit + 0.5 * unit.T
    try:
        eig = np.linalg.eigvalsh(unit) * scale
    except np.linalg.LinAlgError as exc:
        raise fail(f"its eigenvalues cannot be computed ({exc})") from None
    if rule == SEMIDEFINITE and eig.min() < -TOL * scale:
        raise fail(f"must be {rule} (eigenvalues {_fmt(eig)})")
    if rule == DEFINITE and (scale == 0 or eig.min() <= TOL * scale):
        raise fail(f"must be {rule} (eigenvalues {_fmt(eig)})")
    return 0.5 * mat + 0.5 * mat.T


def numbers(text, option):
    """The command line's spelling of a matrix, ``text``, as a number or a list of numbers
    for :func:`square`; the deprecated ``a,b;c,d`` as a list of rows, with one warning line
    on stderr. An :class:`ImpgenError` naming ``option`` if a value is not a number."""
    def row(part):
        try:
            values = [float(v) for v in part.split(",") if v.strip()]
        except ValueError:
            values = []
        if not values:
            raise ImpgenError(f"{option}: expected a number, a diagonal a,b,... or a matrix "
                              f"a,b,c,d (row-major), got {text!r}")
        return values

    parts = [part for part in text.split(";") if part.strip()] if ";" in text else [text]
    rows = [row(part) for part in parts] or [row("")]
    if ";" in text:
        flat = ",".join(v.strip() for part in parts for v in part.split(",") if v.strip())
        print(f"warning: {option}: rows separated by ';' are deprecated; give the values "
              f"row-major, comma-separated: {flat}", file=sys.stderr)
    if len(rows) > 1:
        return rows
    return rows[0][0] if len(rows[0]) == 1 else rows[0]


def parse(text, m, rule, option):
    """The command line's ``option`` ``text`` as a checked m×m matrix (:func:`numbers`,
    then :func:`square`); an :class:`ImpgenError` naming the option otherwise."""
    return square(numbers(text, option), m, rule, lambda message: ImpgenError(
        f"{option}: {message}"))
