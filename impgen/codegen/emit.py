"""Straight-line C from a CasADi SX Function's instruction list: sin/cos pairing, the split
around a C kernel, and the allocation of scalar locals (no CasADi runtime, no globals)."""

import heapq
import re

import casadi as cs

from .real import REAL

__all__ = ["c_function_body"]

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


def _program(fn):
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


def c_function_body(fn, in_names, out_names, indent="  ", kernel=None, prefix=None,
                    precision="double"):
    """Straight-line C statements evaluating CasADi SX Function ``fn`` in ``precision``.

    Inputs are read from the pointers named ``in_names`` (dense, CasADi order), outputs
    written to ``out_names``. ``kernel`` = (late input indices, kernel output indices,
    C lines) runs the C lines after the instructions that compute those outputs and
    before the rest (see :class:`impgen.law.Kernel`). Returns (lines, work_size).
    ``prefix``: the file's name, whose <prefix>_sincos (double) or <prefix>_sincosf and
    other float functions (single) the statements call.
    """
    real = REAL[precision]
    sincos = f"{prefix}_sincos{real.suffix}"
    prog = _program(fn)
    if prefix is not None:  # the file defines <prefix>_sincos
        prog = _pair_sincos(prog)
    early, late = _split(prog, set(kernel[0]), set(kernel[1])) if kernel else (prog, [])
    order = early + late
    slot, size = _allocate(order)
    # scalar locals, not an array: the compiler keeps them in registers instead of
    # routing every intermediate through memory (store-to-load latency on the chain)
    names = [f"w{i}" for i in range(size)]
    lines = [f"{indent}{real.type} " + ", ".join(names[i:i + 12]) + ";"
             for i in range(0, size, 12)]
    skip = False
    for pos, (op, value, srcs, extra) in enumerate(order):
        if kernel and pos == len(early):
            lines += [indent + line for line in kernel[2]]
        if skip:
            skip = False
            continue
        w = [f"w{slot[v]}" for v in srcs]
        if prefix is not None and op in (cs.OP_SIN, cs.OP_COS):
            nxt = order[pos + 1] if pos + 1 < len(order) else None
            paired = (nxt is not None and nxt[0] in (cs.OP_SIN, cs.OP_COS) and nxt[0] != op
                      and nxt[2] == srcs and not (kernel and pos + 1 == len(early)))
            out_s = slot[value] if op == cs.OP_SIN else (slot[nxt[1]] if paired else None)
            out_c = slot[value] if op == cs.OP_COS else (slot[nxt[1]] if paired else None)
            call = (f"{sincos}({w[0]}, " + (f"&w{out_s}" if out_s is not None else "&other")
                    + ", " + (f"&w{out_c}" if out_c is not None else "&other") + ");")
            lines.append(f"{indent}{call}" if paired
                         else f"{indent}{{ {real.type} other; {call} }}")
            skip = paired
            continue
        if op == cs.OP_OUTPUT:
            lines.append(f"{indent}{out_names[extra[0]]}[{extra[1]}] = {w[0]};")
            continue
        if op == cs.OP_INPUT:
            expr = f"{in_names[extra[0]]}[{extra[1]}]"
        elif op == cs.OP_CONST:
            expr = real.literal(extra)
        else:
            expr = _text(op, w, real, prefix)
        lines.append(f"{indent}w{slot[value]} = {expr};")
    if kernel and not late:
        lines += [indent + line for line in kernel[2]]
    return lines, size
