"""C99 sources, header, JSON manifest and make fragment for a spec's laws.

impgen emits the C itself from each CasADi Function's instruction list (straight-line code
over a fixed-size local work array): no CasADi runtime, no globals, no allocation, no
unused parameters, and the same spec always gives the same bytes.
"""

import json
import os
import tempfile
from pathlib import Path

import casadi as cs

from . import __version__
from .law import STATUS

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


def _split(prog, late_inputs):
    """Order ``prog`` so that everything not depending on ``late_inputs`` comes first.

    Returns (early, late) instruction lists; a kernel written in C runs between them,
    reading outputs of the early part and providing the late inputs.
    """
    late_values, early, late = set(), [], []
    for ins in prog:
        op, value, srcs, extra = ins
        tainted = (op == cs.OP_INPUT and extra[0] in late_inputs) or any(
            v in late_values for v in srcs)
        if tainted:
            if value is not None:
                late_values.add(value)
            late.append(ins)
        else:
            early.append(ins)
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


def c_function_body(fn, in_names, out_names, indent="  ", kernel=None):
    """Straight-line C statements evaluating CasADi SX Function ``fn``.

    Inputs are read from the pointers named ``in_names`` (dense, CasADi order), outputs
    written to ``out_names``. ``kernel`` = (late input indices, C lines) runs the C lines
    after every instruction that does not depend on those inputs and before the rest
    (see :class:`impgen.law.Kernel`). Returns (lines, work_size).
    """
    prog = _program(fn)
    early, late = _split(prog, set(kernel[0])) if kernel else (prog, [])
    order = early + late
    slot, size = _allocate(order)
    lines = [f"{indent}double w[{size}];"]
    for pos, (op, value, srcs, extra) in enumerate(order):
        if kernel and pos == len(early):
            lines += [indent + line for line in kernel[1]]
        w = [f"w[{slot[v]}]" for v in srcs]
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
        lines.append(f"{indent}w[{slot[value]}] = {expr};")
    if kernel and not late:
        lines += [indent + line for line in kernel[1]]
    return lines, size


def _shape_text(arg):
    return f"[{arg.shape[0]}]" if len(arg.shape) == 1 else f"[{arg.shape[0]}x{arg.shape[1]}]"


def _layout(arg):
    return "vector" if len(arg.shape) == 1 else "row-major"


def _prototype(prefix, law):
    params = [f"const double *{a.name}" for a in law.inputs] + [f"double *{a.name}"
                                                                 for a in law.outputs]
    return f"int {prefix}_{law.name}({', '.join(params)})"


def _status_macro(prefix, code):
    return f"{prefix.upper()}_{STATUS[code][0]}"


def _header(spec, model, laws):
    P = spec.name.upper()
    out = [
        f"/* {spec.name}.h: impedance-control laws for arm '{spec.name}'.",
        f" * Generated by impgen {__version__} from {Path(spec.file).name}",
        f" * (sha256 {spec.sha256}). Do not edit: change the spec and regenerate.",
        " *",
        " * Units are SI; every vector is a contiguous array of double; matrices are",
        " * row-major. Frames: 'base' is the frame of the arm's base. Every function is",
        " * reentrant (no global or static state), allocates nothing and runs a fixed",
        " * sequence of operations. Link with -lm.",
        " *",
        f" * Joints ({model.n}, base to tip): "
        + ", ".join(f"{b.name} ({'revolute' if b.kind == 'R' else 'prismatic'})"
                    for b in model.bodies) + ".",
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
        f"#define {P}_NX0 {7 if spec.task == 'pose' else model.m}  /* numbers in x0 */",
        "",
        "/* Status codes returned by every function (0 is success). */",
    ]
    for code, (name, meaning) in sorted(STATUS.items()):
        out.append(f"#define {P}_{name} {code}  /* {meaning} */")
    for law in laws:
        out += ["", f"/* {spec.name}_{law.name}: {law.equation}, {_law_title(law.law)}."]
        for line in _law_notes(spec, law):
            out.append(f" * {line}")
        out.append(" *")
        for a in law.inputs + law.outputs:
            out.append(f" *   {a.name} {_shape_text(a)} {_layout(a)}, {a.unit}: {a.doc}.")
        out.append(" * Returns " + ", ".join(_status_macro(spec.name, c)
                                              for c in law.statuses) + ".")
        out += [" */", _prototype(spec.name, law) + ";"]
    out += ["", "#ifdef __cplusplus", "}", "#endif", "", f"#endif /* {P}_H */", ""]
    return "\n".join(out)


