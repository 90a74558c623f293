"""C99 sources, header, JSON manifest and make fragment for a spec's laws.

impgen emits the C itself from each CasADi Function's instruction list (straight-line code
over a fixed-size local work array): no CasADi runtime, no globals, no allocation, no
unused parameters, and the same spec always gives the same bytes.
"""

import json
import string
import textwrap
from importlib import resources
from pathlib import Path

import casadi as cs

from . import lu
from .contracts import REGISTRY, Status, Task
from .paths import replace_files
from .version import __version__

__all__ = ["render", "write", "c_function_body"]

_BINARY = {
    cs.OP_ADD: "{0}+{1}", cs.OP_SUB: "{0}-{1}", cs.OP_MUL: "{0}*{1}", cs.OP_DIV: "{0}/{1}",
    cs.OP_ATAN2: "atan2({0},{1})", cs.OP_FMIN: "fmin({0},{1})", cs.OP_FMAX: "fmax({0},{1})",
    cs.OP_COPYSIGN: "copysign({0},{1})", cs.OP_POW: "pow({0},{1})",
    cs.OP_CONSTPOW: "pow({0},{1})", cs.OP_LT: "({0}<{1})", cs.OP_LE: "({0}<={1})",
    cs.OP_EQ: "({0}=={1})", cs.OP_NE: "({0}!={1})", cs.OP_AND: "({0}&&{1})",
    cs.OP_OR: "({0}||{1})", cs.OP_IF_ELSE_ZERO: "({0}?{1}:0.)",
}
_UNARY = {
    cs.OP_ASSIGN: "{0}", cs.OP_NEG: "-{0}", cs.OP_SQ: "{0}*{0}", cs.OP_TWICE: "{0}+{0}",
    cs.OP_INV: "1./{0}", cs.OP_SQRT: "sqrt({0})", cs.OP_SIN: "sin({0})",
    cs.OP_COS: "cos({0})", cs.OP_TAN: "tan({0})", cs.OP_TANH: "tanh({0})",
    cs.OP_EXP: "exp({0})", cs.OP_LOG: "log({0})", cs.OP_FABS: "fabs({0})",
    cs.OP_NOT: "(!{0})", cs.OP_ACOS: "acos({0})", cs.OP_ASIN: "asin({0})",
    cs.OP_ATAN: "atan({0})", cs.OP_FLOOR: "floor({0})", cs.OP_CEIL: "ceil({0})",
    cs.OP_SIGN: "(({0})>0.?1.:(({0})<0.?-1.:({0})))",
}


# sin and cos for the generated code. x = k·π/2 + r with |r| ≤ π/4, π/2 in three parts
# (the first two with 33 significant bits, so k·P1 and k·P2 are exact for |k| < 2^20);
# then the Taylor polynomials of sin r to r^17 and cos r to r^16, whose truncation is
# below 1e-18 relative on |r| ≤ π/4, and the quadrant from k. Coefficients are the
# doubles nearest (-1)^j/(2j+1)! and (-1)^j/(2j)!; tests/test_codegen.py re-derives all of
# them. Beyond |x| = 1e5 rad the C library is called. Inline, no table, no errno.
_SIN = ("-0.16666666666666666", "0.008333333333333333", "-0.0001984126984126984",
        "2.7557319223985893e-06", "-2.505210838544172e-08", "1.6059043836821613e-10",
        "-7.647163731819816e-13", "2.8114572543455206e-15")
_COS = ("0.041666666666666664", "-0.001388888888888889", "2.48015873015873e-05",
        "-2.755731922398589e-07", "2.08767569878681e-09", "-1.1470745597729725e-11",
        "4.779477332387385e-14")
_HALF_PI = ("1.5707963267341256", "6.077100506303966e-11", "2.0222662487959506e-21")


def _horner(coeffs, var):
    text = coeffs[-1]
    for c in reversed(coeffs[:-1]):
        text = f"{c} + {var} * ({text})"
    return text


