"""The single-precision math functions of the float build (templates/mathf.c): sincos,
tan, atan, atan2, tanh, exp and log in float arithmetic only, so that it links with no C
library on a single-precision FPU. Every constant below is a float32 value written as an
exact hexadecimal literal; tests/support/mathf_fit.py re-derives all of them (minimax fits
by the Remez exchange in mpmath, exact splits of pi/2, pi/4 and ln 2, the bits of 2/pi)
and tests/firmware/test_mathf.py measures the errors that docs/precision.md states."""

import struct

from .text import sections, template

__all__ = ["FUNCTIONS", "CONSTANTS", "mathf_c", "literal"]

FUNCTIONS = ("sincosf", "tanf", "atanf", "atan2f", "tanhf", "expf", "logf")

# Each a tuple of float32 values (as Python floats): the polynomial coefficients from z^1
# (SIN, COS from r^3, r^4 on), pi/2, pi/4, ln 2 in parts, the first 224 bits of 2/pi as
# seven 32-bit words, pi/2 * 2^31 rounded, the branch points.
CONSTANTS = {
    "SIN": (-0.166666641831398, 0.008332647383213043, -0.0001956696214620024),
    "COS": (0.0416666641831398, -0.001388820237480104, 2.4526967536075972e-05),
    "ATAN": (-0.3333333432674408, 0.19999775290489197, -0.14269980788230896, 0.10791372507810593,
             -0.06568505614995956),
    "TANH": (-0.3333333432674408, 0.1333322823047638, -0.05392610281705856, 0.021384982392191887,
             -0.00671651354059577),
    "EXP": (0.4999999403953552, 0.1666652113199234, 0.04166838899254799, 0.008368710987269878,
            0.001381461275741458),
    "LOG": (0.6666668653488159, 0.3998679518699646, 0.2966634929180145),
    "PIO2": (1.5703125, 0.0004837512969970703, 7.549533620476723e-08, 2.5632829192545614e-12,
             6.123234262925839e-17),
    "SC_FAST": (8192.0,),
    "TWO_OVER_PI_F": (0.6366197466850281,),
    "TWO_OVER_PI": (2734261102.0, 1313084713.0, 4230436817.0, 4113882560.0, 3680671129.0,
                    1011060801.0, 4266746795.0),
    "PIO2_Q31": (3373259426.0,),
    "TAN_PI8": (0.4142135679721832,),
    "TAN_3PI8": (2.4142136573791504,),
    "PIO4": (0.7853982448577881, -8.146034247147327e-08),
    "LOG2E": (1.4426950216293335,),
    "LN2": (0.693145751953125, 1.428606765330187e-06),
    "TANH_SMALL": (0.5493061542510986,),
}


def literal(value):
    """``value`` (a float32 value) as an exact C float literal, e.g. ``-0x1.555556p-3f``."""
    if struct.unpack("<f", struct.pack("<f", value))[0] != value:
        raise ValueError(f"{value!r} is not a float32 value")
    if value == 0.0:
        return "0.0f"
    mantissa, _, exponent = float(value).hex().partition("p")
    return f"{mantissa.rstrip('0').rstrip('.')}p{exponent}f"


def _horner(coeffs, var):
    text = literal(coeffs[-1])
    for c in reversed(coeffs[:-1]):
        text = f"{literal(c)} + {var} * ({text})"
    return text


def mathf_c(P, names=FUNCTIONS, constants=CONSTANTS):
    """The lines of C for the functions ``names`` (of :data:`FUNCTIONS`, as ``P_name``) and
    what they use, nothing else (an unused static function is a warning to clang)."""
    return sections(_render(P, constants), names)


def _render(P, constants):
    k = constants
    fast = k["SC_FAST"][0]
    return template(
        "mathf.c", P=P,
        SIN=_horner(k["SIN"], "z"), COS=_horner(k["COS"], "z"), ATAN=_horner(k["ATAN"], "z"),
        TANH=_horner(k["TANH"], "z"), EXP=_horner(k["EXP"], "r"), LOG=_horner(k["LOG"], "z"),
        SC_FAST=f"{fast:g}", SC_FAST_BITS=f"{struct.unpack('<I', struct.pack('<f', fast))[0]:08x}",
        **{f"PIO2_{i + 1}": literal(part) for i, part in enumerate(k["PIO2"])},
        TWO_OVER_PI_F=literal(k["TWO_OVER_PI_F"][0]),
        TWO_OVER_PI="".join(f"0x{int(w):08x}u" + (",\n    " if i == 2 else ", ")
                            for i, w in enumerate(k["TWO_OVER_PI"]))[:-2],
        PIO2_Q31=f"{int(k['PIO2_Q31'][0]):08x}",
        TAN_PI8=literal(k["TAN_PI8"][0]), TAN_3PI8=literal(k["TAN_3PI8"][0]),
        PIO4_HI=literal(k["PIO4"][0]), PIO4_LO=literal(k["PIO4"][1]),
        LOG2E=literal(k["LOG2E"][0]), LN2_HI=literal(k["LN2"][0]), LN2_LO=literal(k["LN2"][1]),
        TANH_SMALL=literal(k["TANH_SMALL"][0]))