def _law_title(law):
    return {"stiffness": "T = J'.K.(X0 - L(q))" ,
            "damping": "T = J'.B.(V0 - J.qd)",
            "stiffness_damping": "T = J'.(K.(X0 - L(q)) + B.(V0 - J.qd))",
            "impedance": "full impedance with inertia shaping and force feedback",
            "mobility": "end-point mobility W = J.I^-1.J' and effective masses 1/W_ii",
            "forward_dynamics": "the arm's own dynamics, qdd from the applied tau and f_int",
            "endpoint": "end-point task coordinates and velocity",
            }[law]


def _law_notes(spec, law):
    gc = spec.gravity_compensation
    notes = []
    if law.law in ("stiffness", "stiffness_damping"):
        notes.append("Gravity compensation S(q) is " + ("added." if gc else "not added."))
    if law.law == "impedance":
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
    if spec.task == "pose" and law.law != "damping":
        notes.append("Orientation error: rotation vector of R0.R' (base frame).")
    return notes


def _source(spec, model, laws):
    P = spec.name
    out = [
        f"/* {spec.name}.c: generated by impgen {__version__} from {Path(spec.file).name}",
        f" * (sha256 {spec.sha256}). Do not edit. See {spec.name}.h for the interface. */",
        f'#include "{spec.name}.h"',
        "",
        "#include <math.h>",
        "",
        f"static int {P}_finite(const double *x, int n) {{",
        "  int i;",
        "  for (i = 0; i < n; ++i) {",
        "    if (!isfinite(x[i])) return 0;",
        "  }",
        "  return 1;",
        "}",
        "",
        f"static void {P}_zero(double *x, int n) {{",
        "  int i;",
        "  for (i = 0; i < n; ++i) x[i] = 0.;",
        "}",
    ]
    kernels = sorted({law.kernel for law in laws if law.kernel}, key=lambda k: k.n)
    for kern in kernels:
        out += ["", *_lu_kernel(P, kern)]
    works = {}
    for law in laws:
        fn = law.function
        in_names = [a.name for a in law.inputs]
        out_names = [a.name for a in law.outputs] + ["st"]
        kernel, locals_ = None, []
        if law.kernel:
            n = law.kernel.n
            in_names += ["lu_x", "lu_regular"]
            out_names += ["lu_J", "lu_b"]
            locals_ = [f"  double lu_J[{n * n}], lu_b[{n}], lu_x[{n}], lu_regular[1];"]
            kernel = ([len(law.inputs), len(law.inputs) + 1],
                      [f"lu_regular[0] = (double){P}_lu_solve{n}(lu_J, lu_b, lu_x);"])
        body, work = c_function_body(fn, in_names, out_names, kernel=kernel)
        if law.kernel:
            work += 2 * n + n * n + n * n + 4  # the kernel's arrays and its own matrix copy
        works[law.name] = work
        checks = " ||\n      ".join(f"!{P}_finite({a.name}, {a.size})" for a in law.inputs)
        bad_out = " ||\n      ".join(f"!{P}_finite({a.name}, {a.size})" for a in law.outputs)
        zero = [f"    {P}_zero({a.name}, {a.size});" for a in law.outputs]
        out += [
            "",
            _prototype(P, law) + " {",
            "  double st[1];",
            *locals_,
            f"  if ({checks}) {{",
            *zero,
            f"    return {_status_macro(P, 1)};",
            "  }",
            "  {",
            *["  " + line for line in body],
            "  }",
            *([f"  if (st[0] != {_status_macro(P, 0)} && st[0] != {_status_macro(P, 4)}) {{",
               *zero, "    return (int)st[0];", "  }"] if set(law.statuses) - {0, 1, 4, 5} else []),
            f"  if ({bad_out}) {{",
            *zero,
            f"    return {_status_macro(P, 5)};",
            "  }",
            "  return (int)st[0];",
            "}",
        ]
    out.append("")
    return "\n".join(out), works