def _template(name, **values):
    """The lines of C template ``impgen/templates/<name>`` with its ${...} filled in."""
    text = resources.files("impgen").joinpath("templates", name).read_text(encoding="utf-8")
    return string.Template(text).substitute(values).rstrip("\n").split("\n")


def _sincos_c(P):
    return _template("sincos.c", P=P, PI1=_HALF_PI[0], PI2=_HALF_PI[1], PI3=_HALF_PI[2],
                     SIN=_horner(_SIN, "r2"), COS=_horner(_COS, "r2"))


def _literal(value):
    value = float(value)
    if value != value or value in (float("inf"), float("-inf")):
        raise ValueError(f"non-finite constant {value} in a generated function")
    text = repr(value)
    return f"({text})" if text.startswith("-") else text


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
    import heapq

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


def c_function_body(fn, in_names, out_names, indent="  ", kernel=None, prefix=None):
    """Straight-line C statements evaluating CasADi SX Function ``fn``.

    Inputs are read from the pointers named ``in_names`` (dense, CasADi order), outputs
    written to ``out_names``. ``kernel`` = (late input indices, kernel output indices,
    C lines) runs the C lines after the instructions that compute those outputs and
    before the rest (see :class:`impgen.law.Kernel`). Returns (lines, work_size).
    """
    prog = _program(fn)
    if prefix is not None:  # the file defines <prefix>_sincos
        prog = _pair_sincos(prog)
    early, late = _split(prog, set(kernel[0]), set(kernel[1])) if kernel else (prog, [])
    order = early + late
    slot, size = _allocate(order)
    # scalar locals, not an array: the compiler keeps them in registers instead of
    # routing every intermediate through memory (store-to-load latency on the chain)
    names = [f"w{i}" for i in range(size)]
    lines = [f"{indent}double " + ", ".join(names[i:i + 12]) + ";" for i in range(0, size, 12)]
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
            call = (f"{prefix}_sincos({w[0]}, " + (f"&w{out_s}" if out_s is not None else "&other")
                    + ", " + (f"&w{out_c}" if out_c is not None else "&other") + ");")
            lines.append(f"{indent}{call}" if paired else f"{indent}{{ double other; {call} }}")
            skip = paired
            continue
        if op == cs.OP_OUTPUT:
            lines.append(f"{indent}{out_names[extra[0]]}[{extra[1]}] = {w[0]};")
            continue
        if op == cs.OP_INPUT:
            expr = f"{in_names[extra[0]]}[{extra[1]}]"
        elif op == cs.OP_CONST:
            expr = _literal(extra)
        elif op in _BINARY:
            expr = _BINARY[op].format(*w)
        else:
            expr = _UNARY[op].format(*w)
        lines.append(f"{indent}w{slot[value]} = {expr};")
    if kernel and not late:
        lines += [indent + line for line in kernel[2]]
    return lines, size


def _shape_text(arg):
    return f"[{arg.shape[0]}]" if len(arg.shape) == 1 else f"[{arg.shape[0]}x{arg.shape[1]}]"


def _layout(arg):
    return "vector" if len(arg.shape) == 1 else "row-major"


def _prototype(prefix, law):
    params = [f"const double *{a.name}" for a in law.inputs] + [f"double *{a.name}"
                                                                 for a in law.outputs]
    return f"int {prefix}_{law.name}({', '.join(params)})"


def _batch_prototype(prefix, law):
    params = (["int count"] + [f"const double *{a.name}" for a in law.inputs]
              + [f"double *{a.name}" for a in law.outputs] + ["int *status"])
    return f"int {prefix}_{law.name}_batch({', '.join(params)})"


def _batch_body(prefix, law):
    """``count`` calls of the law over arrays of states, each argument contiguous."""
    args = [f"{a.name} + (long)k * {a.size}" for a in law.inputs + law.outputs]
    return _template("batch.c", PROTOTYPE=_batch_prototype(prefix, law),
                     FUNCTION=f"{prefix}_{law.name}", ARGS=", ".join(args))


