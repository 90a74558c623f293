"""Reading a spec's desired behaviour: the impedance M, B, K (numbers, run-time inputs or
expressions of the impedance language, each parsed here once), the command set {c}, the
null-space posture impedance and the joint-limit potential, each checked where it sits (file,
line, key)."""

import numpy as np

from ..contracts import Task
from ..errors import SpecError
from . import expr, matrix
from .description import (ERROR, GAIN_MAX, LENGTH_MAX, Command, Expression, Impedance,
                          JointLimitPotential, Nonlinear, NullSpace, is_identifier)
from .yamlsrc import Map, Seq

__all__ = ["impedance", "null_space", "commands", "joint_limit_potential"]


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
_RESERVED = expr.RESERVED | {"c"}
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


def _expression(at, scope):
    """One expression of the impedance language (a string, or a number) as (Expression,
    :class:`~impgen.spec.expr.Parsed`): parsed and checked against ``scope`` here, once,
    its errors at this line."""
    value = at.value()
    if isinstance(value, bool) or not isinstance(value, (str, int, float)):
        raise at.error("expected an expression (a string) or a number")
    text = value if isinstance(value, str) else repr(float(at.number(limit=GAIN_MAX)))
    return Expression(text, at.line, at.path), expr.parse(text, at, scope)


def _form(kind, pairs):
    """The Nonlinear of ``kind`` from (Expression, Parsed) pairs."""
    return Nonlinear(kind, tuple(e for e, _ in pairs), tuple(p for _, p in pairs))


def _has_text(value):
    return isinstance(value, str) or (isinstance(value, Seq) and any(map(_has_text, value)))


def _nonlinear(at, key, m, commands):
    """K or B given by expressions (docs/spec.md, "Nonlinear impedance"), or None for the
    numeric forms: {potential|dissipation: P}, {force: [m expressions]}, or a matrix form
    (number, diagonal list, full matrix) with an expression among its entries. A form of
    the error reads its error vector (``e`` for K, ``de`` for B) and the ``commands``; a
    matrix, the commands alone."""
    value = at.value()
    names = tuple(c.name for c in commands)
    if isinstance(value, Map) and "m" not in value and "I" not in value:
        body = at.mapping(set(_FORMS[key]))
        if len(body) != 1:
            raise at.error(f"give one of {', '.join(_FORMS[key])}")
        (kind,) = body
        fat = at.child(body, kind)
        scope = expr.Scope({ERROR[key]: m}, names)
        if kind == "force":
            seq = fat.value()
            if not isinstance(seq, Seq) or len(seq) != m:
                raise fat.error(f"expected a list of {m} expressions, one per task coordinate")
            return _form(kind, [_expression(fat.child(seq, i), scope) for i in range(m)])
        return _form(kind, [_expression(fat, scope)])
    if not _has_text(value):
        return None
    scope = expr.Scope({}, names)
    zero = Expression("0", at.line, at.path), expr.parse("0", at, scope)
    if isinstance(value, Seq) and value and all(isinstance(v, Seq) for v in value):
        if len(value) != m or any(len(row) != m for row in value):
            raise at.error(f"expected a {m}x{m} matrix (a list of {m} rows of {m})")
        rows = [at.child(value, i) for i in range(m)]
        pairs = [_expression(r.child(r.value(), j), scope) for r in rows for j in range(m)]
    elif isinstance(value, Seq):
        if len(value) != m:
            raise at.error(f"expected {m} diagonal entries, got {len(value)}")
        pairs = [_expression(at.child(value, i), scope) if i == j else zero
                 for i in range(m) for j in range(m)]
    else:
        diagonal = _expression(at, scope)
        pairs = [diagonal if i == j else zero for i in range(m) for j in range(m)]
    return _form("matrix", pairs)


def impedance(at, m, task, need_m, commands=()):
    """M, B and K (eq. 11) as an :class:`Impedance`; expressions in K and B may read the
    ``commands`` (the spec's {c}, read before)."""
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
        nonlinear = (_nonlinear(at.child(value, key), key, m, commands) if key in value
                     else None)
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


def _per_joint(at, joints, limit):
    """One number for every joint, or a list of one per joint, each finite, > 0 and at
    most ``limit``: n numbers."""
    value, n = at.value(), len(joints)
    if not isinstance(value, Seq):
        return (at.number(lo=0.0, lo_open=True, limit=limit),) * n
    if len(value) != n:
        raise at.error(f"expected a number or a list of {n} numbers (one per joint: "
                       f"{', '.join(j.name for j in joints)}), got a list of {len(value)}")
    return tuple(at.child(value, i).number(lo=0.0, lo_open=True, limit=limit)
                 for i in range(n))


def joint_limit_potential(at, joints, m, joint_lines):
    """``joint_limit_potential: {margin, gain, null_space_only}`` (docs/spec.md): margin
    (rad or m) and gain (N·m/rad or N/m), one number or one per joint, each > 0; the
    margin at most half of each joint's range [lower, upper], which every joint must have
    (a joint without is refused at its line ``joint_lines[i]`` under ``joints``, or, for a
    URDF's joints, ``joint_lines`` None, at this key's line); ``null_space_only`` only on a
    redundant arm (more joints than the ``m`` task coordinates)."""
    def joint_error(i, message):
        if joint_lines is None:
            return at.error(message)
        return SpecError(message, at.file, joint_lines[i], f"joints[{i}]")

    value = at.mapping({"margin", "gain", "null_space_only"}, required=("margin", "gain"))
    n = len(joints)
    margin = _per_joint(at.child(value, "margin"), joints, LENGTH_MAX)
    gain = _per_joint(at.child(value, "gain"), joints, GAIN_MAX)
    only = False
    if "null_space_only" in value:
        oat = at.child(value, "null_space_only")
        only = oat.boolean()
        if only and m >= n:
            raise oat.error(
                f"this arm has no null space: its {n} joints and {m} task coordinates make J "
                "square (or tall), so every joint torque moves the end-point and a "
                "projection into the null space of J would remove the whole potential; "
                "null_space_only needs a redundant arm (more joints than task coordinates). "
                "Leave it out (or false): the potential then acts on the whole torque")
    lower, upper = [], []
    for i, joint in enumerate(joints):
        lo, hi = joint.limits.lower, joint.limits.upper
        if lo is None or hi is None:
            missing = " and ".join(k for k, v in (("lower", lo), ("upper", hi)) if v is None)
            raise joint_error(i, f"joint {joint.name!r} has no {missing} position limit: "
                                 "joint_limit_potential needs both limits of every joint "
                                 "(<limit lower= upper=> in a URDF, limits: {lower, upper} "
                                 "under joints)")
        half = 0.5 * hi - 0.5 * lo
        if margin[i] > half:
            raise at.child(value, "margin").error(
                f"margin {margin[i]:g} of joint {joint.name!r} is more than half its range "
                f"[{lo:g}, {hi:g}] ({half:g}): the potential would act at every position")
        lower.append(float(lo))
        upper.append(float(hi))
    return JointLimitPotential(margin, gain, tuple(lower), tuple(upper), only)