def _lu_kernel(P, kern):
    """C of the J·x = b solve that runs between the halves of a law (law.Kernel)."""
    n, thr = kern.n, kern.threshold
    return [
        f"/* Solves J.x = b for the {n}x{n} J (column-major) by Gaussian elimination with",
        " * partial pivoting. Returns 1 (and x) when |det J| / prod_j ||J_j|| >=",
        f" * {thr!r} (J regular), else 0 and x = 0. Fixed loops, fixed-size locals. */",
        f"static int {P}_lu_solve{n}(const double *J, const double *b, double *x) {{",
        f"  double a[{n}][{n}], y[{n}], inv[{n}], det = 1., colsq = 1., t;",
        "  int i, j, k, p;",
        f"  for (j = 0; j < {n}; ++j) {{",
        "    double c = 0.;",
        f"    for (i = 0; i < {n}; ++i) {{",
        f"      a[i][j] = J[i + {n} * j];",
        "      c += a[i][j] * a[i][j];",
        "    }",
        "    colsq *= c;",
        "  }",
        f"  for (i = 0; i < {n}; ++i) y[i] = b[i];",
        f"  for (k = 0; k < {n}; ++k) {{",
        "    p = k;",
        f"    for (i = k + 1; i < {n}; ++i) {{",
        "      if (fabs(a[i][k]) > fabs(a[p][k])) p = i;",
        "    }",
        "    if (p != k) {",
        f"      for (j = k; j < {n}; ++j) {{",
        "        t = a[k][j];",
        "        a[k][j] = a[p][j];",
        "        a[p][j] = t;",
        "      }",
        "      t = y[k];",
        "      y[k] = y[p];",
        "      y[p] = t;",
        "    }",
        "    det *= a[k][k];",
        "    inv[k] = 1. / a[k][k];",
        f"    for (i = k + 1; i < {n}; ++i) {{",
        "      const double l = a[i][k] * inv[k];",
        f"      for (j = k + 1; j < {n}; ++j) a[i][j] -= l * a[k][j];",
        "      y[i] -= l * y[k];",
        "    }",
        "  }",
        f"  if (!(det * det >= {thr * thr!r} * colsq)) {{",
        f"    for (i = 0; i < {n}; ++i) x[i] = 0.;",
        "    return 0;",
        "  }",
        f"  for (i = {n} - 1; i >= 0; --i) {{",
        "    double v = y[i];",
        f"    for (j = i + 1; j < {n}; ++j) v -= a[i][j] * x[j];",
        "    x[i] = v * inv[i];",
        "  }",
        "  return 1;",
        "}",
    ]


def _manifest(spec, model, laws, works):
    funcs = []
    for law in laws:
        funcs.append({
            "name": f"{spec.name}_{law.name}",
            "law": law.law,
            "equation": law.equation,
            "inputs": [_arg_json(a) for a in law.inputs],
            "outputs": [_arg_json(a) for a in law.outputs],
            "status_codes": {str(c): {"name": STATUS[c][0], "meaning": STATUS[c][1]}
                             for c in law.statuses},
            "work_bytes": 8 * (works[law.name] + 1),
            "n_instructions": law.function.n_instructions(),
        })
    return {
        "name": spec.name,
        "spec": Path(spec.file).name,
        "spec_sha256": spec.sha256,
        "generator": f"impgen {__version__}",
        "casadi": cs.__version__,
        "task": spec.task,
        "n": model.n,
        "m": model.m,
        "joints": [{"name": b.name, "type": "revolute" if b.kind == "R" else "prismatic"}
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
    """Write ``files`` ({name: text}) into ``out_dir``, each atomically (temp + rename)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, text in sorted(files.items()):
        fd, tmp = tempfile.mkstemp(dir=out_dir, prefix=f".{name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
                fh.write(text)
            os.chmod(tmp, 0o644)
            os.replace(tmp, out_dir / name)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    return [out_dir / name for name in sorted(files)]