def _packed_prototype(prefix, law):
    return f"int {prefix}_{law.name}_packed(const double *in, double *out)"


def _packed_body(prefix, law):
    """One call with every input in one array and every output in another (bindings)."""
    args, off = [], 0
    for a in law.inputs:
        args.append(f"in + {off}")
        off += a.size
    off = 0
    for a in law.outputs:
        args.append(f"out + {off}")
        off += a.size
    return _template("packed.c", PROTOTYPE=_packed_prototype(prefix, law),
                     FUNCTION=f"{prefix}_{law.name}", ARGS=", ".join(args))


def _status_macro(prefix, code):
    return f"{prefix.upper()}_{Status(code).name}"


def _comment(text, lead=" * ", indent=" *   "):
    """``text`` as comment lines of at most 99 characters (words are never broken)."""
    return textwrap.wrap(text, 99, initial_indent=lead, subsequent_indent=indent,
                         break_long_words=False, break_on_hyphens=False)


def _header(spec, model, laws):
    P = spec.name.upper()
    out = [
        f"/* {spec.name}.h: impedance-control laws for arm '{spec.name}'.",
        f" * Generated by impgen {__version__} from {Path(spec.file).name}",
        f" * (sha256 {spec.sha256}).",
        " * Do not edit: change the spec and regenerate.",
        " *",
        " * Units are SI; every vector is a contiguous array of double; matrices are",
        " * row-major. Frames: 'base' is the frame of the arm's base. Every function is",
        " * reentrant (no global or static state), allocates nothing and runs a fixed",
        " * sequence of operations. Link with -lm.",
        " *",
        *_comment(f"Joints ({model.n}, base to tip): "
                  + ", ".join(f"{b.name} ({b.kind})" for b in model.bodies) + "."),
        f" * Task '{spec.task}', {model.m} coordinates.",
        " */",
        f"#ifndef {P}_H",
        f"#define {P}_H",
        "",
        "#ifdef __cplusplus",
        'extern "C" {',
        "#endif",
        "",
        f"#define {P}_N {model.n}  /* joints */",
        f"#define {P}_M {model.m}  /* task coordinates */",
        f"#define {P}_NX0 {spec.task.nx}  /* numbers in x0 */",
        "",
        "/* Status codes returned by every function (0 is success). */",
    ]
    for code, name, meaning in ((int(st), st.name, st.text) for st in Status):
        out.append(f"#define {P}_{name} {code}  /* {meaning} */")
    out += ["", *_hold_comment(spec, model, laws)]
    for law in laws:
        title = f"{spec.name}_{law.name}: {law.equation}, {REGISTRY[law.name].title}."
        out += ["", *_comment(title, "/* ", " * ")]
        for line in _law_notes(spec, law):
            out += _comment(line, " * ", " * ")
        out.append(" *")
        for a in law.inputs + law.outputs:
            out += _comment(f"{a.name} {_shape_text(a)} {_layout(a)}, {a.unit}: {a.doc}.",
                            " *   ", " *     ")
        out += _comment("Returns " + ", ".join(_status_macro(spec.name, c)
                                               for c in law.statuses) + ".")
        out += [" */", _prototype(spec.name, law) + ";",
                f"/* {spec.name}_{law.name}_batch: the same for count states; argument k of",
                " * state i at arg + i*size; status[i] per state; returns how many were not OK. */",
                _batch_prototype(spec.name, law) + ";",
                f"/* {spec.name}_{law.name}_packed: the same with the inputs one after the other",
                " * in `in` and the outputs in `out` (for language bindings). */",
                _packed_prototype(spec.name, law) + ";"]
    out += ["", "#ifdef __cplusplus", "}", "#endif", "", f"#endif /* {P}_H */", ""]
    return "\n".join(out)


