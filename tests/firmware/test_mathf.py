"""The single-precision math functions of the float build (impgen/codegen/mathf.py):
constants re-derived, float-only C that links with no library, and the error in ulp
measured against the C library's double results on a sweep of every float range (the
exhaustive run over all 2^32 inputs is ``make mathf-exhaustive``)."""

import re
import struct
import subprocess
from fractions import Fraction

import pytest

from impgen.codegen import mathf

from support.mathf_fit import derive
from support.mathf_measure import FLAGS, build, measure, thumb


# The documented bounds (docs/precision.md), ulp of the correctly rounded float result:
# the largest error over all 2^32 inputs (make mathf-exhaustive: sin 1.58, cos 1.59, both
# 1.55 on |x| <= 8192, tan 3.16, atan 2.15, tanh 1.46, exp 0.99, log 0.85; atan2 2.20 on a
# 65536 x 65536 net of pairs, so its bound has a margin), rounded up. The sweep here
# (every 4099th float, the specials, the floats around every boundary, a 2048 x 2048 net
# for atan2) must stay within them.
BOUNDS = {"sin_fast": 1.6, "cos_fast": 1.6, "sin": 1.6, "cos": 1.6, "tan": 3.2,
          "atan": 2.2, "atan2": 2.5, "tanh": 1.5, "exp": 1.0, "log": 0.9}
# Static instruction count of each function alone on the Cortex-M4F (docs/precision.md).
THUMB_SIZE = {"sincosf": 207, "tanf": 189, "atanf": 56, "atan2f": 117, "tanhf": 97,
              "expf": 59, "logf": 65}
_HEX = re.compile(r"-?0x[0-9a-f]+(?:\.[0-9a-f]*)?p[-+]?\d+f", re.I)
_DEC = re.compile(r"(?<![\w.])-?\d+\.\d*f\b")


def _is_f32(value):
    return struct.unpack("<f", struct.pack("<f", value))[0] == value


@pytest.mark.slow  # the Remez fits at 128 bits
def test_constants_are_derived():
    """Every constant is the float32 the derivation gives (Remez fits in mpmath, rounded
    once to float; exact splits; the bits of 2/pi)."""
    assert derive() == mathf.CONSTANTS


def test_every_literal_is_an_exact_float():
    """Each float literal in the C is exactly a float32 value (no decimal rounding), and
    each coefficient appears as its own exact literal."""
    text = "\n".join(mathf.mathf_c("t"))
    hexes = _HEX.findall(text)
    for lit in hexes:
        assert _is_f32(float.fromhex(lit[:-1])), lit
    for lit in _DEC.findall(text):
        value = Fraction(lit[:-1])
        assert _is_f32(float(value)) and Fraction(float(value)) == value, lit
    for name in ("SIN", "COS", "ATAN", "TANH", "EXP", "LOG", "TAN_PI8", "TAN_3PI8", "PIO4",
                 "LOG2E", "LN2", "TANH_SMALL", "TWO_OVER_PI_F", "PIO2"):
        for value in mathf.CONSTANTS[name]:
            assert mathf.literal(value) in hexes, (name, value)
    code = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    assert "double" not in code and not re.search(r"\b(sinf?|cosf?|sqrtf?|fabsf?|expf?|"
                                                  r"logf?|atan2?f?|tanh?f?|memcpy)\(", code)


