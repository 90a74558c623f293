"""Straight-line C from a CasADi SX Function's instruction list: sin/cos pairing, the split
around a C kernel, the allocation of scalar locals, and the integer status (no CasADi
runtime, no globals)."""

import heapq
import re

import casadi as cs

from .real import REAL

__all__ = ["c_function_body", "instructions"]

# C text per operation: {0}, {1} the operands, {z} and {one} the precision's 0 and 1, and
# {name} the precision's C function for math operation `name` (codegen.real). Truth values
# are numbers (0 or 1), compared with zero rather than converted to _Bool.
_BINARY = {
    cs.OP_ADD: "{0}+{1}", cs.OP_SUB: "{0}-{1}", cs.OP_MUL: "{0}*{1}", cs.OP_DIV: "{0}/{1}",
    cs.OP_ATAN2: "{atan2}({0},{1})", cs.OP_FMIN: "{fmin}({0},{1})",
    cs.OP_FMAX: "{fmax}({0},{1})", cs.OP_COPYSIGN: "{copysign}({0},{1})",
    cs.OP_POW: "{pow}({0},{1})", cs.OP_CONSTPOW: "{pow}({0},{1})", cs.OP_LT: "({0}<{1})",
    cs.OP_LE: "({0}<={1})", cs.OP_EQ: "({0}=={1})", cs.OP_NE: "({0}!={1})",
    cs.OP_AND: "({0}!={z}&&{1}!={z})", cs.OP_OR: "({0}!={z}||{1}!={z})",
    cs.OP_IF_ELSE_ZERO: "({0}!={z}?{1}:{z})",
}
_UNARY = {
    cs.OP_ASSIGN: "{0}", cs.OP_NEG: "-{0}", cs.OP_SQ: "{0}*{0}", cs.OP_TWICE: "{0}+{0}",
    cs.OP_INV: "{one}/{0}", cs.OP_SQRT: "{sqrt}({0})", cs.OP_SIN: "{sin}({0})",
    cs.OP_COS: "{cos}({0})", cs.OP_TAN: "{tan}({0})", cs.OP_TANH: "{tanh}({0})",
    cs.OP_EXP: "{exp}({0})", cs.OP_LOG: "{log}({0})", cs.OP_FABS: "{fabs}({0})",
    cs.OP_NOT: "({0}=={z})", cs.OP_ACOS: "{acos}({0})", cs.OP_ASIN: "{asin}({0})",
    cs.OP_ATAN: "{atan}({0})", cs.OP_FLOOR: "{floor}({0})", cs.OP_CEIL: "{ceil}({0})",
    cs.OP_SIGN: "(({0})>{z}?{one}:(({0})<{z}?-{one}:({0})))",
}
_NAMES = re.compile(r"\{([a-z0-9]+)\}")

# The status output is an integer expression: Status codes chosen by if_else on truth values
# (law.setting), which CasADi spells as sums of if_else_zero terms. These operations compute
# it in int, {z0} and {z1} the zero of each operand's type (0 for an int, the precision's
# zero for a number); a comparison reads two numbers or two ints and gives an int in C.
_INT = {
    cs.OP_ADD: "{0}+{1}", cs.OP_SUB: "{0}-{1}", cs.OP_NEG: "-{0}", cs.OP_ASSIGN: "{0}",
    cs.OP_IF_ELSE_ZERO: "({0}!={z0}?{1}:0)", cs.OP_NOT: "({0}=={z0})",
    cs.OP_AND: "({0}!={z0}&&{1}!={z1})", cs.OP_OR: "({0}!={z0}||{1}!={z1})",
    cs.OP_LT: "({0}<{1})", cs.OP_LE: "({0}<={1})", cs.OP_EQ: "({0}=={1})",
    cs.OP_NE: "({0}!={1})",
}
_INT_MAX = 32767  # an int constant fits every C int (at least 16 bits)


def _text(op, operands, real, prefix):
    """C expression of operation ``op`` on the C ``operands`` in ``real``'s precision."""
    text = _BINARY[op] if op in _BINARY else _UNARY[op]
    values = {"z": real.zero, "one": real.one}
    for name in _NAMES.findall(text):
        if name not in values and not name.isdigit():
            try:
                values[name] = real.call(name, prefix)
            except KeyError:
                raise NotImplementedError(f"{name} has no {real.precision} C form in "
                                          "impgen") from None
    return text.format(*operands, **values)