def _hold_comment(spec, model, laws):
    """The header's account of the safe hold: which status gives which torque, D, S."""
    D = next((law.hold.damping for law in laws if law.hold and law.hold.damping), None)
    lines = [
        "Safe hold. On every status but OK and SINGULAR, a law (stiffness, damping,",
        "stiffness_damping, impedance) returns in tau, instead of its torque, the safe",
        "hold tau = S(q) - D.qd: gravity compensation S(q) where the law compensates",
        "gravity (see each law below) and joint damping D = diag(hold_damping). It needs",
        "q and qd only: with NaN or infinite q or qd no torque is defined and tau is zero,",
        "and where the hold itself overflows tau is zero too. So: NONFINITE_INPUT in q or",
        "qd: zero; NONFINITE_INPUT in another input, BAD_QUATERNION, ORIENTATION_FLIP,",
        "BAD_IMPEDANCE, NONFINITE_OUTPUT: the hold; SINGULAR: the fallback torque of",
        "that status; OK: the law. The other functions (mobility, forward_dynamics,",
        "endpoint) return zero outputs on any status but OK and SINGULAR.",
    ]
    if D is not None:
        units = [b.kind.units[4] for b in model.bodies]
        lines += textwrap.wrap(
            "D (" + ("the spec's hold_damping" if spec.hold_damping is not None else
                     "default: 10/s times I_jj(q), q at the middle of the joint limits or 0")
            + "): " + ", ".join(f"{b.name} {d!r} {u}" for b, d, u in
                                zip(model.bodies, D, units)) + ".", 84)
    return ["/* " + lines[0], *[" * " + line for line in lines[1:]], " */"]


def _law_notes(spec, law):
    gc = spec.gravity_compensation
    notes = []
    if law.name in ("stiffness", "stiffness_damping"):
        notes.append("Gravity compensation S(q) is " + ("added." if gc else "not added."))
    if law.hold:
        g, d = law.hold.gravity, bool(law.hold.damping)
        hold = {(True, True): "S(q) - D.qd", (True, False): "S(q)",
                (False, True): "-D.qd", (False, False): "0"}[g, d]
        notes.append(f"Safe hold: tau = {hold}" + ("." if d else " (no qd input: no damping)."))
    if law.name == "impedance":
        notes += [
            "Commands a* = M^-1.(K.e + B.(V0 - V) + F_int) and returns the torque under",
            "which the plant I.qdd + C + V + S = T + J'.F_int obeys J.qdd + Jdot.qd = a*.",
        ]
        if spec.m < spec.n:
            notes += [
                "Redundant arm: tau = J'.L.(a* - G - J.Y.tau0) + C + V + S - J'.F_int + tau0,",
                "with Y = I^-1, L = (J.Y.J')^-1 (dynamically consistent inverse) and the",
                "posture torque tau0 = Kn.(q_rest - q) - Bn.qd, which adds no end-point",
                "acceleration." if spec.null_space else "acceleration (tau0 = 0: no null_space in the spec).",
            ]
        notes.append(f"Singular below {spec.singular_threshold:g}: "
                     + ("the Hadamard ratio |det J| / prod_j ||J_j|| (J solved by LU with "
                        "partial pivoting)." if spec.m == spec.n else
                        "min|R_ii|/max|R_ii| of J' = Q.R (unpivoted Householder)."))
    if spec.task is Task.POSE and any(a.name == "x0" for a in law.inputs):
        notes.append("Orientation error: rotation vector of R0.R' (base frame).")
    return notes


