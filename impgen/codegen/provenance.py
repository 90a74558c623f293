"""Where the constants of the generated functions come from: the comment
``/* impedance.K[0][0], N/m */`` after a constant that is a number of the spec.

The C sees only numbers, and a number can equal a spec entry by coincidence (the 0.5 of a
half, a status code, a product of two entries), so the value alone says nothing. Instead the
laws are built a second time, from a shadow spec in which every spec number v named here
(:func:`_entries`) is moved to a nearby value f(v) (:func:`shifted`), and a constant is named
only when it moves with an entry. The constants of each generated function are paired with
those at the same places of its shadow (the same instructions in the same order but for
constants; c·x that CasADi writes as x + x or -x counts as c·x); a constant is labelled with
the entries of value v (or -v) when it is v in the build and f(v) (or -f(-v)) at every place
it is read in the shadow. A literal of impgen's own stays put and is never labelled; a
product, sum or inverse of entries moves, but not to the f of one entry (f shifts each value
by its own few parts in 1e7); where the shadow's function differs in shape (a value moved off
an exact relation that shaped the build), that function keeps no labels. Comments change no
instruction, and they depend on the spec only; the cost is that second build of the laws.

Not labelled: angles and axes (rpy, DH alpha and theta: they enter through exact sin/cos and
snapping, and reach the C only through products), link inertia entries (held about the
centre of mass in link axes, turned from the frame the spec may give them in), joint limits
and command defaults (which reach the C only through the rounded default hold damping, or
not at all), torque limits (written where they are read, see templates/saturate.c), and
numbers inside expressions.
"""

import dataclasses
import hashlib
import struct
from typing import NamedTuple

import casadi as cs
import numpy as np

from .. import progress
from ..arm import model as model_mod
from ..law import build_laws
from ..law.step import build_step
from ..spec.description import DH, Nonlinear
from .emit import instructions

__all__ = ["shifted", "notes", "Notes", "StepNotes"]

MAX_NAMES = 3  # entries a comment lists (the rest are counted)


def shifted(v):
    """The shadow value of spec number ``v``: v·(1 + δ), δ in [2^-22, 2^-21) from a hash of
    |v| (the same for equal values, so equal entries stay equal; odd in v); 0, ±1 and ±2,
    which CasADi's simplifications treat apart (x·1 = x, 2·x = x + x, ...), are left as they
    are."""
    v = float(v)
    if abs(v) in (0.0, 1.0, 2.0):
        return v
    h = int.from_bytes(hashlib.sha256(struct.pack("<d", abs(v))).digest()[:6], "little")
    return v * (1.0 + (1.0 + h / 2.0**48) * 2.0**-22)


class _Move:
    """``move(name, unit, v)`` applied to numbers, vectors and matrices of a spec."""

    def __init__(self, move):
        self.one = move

    def vec(self, key, values, unit):
        return tuple(self.one(f"{key}[{i}]", unit, v) for i, v in enumerate(values))

    def mat(self, key, a, units):
        """``units(r, c)``: the unit of entry (r, c), or None."""
        a = np.asarray(a, dtype=float)
        return np.array([[self.one(f"{key}[{r}][{c}]", units(r, c), a[r, c])
                          for c in range(a.shape[1])] for r in range(a.shape[0])])


def _joint(m, i, j):
    """Joint ``j`` (index ``i``) with its origin or DH lengths, link mass and centre of
    mass and friction moved by ``m`` (:class:`_Move`)."""
    key, u = f"joints[{i}]", j.type.units  # (q, qd, qdd, tau, damping)
    p = j.placement
    if isinstance(p, DH):
        p = dataclasses.replace(p, a=m.one(f"{key}.dh.a", "m", p.a),
                                d=m.one(f"{key}.dh.d", "m", p.d))
    else:
        p = dataclasses.replace(p, xyz=m.vec(f"{key}.origin.xyz", p.xyz, "m"))
    inertial = dataclasses.replace(
        j.inertial, mass=m.one(f"{key}.link.mass", "kg", j.inertial.mass),
        com=m.vec(f"{key}.link.com", j.inertial.com, "m"))
    f = j.friction
    friction = dataclasses.replace(
        f, viscous=m.one(f"{key}.friction.viscous", u[4], f.viscous),
        coulomb=m.one(f"{key}.friction.coulomb", u[3], f.coulomb),
        eps=m.one(f"{key}.friction.eps", u[1], f.eps))
    return dataclasses.replace(j, placement=p, inertial=inertial, friction=friction)


