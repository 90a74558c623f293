"""Reading a spec's desired behaviour: the impedance M, B, K (numbers, run-time inputs or
expressions of the impedance language), the command set {c} and the null-space posture
impedance, each checked where it sits (file, line, key)."""

import numpy as np

from ..contracts import Task
from . import matrix
from .expr import RESERVED
from .description import (GAIN_MAX, LENGTH_MAX, Command, Expression, Impedance, Nonlinear,
                          NullSpace, is_identifier)
from .yamlsrc import Map, Seq

__all__ = ["impedance", "null_space", "commands"]


def _spd_matrix(at, m, task=None, semidefinite=False):
    """Scalar, diagonal list, full matrix or rigid-body ``{m, I}`` (eq. 8) as an m×m array,
    checked by :func:`.matrix.square` (errors at its line); ``task`` None for a joint-space
    matrix (no rigid-body form)."""
    value = at.value()
    if isinstance(value, Map):
        body = at.mapping({"m", "I"}, required=("m", "I"))
        if task not in (Task.POSE, Task.PLANAR_POSE):
            raise at.error("the rigid-body form {m, I} needs task "
                           f"{Task.POSE!r} or {Task.PLANAR_POSE!r}")
        mass = at.child(body, "m").number(limit=GAIN_MAX)
        inertia = at.child(body, "I").number(limit=GAIN_MAX)
        mat = np.diag([mass] * task.linear + [inertia] * task.angular)
    elif isinstance(value, Seq) and value and all(isinstance(v, Seq) for v in value):
        mat = at.matrix(m, m, GAIN_MAX)
    elif isinstance(value, Seq):
        mat = at.vector(m, GAIN_MAX)
    else:
        mat = at.number(limit=GAIN_MAX)
    return matrix.square(mat, m, matrix.SEMIDEFINITE if semidefinite else matrix.DEFINITE,
                         at.error)


# names a command may not take: the error vectors and the expression language's functions
_RESERVED = RESERVED | {"c"}
_FORMS = {"K": ("potential", "force"), "B": ("dissipation", "force")}


def commands(at):
    """The command set {c}: ``name: {default, min, max}`` in spec order (docs/spec.md)."""
    value = at.value()
    if not isinstance(value, Map) or not value:
        raise at.error("expected a mapping of command names to {default, min, max}")
    out = []
    for name in value:
        cat = at.child(value, name)
        if not isinstance(name, str) or not is_identifier(name) or name in _RESERVED:
            raise cat.error(f"{name!r} cannot name a command: letters and digits with single _ "
                            f"between them, not a keyword nor one of {', '.join(sorted(_RESERVED))}")
        body = cat.mapping({"default", "min", "max"}, required=("default",))
        low, high = (cat.child(body, k).number(limit=GAIN_MAX) if k in body else None
                     for k in ("min", "max"))
        default = cat.child(body, "default").number(limit=GAIN_MAX)
        if (low is not None and default < low) or (high is not None and default > high):
            raise cat.child(body, "default").error(
                f"default {default:g} is outside [{'-inf' if low is None else f'{low:g}'}, "
                f"{'inf' if high is None else f'{high:g}'}]")
        out.append(Command(name, default, low, high))
    return tuple(out)


def _expression(at):
    """One expression of the impedance language (a string, or a number), unparsed: the
    law package parses it (impgen.spec.expr) and reports its errors at this line."""
    value = at.value()
    if isinstance(value, bool) or not isinstance(value, (str, int, float)):
        raise at.error("expected an expression (a string) or a number")
    text = value if isinstance(value, str) else repr(float(at.number(limit=GAIN_MAX)))
    return Expression(text, at.line, at.path)


def _has_text(value):
    return isinstance(value, str) or (isinstance(value, Seq) and any(map(_has_text, value)))


def _nonlinear(at, key, m):
    """K or B given by expressions (docs/spec.md, "Nonlinear impedance"), or None for the
    numeric forms: {potential|dissipation: P}, {force: [m expressions]}, or a matrix form
    (number, diagonal list, full matrix) with an expression among its entries."""
    value = at.value()
    if isinstance(value, Map) and "m" not in value and "I" not in value:
        body = at.mapping(set(_FORMS[key]))
        if len(body) != 1:
            raise at.error(f"give one of {', '.join(_FORMS[key])}")
        (kind,) = body
        fat = at.child(body, kind)
        if kind == "force":
            seq = fat.value()
            if not isinstance(seq, Seq) or len(seq) != m:
                raise fat.error(f"expected a list of {m} expressions, one per task coordinate")
            return Nonlinear(kind, tuple(_expression(fat.child(seq, i)) for i in range(m)))
        return Nonlinear(kind, (_expression(fat),))
    if not _has_text(value):
        return None
    zero = Expression("0", at.line, at.path)
    if isinstance(value, Seq) and value and all(isinstance(v, Seq) for v in value):
        if len(value) != m or any(len(row) != m for row in value):
            raise at.error(f"expected a {m}x{m} matrix (a list of {m} rows of {m})")
        rows = [at.child(value, i) for i in range(m)]
        exprs = [_expression(r.child(r.value(), j)) for r in rows for j in range(m)]
    elif isinstance(value, Seq):
        if len(value) != m:
            raise at.error(f"expected {m} diagonal entries, got {len(value)}")
        exprs = [_expression(at.child(value, i)) if i == j else zero
                 for i in range(m) for j in range(m)]
    else:
        exprs = [_expression(at) if i == j else zero for i in range(m) for j in range(m)]
    return Nonlinear("matrix", tuple(exprs))


def impedance(at, m, task, need_m):
    value = at.mapping({"M", "B", "K", "runtime"}, required=("B", "K"))
    runtime = ()
    if "runtime" in value:
        rat = at.child(value, "runtime")
        seq = rat.value()
        if not isinstance(seq, Seq):
            raise rat.error("expected a list of names among M, B, K")
        runtime = tuple(rat.child(seq, i).string(("M", "B", "K")) for i in range(len(seq)))
        if len(set(runtime)) != len(runtime):
            raise rat.error("names in 'runtime' must not repeat")
        runtime = tuple(k for k in ("M", "B", "K") if k in runtime)
    mats = {}
    for key in ("M", "B", "K"):
        nonlinear = _nonlinear(at.child(value, key), key, m) if key in value else None
        if nonlinear is not None and key == "M":
            raise at.child(value, key).error("M must be numbers: expressions and commands "
                                             "may appear in K and B")
        if nonlinear is not None and key in runtime:
            raise at.child(value, key).error(f"{key} is given as expressions and listed in "
                                             "'runtime': choose one")
        if nonlinear is not None:
            mats[key] = nonlinear
        elif key in value:
            mats[key] = _spd_matrix(at.child(value, key), m, task, semidefinite=(key == "B"))
        elif key == "M" and (need_m and "M" not in runtime):
            raise at.error("missing key 'M' (the desired inertia, needed by law 'impedance')")
        else:
            mats[key] = None
    for key in runtime:
        mats[key] = None  # a run-time value replaces any compile-time one
    return Impedance(mats["M"], mats["B"], mats["K"], runtime)


def null_space(at, n):
    value = at.mapping({"K", "B", "q_rest"}, required=("K", "B", "q_rest"))
    K = _spd_matrix(at.child(value, "K"), n, semidefinite=True)
    B = _spd_matrix(at.child(value, "B"), n, semidefinite=True)
    q_rest = at.child(value, "q_rest").vector(n, LENGTH_MAX)
    return NullSpace(K, B, q_rest)