def _source(spec, model, laws):
    P = spec.name
    out = [
        f"/* {spec.name}.c: generated by impgen {__version__} from {Path(spec.file).name}",
        f" * (sha256 {spec.sha256}).",
        f" * Do not edit. See {spec.name}.h for the interface. */",
        f'#include "{spec.name}.h"',
        "",
        "#include <math.h>",
        "#include <string.h>",
        "",
        *_template("helpers.c", P=P),
    ]
    if any(law.hold for law in laws):
        out += _template("hold.c", P=P)
    out += ["", *_sincos_c(P)]
    kernels = sorted({law.kernel for law in laws if law.kernel}, key=lambda k: k.n)
    for kern in kernels:
        out += ["", *lu.c_kernel(P, kern.n, kern.threshold, kern.pattern)]
    works = {}
    for law in laws:
        fn = law.function
        in_names = [a.name for a in law.inputs]
        out_names = [a.name for a in law.outputs] + ["st"] + (["hold"] if law.hold else [])
        kernel, locals_ = None, []
        if law.hold:
            locals_ = [f"  double hold[{law.outputs[0].size}];"]
        if law.kernel:
            n = law.kernel.n
            at = len(out_names)  # index of lu_J among the outputs
            in_names += list(law.kernel.INPUTS)
            out_names += list(law.kernel.OUTPUTS)
            locals_ += [f"  double lu_J[{n * n}], lu_b[{n}], lu_x[{n}], lu_regular[1];"]
            kernel = ([len(law.inputs), len(law.inputs) + 1], [at, at + 1],
                      [f"lu_regular[0] = (double){P}_lu_solve{n}(lu_J, lu_b, lu_x);"])
        body, work = c_function_body(fn, in_names, out_names, kernel=kernel, prefix=P)
        if law.hold:
            work += law.outputs[0].size
        if law.kernel:
            work += law.kernel.work
        works[law.name] = work
        out += ["", _prototype(P, law) + " {", "  double st[1];", *locals_, "  {",
                *["  " + line for line in body], "  }",
                "  /* inputs are checked after the computation, which is plain IEEE arithmetic",
                "   * (a NaN or infinite input yields NaNs, never undefined behaviour): checked",
                "   * first, the check would hold back the whole law in the processor */",
                *(_law_returns(P, law) if law.hold else _plain_returns(P, law)),
                "}", *_batch_body(P, law), *_packed_body(P, law)]
    out.append("")
    return "\n".join(out), works


def _any_not_finite(P, args, indent):
    return (" ||\n" + indent).join(f"!{P}_finite({a.name}, {a.size})" for a in args)


def _plain_returns(P, law):
    """Status selection of a plant function: zero outputs on any non-OK status."""
    zero = [f"    {P}_zero({a.name}, {a.size});" for a in law.outputs]
    return [f"  if ({_any_not_finite(P, law.inputs, '      ')}) {{", *zero,
            f"    return {_status_macro(P, Status.NONFINITE_INPUT)};", "  }",
            f"  if ({_any_not_finite(P, law.outputs, '      ')}) {{", *zero,
            f"    return {_status_macro(P, Status.NONFINITE_OUTPUT)};", "  }",
            "  return (int)st[0];"]


def _law_returns(P, law):
    """Status selection of a law: tau, the safe hold, or zero (impgen.law.Hold)."""
    tau = law.outputs[0]
    state = [a for a in law.inputs if a.name in ("q", "qd")]
    rest = [a for a in law.inputs if a.name not in ("q", "qd")]
    def hold(code):
        return f"    return {P}_hold({tau.name}, hold, {tau.size}, {code});"
    lines = [f"  /* NaN or infinite {' or '.join(a.name for a in state)}: no torque is defined, "
             "zero */",
             f"  if ({_any_not_finite(P, state, '      ')}) {{",
             f"    {P}_zero({tau.name}, {tau.size});",
             f"    return {_status_macro(P, Status.NONFINITE_INPUT)};", "  }"]
    if rest:
        lines += [f"  if ({_any_not_finite(P, rest, '      ')}) {{",
                  hold(_status_macro(P, Status.NONFINITE_INPUT)), "  }"]
    if set(law.statuses) - {Status.OK, Status.NONFINITE_INPUT, Status.SINGULAR,
                            Status.NONFINITE_OUTPUT}:
        lines += [f"  if (st[0] != {_status_macro(P, Status.OK)} && "
                  f"st[0] != {_status_macro(P, Status.SINGULAR)}) {{",
                  hold("(int)st[0]"), "  }"]
    return lines + [f"  if ({_any_not_finite(P, [tau], '      ')}) {{",
                    hold(_status_macro(P, Status.NONFINITE_OUTPUT)), "  }", "  return (int)st[0];"]