def _gains(m, spec):
    """The compiled-in impedance M, B, K and the posture impedance, moved by ``m``."""
    angular = [r >= spec.task.linear for r in range(spec.task.m)]

    def task_units(key):  # the unit of entry (r, c) where row and column are of one kind
        units = spec.task.units()[key].split(", ")  # one per row, or one for all
        return lambda r, c: units[min(r, len(units) - 1)] if angular[r] == angular[c] else None

    gains = {k: m.mat(f"impedance.{k}", getattr(spec.impedance, k), task_units(k))
             for k in "MBK" if getattr(spec.impedance, k) is not None
             and not isinstance(getattr(spec.impedance, k), Nonlinear)}
    out = {"impedance": dataclasses.replace(spec.impedance, **gains)}
    if spec.null_space is not None:
        ns, kinds = spec.null_space, [j.type for j in spec.joints]

        def joint_units(unit):  # the unit of entry (r, c) of joints of one kind
            return lambda r, c: unit(kinds[r].units) if kinds[r] == kinds[c] else None

        out["null_space"] = dataclasses.replace(
            ns, K=m.mat("null_space.K", ns.K, joint_units(lambda u: f"{u[3]}/{u[0]}")),
            B=m.mat("null_space.B", ns.B, joint_units(lambda u: u[4])),
            q_rest=tuple(m.one(f"null_space.q_rest[{i}]", kinds[i].units[0], v)
                         for i, v in enumerate(ns.q_rest)))
    return out


def _entries(spec, move):
    """``spec`` with each named number v replaced by ``move(name, unit, v)``: gravity, joint
    origins (xyz) and DH lengths, link masses and centres of mass, friction, the tool
    offset, the compiled-in impedance and posture gains, q_rest, singular_threshold, the
    command bounds, hold_damping and the stateful step's (:func:`_stages`); the numbers the
    functions read. Names are the spec's
    keys (docs/spec.md)."""
    m = _Move(move)
    changes = dict(
        gravity=m.vec("gravity", spec.gravity, "m/s^2"),
        joints=tuple(_joint(m, i, j) for i, j in enumerate(spec.joints)),
        tool=dataclasses.replace(spec.tool, xyz=m.vec("tool.xyz", spec.tool.xyz, "m")),
        **_gains(m, spec),
        singular_threshold=move("singular_threshold", None, spec.singular_threshold),
        commands=tuple(dataclasses.replace(
            c, **{k: move(f"commands.{c.name}.{yaml}", None, getattr(c, k))
                  for k, yaml in (("low", "min"), ("high", "max"))
                  if getattr(c, k) is not None}) for c in spec.commands))
    if spec.hold_damping is not None:
        changes["hold_damping"] = tuple(move(f"hold_damping[{i}]", j.type.units[4], v)
                                        for i, (j, v) in enumerate(zip(spec.joints,
                                                                       spec.hold_damping)))
    if spec.stages is not None:
        changes["stages"] = _stages(move, spec.stages)
    return dataclasses.replace(spec, **changes)


def _stages(move, st):
    """The numbers of the stateful step's core: the tank's bounds, the command filter's
    time constant and the observer's gains (the tank's initial value, the rate limits and
    max_dt are written where the C reads them, from templates/)."""
    out = {}
    if st.energy_tank is not None:
        out["energy_tank"] = dataclasses.replace(
            st.energy_tank, **{k: move(f"stages.energy_tank.{yaml}", "J",
                                       getattr(st.energy_tank, k))
                               for k, yaml in (("low", "min"), ("high", "max"))})
    if st.command_filter is not None:
        out["command_filter"] = move("stages.command_filter", "s", st.command_filter)
    if st.observer is not None:
        out["observer"] = dataclasses.replace(st.observer, gain=tuple(
            move(f"stages.observer.gain[{i}]", "1/s", g) for i, g in enumerate(st.observer.gain)))
    return dataclasses.replace(st, **out)


# CasADi writes c·x as x + x for c = 2 and as -x for c = -1: where a value that the spec
# shifts gives such a c in the build, the shadow has c·x; both are read as c·x
_SCALED = {cs.OP_TWICE: 2.0, cs.OP_NEG: -1.0}


def _pairs(fa, fb):
    """{constant instruction of ``fa``: the set of values the shadow ``fb`` has at the
    places ``fa`` reads it}, or None when the two are not the same instructions but for
    constants (the same operations in the same order on corresponding operands)."""
    def body(fn):
        prog = instructions(fn)
        const = {v: x for op, v, _, x in prog if op == cs.OP_CONST}
        out = []
        for op, v, srcs, x in prog:
            if op in _SCALED:  # c·x with the implicit constant c
                const[("c", v)] = _SCALED[op]
                op, srcs = cs.OP_MUL, (("c", v), srcs[0])
            if op != cs.OP_CONST:
                out.append((op, v, srcs, x))
        return out, const

    (body_a, const_a), (body_b, const_b) = body(fa), body(fb)
    if len(body_a) != len(body_b):
        return None
    same, seen = {}, {}
    for (op, v, srcs, x), (op_b, v_b, srcs_b, x_b) in zip(body_a, body_b):
        if op != op_b or len(srcs) != len(srcs_b) or (
                op in (cs.OP_INPUT, cs.OP_OUTPUT) and x != x_b):
            return None
        for s, t in zip(srcs, srcs_b):
            if (s in const_a) != (t in const_b) or (s not in const_a and same.get(s) != t):
                return None
            if s in const_a:
                seen.setdefault(s, set()).add(const_b[t])
        same[v] = v_b
    return {k: moved for k, moved in seen.items() if not isinstance(k, tuple)}