def test_reduction_constants():
    """pi/2 in parts whose every product k*part is exact for |x| <= SC_FAST; pi/4 and ln 2
    likewise for k <= 4 and |k| <= 150; the words are 2/pi's first 224 bits."""
    import mpmath

    k = mathf.CONSTANTS
    kmax = int(k["SC_FAST"][0] * 2 / 3.141592653589793 + 1)
    for parts, limit in ((k["PIO2"], kmax), (k["PIO4"], 4), (k["LN2"], 150)):
        for part in parts[:-1]:  # k*part is exact in double; is it a float32 too?
            assert all(_is_f32(n * part) for n in range(limit + 1)), (part, limit)
    with mpmath.workprec(300):
        assert abs(sum(mpmath.mpf(p) for p in k["PIO2"]) - mpmath.pi / 2) < mpmath.mpf(2) ** -70
        assert abs(sum(mpmath.mpf(p) for p in k["LN2"]) - mpmath.ln2) < mpmath.mpf(2) ** -40
        bits = int(mpmath.floor(2 / mpmath.pi * mpmath.mpf(2) ** 224))
    assert bits == int("".join(f"{int(w):032b}" for w in k["TWO_OVER_PI"]), 2)
    assert k["PIO2_Q31"][0] == round(3.141592653589793 * 2 ** 30)


@pytest.mark.parametrize("names", [(n,) for n in mathf.FUNCTIONS] + [mathf.FUNCTIONS])
def test_only_what_is_asked(names):
    """A subset pulls in its helpers and nothing else; the sections cover the template."""
    text = "\n".join(mathf.mathf_c("t", names))
    defined = set(re.findall(r"^static (?:inline )?\w+ t_(\w+)\(", text, re.M))
    assert set(names) <= defined
    used = set(re.findall(r"\bt_(\w+)\(", text))
    assert defined == used | set(names)


@pytest.mark.cc
def test_links_with_no_library(tmp_path):
    """Float-only C99, warning-free under the float build's flags, and the object refers
    to no symbol at all: no libm, no memcpy, no soft-float helper."""
    src = tmp_path / "m.c"
    src.write_text("#include <stdint.h>\n" + "\n".join(mathf.mathf_c("t")) + "\n"
                   "void w_sincosf(float x, float *s, float *c) { t_sincosf(x, s, c); }\n"
                   + "".join(f"float w_{n}(float x) {{ return t_{n}(x); }}\n"
                             for n in ("tanf", "atanf", "tanhf", "expf", "logf"))
                   + "float w_atan2f(float y, float x) { return t_atan2f(y, x); }\n")
    obj = tmp_path / "m.o"
    subprocess.run(["cc", *FLAGS, "-c", "-o", str(obj), str(src)], check=True)
    undefined = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True,
                               check=True).stdout.split()
    assert undefined == [], undefined


@pytest.mark.slow  # a sweep of every float range
@pytest.mark.cc
def test_ulp_bounds(tmp_path):
    """The measured error of every function within its documented bound, and every
    special result right (NaN in, NaN out; infinities; signed zeros where kept)."""
    results = measure(build(tmp_path), 4099, 2048)
    assert set(results) == set(BOUNDS)
    for name, r in results.items():
        assert r.bad == 0, (name, r)
        assert r.worst <= BOUNDS[name], (name, r)
        assert r.count > 1_000_000, (name, r)


@pytest.mark.slow
@pytest.mark.cc
def test_no_undefined_behaviour(tmp_path):
    """A coarser sweep (the specials, the boundaries, the huge arguments of the integer
    reduction included) under the undefined-behaviour sanitizer: no shift past the width,
    no out-of-range float-to-int conversion, no index out of bounds."""
    flags = ("-fsanitize=undefined,float-cast-overflow", "-fno-sanitize-recover=all")
    try:
        exe = build(tmp_path, extra=flags)
    except subprocess.CalledProcessError:
        pytest.skip("no undefined-behaviour sanitizer")
    results = measure(exe, 65537, 256)
    assert all(r.bad == 0 for r in results.values()), results


@pytest.mark.zig
@pytest.mark.parametrize("name", mathf.FUNCTIONS)
def test_cortex_m4f_code(tmp_path, name):
    """Each function alone, cross-compiled for the Cortex-M4F (single-precision FPU), is
    single-precision hardware code calling nothing (no soft double, no library), and
    small: the static instruction count stays within its recorded size."""
    count, suspect = thumb(tmp_path, name)
    assert suspect == [], suspect
    assert count <= THUMB_SIZE[name] * 1.1, count