def _manifest(spec, model, laws, works):
    funcs = []
    for law in laws:
        funcs.append({
            "name": f"{spec.name}_{law.name}",
            "law": law.name,
            "equation": law.equation,
            "inputs": [_arg_json(a) for a in law.inputs],
            "outputs": [_arg_json(a) for a in law.outputs],
            "status_codes": {str(c): {"name": Status(c).name, "meaning": Status(c).text}
                             for c in law.statuses},
            "work_bytes": 8 * (works[law.name] + 1),
            "n_instructions": law.function.n_instructions(),
            **({"safe_hold": {"gravity": law.hold.gravity,
                              "damping": list(law.hold.damping)}} if law.hold else {}),
        })
    return {
        "name": spec.name,
        "spec": Path(spec.file).name,
        "spec_sha256": spec.sha256,
        "generator": f"impgen {__version__}",
        "casadi": cs.__version__,
        "task": spec.task.value,
        "n": model.n,
        "m": model.m,
        "joints": [{"name": b.name, "type": b.kind.value}
                   for b in model.bodies],
        "gravity_compensation": spec.gravity_compensation,
        "runtime_parameters": list(spec.impedance.runtime),
        "snap_angles": spec.snap_angles,
        "functions": funcs,
    }


def _arg_json(a):
    return {"name": a.name, "shape": list(a.shape), "layout": _layout(a), "unit": a.unit,
            "doc": a.doc}


def _makefile(spec):
    P = spec.name.upper()
    return "\n".join([
        f"# {spec.name}.mk: generated by impgen {__version__}. Include it from a firmware",
        "# Makefile, then add $(" + P + "_SRCS) to the sources and $(" + P + "_CFLAGS)",
        "# to the C flags, and link with $(" + P + "_LDLIBS).",
        f"{P}_DIR := $(patsubst %/,%,$(dir $(lastword $(MAKEFILE_LIST))))",
        f"{P}_SRCS := $({P}_DIR)/{spec.name}.c",
        f"{P}_HDRS := $({P}_DIR)/{spec.name}.h",
        f"{P}_CFLAGS := -I$({P}_DIR) -std=c99",
        f"{P}_LDLIBS := -lm",
        "",
    ])


def render(spec, model, laws):
    """All generated files of a spec as {file name: text}."""
    source, works = _source(spec, model, laws)
    manifest = json.dumps(_manifest(spec, model, laws, works), indent=2, ensure_ascii=False)
    return {
        f"{spec.name}.h": _header(spec, model, laws),
        f"{spec.name}.c": source,
        f"{spec.name}.json": manifest + "\n",
        f"{spec.name}.mk": _makefile(spec),
    }


def write(files, out_dir):
    """Write ``files`` ({name: text}) into ``out_dir``, all or nothing.

    Called once everything is rendered. ``out_dir`` and its missing parents are created
    only now; every file is written to a temporary file in ``out_dir`` first and renamed
    over the old one only when all are written (:func:`impgen.paths.replace_files`). On
    failure the temporaries and the folders this call created are removed, so an earlier
    output is left byte for byte as it was and no empty folder stays behind. Other files in
    ``out_dir`` (a ``.build/``, the user's own) are never touched. Returns the written paths.
    """
    out_dir = Path(out_dir)
    missing = []
    folder = out_dir
    while not folder.exists() and folder != folder.parent:
        missing.append(folder)
        folder = folder.parent
    created = []
    try:
        for folder in reversed(missing):
            folder.mkdir()
            created.append(folder)
        return replace_files({out_dir / name: files[name] for name in sorted(files)})
    except BaseException:
        for folder in reversed(created):
            try:
                folder.rmdir()
            except OSError:
                pass
        raise