def instructions(fn):
    """``fn``'s instructions as (op, value, sources, extra), values named by instruction."""
    producer, prog = {}, []
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        ins, outs = fn.instruction_input(k), fn.instruction_output(k)
        if op == cs.OP_OUTPUT:
            prog.append((op, None, (producer[ins[0]],), tuple(outs[:2])))
            continue
        if op == cs.OP_INPUT:
            prog.append((op, k, (), tuple(ins[:2])))
        elif op == cs.OP_CONST:
            prog.append((op, k, (), fn.instruction_constant(k)))
        elif op in _BINARY:
            prog.append((op, k, (producer[ins[0]], producer[ins[1]]), None))
        elif op in _UNARY:
            prog.append((op, k, (producer[ins[0]],), None))
        else:
            raise NotImplementedError(f"CasADi operation {op} has no C form in impgen")
        producer[outs[0]] = k
    return prog


def _pair_sincos(prog):
    """Move each cos(v) right after the sin(v) of the same v (and vice versa), so that
    the emitter computes both with one reduction."""
    first = {}
    for pos, (op, value, srcs, _) in enumerate(prog):
        if op in (cs.OP_SIN, cs.OP_COS):
            first.setdefault(srcs[0], []).append(pos)
    moved, out = set(), []
    for pos, ins in enumerate(prog):
        if pos in moved:
            continue
        out.append(ins)
        op, _, srcs, _ = ins
        if op in (cs.OP_SIN, cs.OP_COS):
            for other in first[srcs[0]]:
                if other != pos and other not in moved and prog[other][0] != op:
                    out.append(prog[other])
                    moved.add(other)
                    break
    return out


def _split(prog, late_inputs, kernel_outputs):
    """Order ``prog`` around a C kernel: first exactly what the kernel reads (the
    ``kernel_outputs``, which must not depend on ``late_inputs``), then everything else.

    Work that neither feeds the kernel nor needs its result comes after the kernel in
    program order, so the processor overlaps it with the kernel's latency.
    """
    producer = {ins[1]: ins for ins in prog if ins[1] is not None}
    needed = set()
    stack = [v for op, _, srcs, extra in prog
             if op == cs.OP_OUTPUT and extra[0] in kernel_outputs for v in srcs]
    while stack:
        v = stack.pop()
        if v not in needed:
            needed.add(v)
            stack.extend(producer[v][2])
    early, late = [], []
    for ins in prog:
        op, value, srcs, extra = ins
        feeds = value in needed or (op == cs.OP_OUTPUT and extra[0] in kernel_outputs)
        if feeds and op == cs.OP_INPUT and extra[0] in late_inputs:
            raise ValueError("a kernel input depends on the kernel's own result")
        (early if feeds else late).append(ins)
    return early, late


def _allocate(order):
    """Work-array slot of every value: linear scan, smallest free slot first."""
    last = {}
    for pos, (_, _, srcs, _) in enumerate(order):
        for v in srcs:
            last[v] = pos
    free, slot, size = [], {}, 0
    for pos, (_, value, srcs, _) in enumerate(order):
        for v in set(srcs):
            if last[v] == pos:
                heapq.heappush(free, slot[v])
        if value is not None:
            if free:
                slot[value] = heapq.heappop(free)
            else:
                slot[value], size = size, size + 1
    return slot, max(size, 1)


_ROLES = {  # per operand of an integer operation: v an int, t a truth (compared with zero,
    # of either type), c compared (two ints, or two numbers), n a number
    cs.OP_ADD: "vv", cs.OP_SUB: "vv", cs.OP_NEG: "v", cs.OP_ASSIGN: "v",
    cs.OP_IF_ELSE_ZERO: "tv", cs.OP_NOT: "t", cs.OP_AND: "tt", cs.OP_OR: "tt",
    cs.OP_LT: "cc", cs.OP_LE: "cc", cs.OP_EQ: "cc", cs.OP_NE: "cc",
}