def _label(names):
    """Comment text for the entries ``names`` [(name, unit or None)] of one value: the
    names joined by " = " (at most :data:`MAX_NAMES`, then how many more), with the unit
    after them, or after each where they differ."""
    shown, more = names[:MAX_NAMES], len(names) - MAX_NAMES
    units = list(dict.fromkeys(u for _, u in names if u))
    if more > 0:
        text = " = ".join(n for n, _ in shown) + f" and {more} more"
        return text + (f", {', '.join(units)}" if units else "")
    if len(set(u for _, u in names)) == 1:
        return " = ".join(n for n, _ in shown) + (f", {units[0]}" if units else "")
    return " = ".join(f"{n} ({u})" if u else n for n, u in shown)


def _name(value, to, named):
    """The comment for a constant that is ``value`` in the build and ``to`` in the shadow:
    the entries of value ``value`` (or -``value``) that the shadow moved to ``to``; None
    when there are none."""
    if value == to:
        return None
    names = [(n, u) for n, u in named.get(value, ()) if shifted(value) == to]
    names += [("-" + n, u) for n, u in named.get(-value, ()) if -shifted(-value) == to]
    return _label(names) if names else None


def _function_notes(fa, fb, named):
    """{constant instruction of ``fa``: comment} for the constants that are spec entries."""
    pairs = _pairs(fa, fb) if fb is not None else None
    out = {}
    for k, moved in (pairs or {}).items():
        if len(moved) == 1:
            text = _name(fa.instruction_constant(k), next(iter(moved)), named)
            if text is not None:
                out[k] = text
    return out


def _kernel_notes(ka, kb, named):
    """({(row, column) of J: comment} for J's constant entries, comment of the threshold)
    of kernel ``ka`` (:class:`impgen.law.Kernel`), ``kb`` its shadow."""
    if ka is None or kb is None or ka.n != kb.n:
        return {}, None
    cells = {}
    for r, (row_a, row_b) in enumerate(zip(ka.pattern, kb.pattern)):
        for c, (a, b) in enumerate(zip(row_a, row_b)):
            if (a is None) != (b is None):
                return {}, None
            text = _name(a, b, named) if a is not None else None
            if text is not None:
                cells[(r, c)] = text
    return cells, _name(ka.threshold, kb.threshold, named)


class Notes(NamedTuple):
    """Comments of one generated function's constants (:func:`notes`)."""

    function: dict  # {instruction index of law.function: text}
    hold: dict  # {instruction index of law.hold_function: text}
    kernel: dict  # {(row, column) of the kernel's J: text}
    threshold: str  # of the kernel's threshold, or None


class StepNotes(NamedTuple):
    """Comments of the stateful step's constants (:func:`notes`)."""

    core: dict  # {instruction index of step.core: text}
    init_check: dict  # {instruction index of step.init_check: text}


def notes(spec, laws, step=None):
    """({law name: :class:`Notes`}, :class:`StepNotes` or None): the constants of ``laws``
    and of ``step`` (:class:`impgen.law.step.Step` or None) that are numbers of ``spec``."""
    named = {}

    def move(name, unit, v):
        v = float(v)
        if shifted(v) != v:
            named.setdefault(v, []).append((name, unit))
        return shifted(v)

    with progress.phase("trace the constants to the spec"):
        shadow = _entries(spec, move)
        shadow_model = model_mod.build(shadow)
        frames = {law.name: law.frame for law in laws}
        shadow_laws = build_laws(shadow, shadow_model, frames)
        twin_step = build_step(shadow, shadow_model, shadow_laws) if step is not None else None
    twins = {law.name: law for law in shadow_laws}
    out = {}
    for law in laws:
        twin = twins.get(law.name)
        hold = (_function_notes(law.hold_function, twin and twin.hold_function, named)
                if law.hold_function is not None else {})
        out[law.name] = Notes(_function_notes(law.function, twin and twin.function, named),
                              hold, *_kernel_notes(law.kernel, twin and twin.kernel, named))
    if step is None:
        return out, None
    return out, StepNotes(
        _function_notes(step.core, twin_step.core, named),
        _function_notes(step.init_check, twin_step.init_check, named)
        if step.init_check is not None else {})
