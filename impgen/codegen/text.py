"""The C text every generated file shares: the fixed parts from the C templates in
``templates/``, the inline sin/cos, function prototypes, argument shapes and layouts,
status macro names and wrapped comment lines."""

import string
import textwrap
from importlib import resources

from ..contracts import Status

__all__ = ["template", "sections", "sincos_c", "SIN", "COS", "HALF_PI", "shape_text", "layout",
           "prototype", "batch_prototype", "work_bytes", "packed_prototype", "status_macro",
           "comment"]


# sin and cos for the generated code. x = k·π/2 + r with |r| ≤ π/4, π/2 in three parts
# (the first two with 33 significant bits, so k·P1 and k·P2 are exact for |k| < 2^20);
# then the Taylor polynomials of sin r to r^17 and cos r to r^16, whose truncation is
# below 1e-18 relative on |r| ≤ π/4, and the quadrant from k. Coefficients are the
# doubles nearest (-1)^j/(2j+1)! and (-1)^j/(2j)!; tests/codegen/test_codegen.py re-derives all of
# them. Beyond |x| = 1e5 rad the C library is called. Inline, no table, no errno.
SIN = ("-0.16666666666666666", "0.008333333333333333", "-0.0001984126984126984",
        "2.7557319223985893e-06", "-2.505210838544172e-08", "1.6059043836821613e-10",
        "-7.647163731819816e-13", "2.8114572543455206e-15")
COS = ("0.041666666666666664", "-0.001388888888888889", "2.48015873015873e-05",
        "-2.755731922398589e-07", "2.08767569878681e-09", "-1.1470745597729725e-11",
        "4.779477332387385e-14")
HALF_PI = ("1.5707963267341256", "6.077100506303966e-11", "2.0222662487959506e-21")


def _horner(coeffs, var):
    text = coeffs[-1]
    for c in reversed(coeffs[:-1]):
        text = f"{c} + {var} * ({text})"
    return text


def template(name, **values):
    """The lines of C template ``impgen/codegen/templates/<name>`` with its ${...} filled in."""
    text = resources.files("impgen.codegen").joinpath("templates", name).read_text(encoding="utf-8")
    return string.Template(text).substitute(values).rstrip("\n").split("\n")


def sincos_c(P):
    return template("sincos.c", P=P, PI1=HALF_PI[0], PI2=HALF_PI[1], PI3=HALF_PI[2],
                     SIN=_horner(SIN, "r2"), COS=_horner(COS, "r2"))


def sections(lines, names):
    """The lines of a template made of ``//@ name: dependencies`` sections: the lines before
    the first section (the file's comment), then, in the template's order, the sections
    ``names`` and those they depend on, nothing else (an unused static function is a
    warning to clang)."""
    head, parts, current = [], {}, None
    for line in lines:
        if line.startswith("//@ "):
            name, _, deps = line[4:].partition(":")
            current = parts[name.strip()] = (deps.split(), [])
        else:
            (current[1] if current else head).append(line)
    needed, todo = set(), list(names)
    while todo:
        name = todo.pop()
        if name not in needed:
            needed.add(name)
            todo += parts[name][0]
    return head + [line for name, (_, body) in parts.items() if name in needed
                   for line in body]


def shape_text(arg):
    return f"[{arg.shape[0]}]" if len(arg.shape) == 1 else f"[{arg.shape[0]}x{arg.shape[1]}]"


def layout(arg):
    return "vector" if len(arg.shape) == 1 else "row-major"


def prototype(prefix, law, real="double"):
    """``real``: the C type of the numbers (double or float)."""
    params = [f"const {real} *{a.name}" for a in law.inputs] + [f"{real} *{a.name}"
                                                                for a in law.outputs]
    return f"int {prefix}_{law.name}({', '.join(params)})"


def batch_prototype(prefix, law, real="double"):
    params = (["int count"] + [f"const {real} *{a.name}" for a in law.inputs]
              + [f"{real} *{a.name}" for a in law.outputs] + ["int *status"])
    return f"int {prefix}_{law.name}_batch({', '.join(params)})"


def packed_prototype(prefix, law, real="double"):
    return f"int {prefix}_{law.name}_packed(const {real} *in, {real} *out)"


def work_bytes(precision, work):
    """Bytes of a function's local work array of ``work`` numbers, one more for the int
    status (no wider than a float on impgen's targets)."""
    return precision.size * (work + 1)


def status_macro(prefix, code):
    return f"{prefix.upper()}_{Status(code).name}"


def comment(text, lead=" * ", indent=" *   "):
    """``text`` as comment lines of at most 99 characters (words are never broken)."""
    return textwrap.wrap(text, 99, initial_indent=lead, subsequent_indent=indent,
                         break_long_words=False, break_on_hyphens=False)