def _integers(order, status):
    """Which values of ``order`` are C ints. An integer operation (:data:`_ROLES`) is an
    int when each of its readers is an int that reads it as an int or a truth, or compares
    it with another int or an integer constant, or is output ``status``; and each operand it
    reads as an int is an int or an integer constant.
    Returns (ints, {integer constant: its int literal}, the constants that only ints and
    the status read, which need no statement). NotImplementedError when output ``status``
    is neither an int nor an integer constant."""
    ops, readers = {}, {}
    for op, value, srcs, extra in order:
        if op == cs.OP_OUTPUT:
            roles = "s" if extra[0] == status else "n"
        else:
            ops[value] = (op, srcs, extra)
            roles = _ROLES.get(op, "n" * len(srcs))
        for v, role in zip(srcs, roles):
            readers.setdefault(v, []).append((value, role))
    literal = {v: str(int(x)) if x >= 0 else f"({int(x)})" for v, (op, _, x) in ops.items()
               if op == cs.OP_CONST and float(x).is_integer() and abs(x) <= _INT_MAX}
    ints = {v for v, (op, _, _) in ops.items() if op in _ROLES}

    def whole(v):  # an int or an integer constant
        return v in ints or v in literal

    def read_as_int(r, role):
        return role == "s" or (r in ints and role in "vt") or (
            r in ints and role == "c" and all(map(whole, ops[r][1])))

    changed = True
    while changed:  # drop the values that fail the rule until none does
        changed = False
        for v in sorted(ints):
            op, srcs, _ = ops[v]
            if not (all(read_as_int(r, role) for r, role in readers.get(v, ()))
                    and all(whole(s) for s, role in zip(srcs, _ROLES[op]) if role == "v")):
                ints.discard(v)
                changed = True
    if status is not None:
        result = next(srcs[0] for op, _, srcs, extra in order
                      if op == cs.OP_OUTPUT and extra[0] == status)
        if result not in ints and result not in literal:
            raise NotImplementedError("the status output is not an integer expression")
    unread = {v for v in literal if all(read_as_int(r, role) for r, role in readers[v])}
    return ints, literal, unread


def _sincos(sincos, real, order, pos, slot, kernel_at):
    """The call that computes the sin or cos at ``order[pos]`` and, when the next
    instruction is the other of the same argument (and the kernel does not run between
    them, at ``kernel_at``), that one too. Returns (C statement, next one done)."""
    op, value, srcs, _ = order[pos]
    nxt = order[pos + 1] if pos + 1 < len(order) else None
    paired = (nxt is not None and nxt[0] in (cs.OP_SIN, cs.OP_COS) and nxt[0] != op
              and nxt[2] == srcs and pos + 1 != kernel_at)
    out_s = slot[value] if op == cs.OP_SIN else (slot[nxt[1]] if paired else None)
    out_c = slot[value] if op == cs.OP_COS else (slot[nxt[1]] if paired else None)
    call = (f"{sincos}(w{slot[srcs[0]]}, " + (f"&w{out_s}" if out_s is not None else "&other")
            + ", " + (f"&w{out_c}" if out_c is not None else "&other") + ");")
    return (call if paired else f"{{ {real.type} other; {call} }}"), paired


class _Ints:
    """The int half of a body: which values are ints (:func:`_integers`), their locals
    ``i<k>`` (a linear scan of their own), and the value computed straight into the
    status output, the one that only the status reads."""

    def __init__(self, order, status, status_name, zero):
        self.values, self.literal, self.unread = _integers(order, status)
        reads = [v for _, _, srcs, _ in order for v in srcs]
        self.direct = {srcs[0] for op, _, srcs, x in order
                       if op == cs.OP_OUTPUT and x[0] == status and srcs[0] in self.values
                       and reads.count(srcs[0]) == 1}
        ints = self.values - self.direct
        self.slot = _allocate([(op, v if v in ints else None,
                                tuple(s for s in srcs if s in ints), x)
                               for op, v, srcs, x in order
                               if v in self.values or (op == cs.OP_OUTPUT and x[0] == status)
                               ])[0]
        self.status_name, self.zero = status_name, zero

    def declaration(self, indent):
        names = [f"i{i}" for i in sorted(set(self.slot.values()))]
        return [f"{indent}int " + ", ".join(names) + ";"] if names else []

    def read(self, v, role, number, others=()):
        """C text of value v read by an int in ``role`` (:data:`_ROLES`), its number
        local ``number`` if the int cannot read v as an int; and whether it does."""
        whole = [u in self.slot or u in self.literal for u in (v, *others)]
        if whole[0] and (role in "vts" or (role == "c" and all(whole))):
            return (f"i{self.slot[v]}" if v in self.slot else self.literal[v]), True
        return number, False

    def statement(self, op, value, srcs, number):
        """C statement of int ``value`` = ``op`` of ``srcs``; ``number(v)``: v's local."""
        args = [self.read(v, role, number(v), srcs) for v, role in zip(srcs, _ROLES[op])]
        text = _INT[op].format(*(a for a, _ in args), **{
            f"z{k}": "0" if is_int else self.zero for k, (_, is_int) in enumerate(args)})
        dest = self.status_name if value in self.direct else f"i{self.slot[value]}"
        return f"{dest} = {text};"


def c_function_body(fn, in_names, out_names, indent="  ", kernel=None, prefix=None,
                    precision="double", status=None, notes=None):
    """Straight-line C statements evaluating CasADi SX Function ``fn`` in ``precision``.

    Inputs are read from the pointers named ``in_names`` (dense, CasADi order), outputs
    written to ``out_names``. ``kernel`` = (late input indices, kernel output indices,
    C lines) runs the C lines after the instructions that compute those outputs and
    before the rest (see :class:`impgen.law.Kernel`). ``prefix``: the file's name, whose
    <prefix>_sincos (double) or <prefix>_sincosf and other float functions (single) the
    statements call. ``status``: the index of the output that is the status, an integer
    expression, computed in int (:func:`_integers`) into the C int ``out_names[status]``.
    ``notes``: {instruction index of a constant: text}, a comment after its statement.
    Returns (lines, work_size).
    """
    real, notes = REAL[precision], notes or {}
    prog = instructions(fn)
    if prefix is not None:  # the file defines <prefix>_sincos
        prog = _pair_sincos(prog)
    early, late = _split(prog, set(kernel[0]), set(kernel[1])) if kernel else (prog, [])
    order, kernel_at = early + late, (len(early) if kernel else None)
    # the ints keep the slots the scan gives them among the numbers (unused there), so that
    # every statement on numbers is the same whichever values are ints
    slot, size = _allocate(order)
    ints = _Ints(order, status, status is not None and out_names[status], real.zero)
    # scalar locals, not an array: the compiler keeps them in registers instead of
    # routing every intermediate through memory (store-to-load latency on the chain)
    names = [f"w{i}" for i in sorted({slot[v] for op, v, _, _ in order if v is not None
                                      and v not in ints.values and v not in ints.unread})]
    lines = [f"{indent}{real.type} " + ", ".join(names[i:i + 12]) + ";"
             for i in range(0, len(names), 12)] + ints.declaration(indent)
    skip = False
    for pos, (op, value, srcs, extra) in enumerate(order):
        if pos == kernel_at:
            lines += [indent + line for line in kernel[2]]
        if skip or value in ints.unread or (op == cs.OP_OUTPUT and srcs[0] in ints.direct):
            skip = False
            continue
        if prefix is not None and op in (cs.OP_SIN, cs.OP_COS):
            call, skip = _sincos(f"{prefix}_sincos{real.suffix}", real, order, pos, slot,
                                 kernel_at)
            lines.append(indent + call)
        elif op == cs.OP_OUTPUT and extra[0] == status:
            text = ints.read(srcs[0], "s", None)[0]
            lines.append(f"{indent}{out_names[status]} = {text};")
        elif op == cs.OP_OUTPUT:
            lines.append(f"{indent}{out_names[extra[0]]}[{extra[1]}] = w{slot[srcs[0]]};")
        elif value in ints.values:
            lines.append(indent + ints.statement(op, value, srcs, lambda v: f"w{slot[v]}"))
        else:
            if op == cs.OP_INPUT:
                expr = f"{in_names[extra[0]]}[{extra[1]}]"
            elif op == cs.OP_CONST:
                expr = real.literal(extra)
            else:
                expr = _text(op, [f"w{slot[v]}" for v in srcs], real, prefix)
            note = f"  /* {notes[value]} */" if value in notes else ""
            lines.append(f"{indent}w{slot[value]} = {expr};{note}")
    if kernel and not late:
        lines += [indent + line for line in kernel[2]]
    return lines, size
