"""The C spelling of one :class:`~impgen.contracts.Precision`: the type, literals, and the
function each math operation calls.

Double uses the C library (``<math.h>``, link with -lm). Single uses no math library:
sqrt and fabs are compiler builtins, which are one FPU instruction with -fno-math-errno
(the .mk fragment sets it), min and max are comparisons, and sin, cos, atan2, tanh, ...
are the file's own float functions (``templates/mathf.c``); a literal is the float nearest
the double constant, spelled so that it reads back as that float, with the ``f`` suffix.
"""

import numpy as np

from ..contracts import Precision

__all__ = ["Real", "REAL"]


class Real:
    """C text for numbers of one precision."""

    def __init__(self, precision):
        self.precision = Precision(precision)
        single = self.precision is Precision.SINGLE
        self.type = self.precision.c_type
        self.suffix = "f" if single else ""
        self.zero, self.one = ("0.f", "1.f") if single else ("0.", "1.")
        # the finiteness check's view of a number's bits (templates/finite.c): the unsigned
        # type, the exponent field and its lowest bit, the top bit, the exponent's width,
        # and the file's function that reads the bits
        self.finite = (dict(U="uint32_t", EXP="0x7f800000UL", ONE="0x00800000UL", TOP="31",
                            NEXP="8", BITS="fbits") if single else
                       dict(U="unsigned long long", EXP="0x7ff0000000000000ULL",
                            ONE="0x0010000000000000ULL", TOP="63", NEXP="11", BITS="dbits"))
        # C calls per operation name; "{P}" is the spec's prefix
        self.calls = ({"sqrt": "{P}_sqrtf", "fabs": "{P}_fabsf", "fmin": "{P}_fminf",
                       "fmax": "{P}_fmaxf", "copysign": "{P}_copysignf", "atan2": "{P}_atan2f", "tanh": "{P}_tanhf",
                       "exp": "{P}_expf", "log": "{P}_logf", "tan": "{P}_tanf",
                       "atan": "{P}_atanf"} if single else
                      {k: k for k in ("sqrt", "fabs", "fmin", "fmax", "atan2", "tanh", "exp",
                                      "log", "tan", "atan", "sin", "cos", "copysign", "pow",
                                      "acos", "asin", "floor", "ceil")})

    def call(self, name, prefix):
        """The C function that computes math operation ``name`` (KeyError: none)."""
        return self.calls[name].format(P=prefix)

    def literal(self, value):
        """C literal of the constant ``value`` (a double) in this precision; ValueError
        when it is not finite, or not a normal number of the precision (nor zero)."""
        value = float(value)
        if value != value or value in (float("inf"), float("-inf")):
            raise ValueError(f"non-finite constant {value} in a generated function")
        if self.precision is Precision.DOUBLE:
            text = repr(value)
        else:
            f = np.float32(value)  # round to nearest (numpy's conversion, no BLAS)
            if not np.isfinite(f) or (f != 0 and abs(f) < np.finfo(np.float32).tiny) \
                    or (f == 0 and value != 0):
                raise ValueError(f"constant {value!r} has no normal single-precision value")
            text = str(f)  # the shortest digits that read back as f
            assert np.float32(float(text)) == f
            text += "f"
        return f"({text})" if text.startswith("-") else text


REAL = {p: Real(p) for p in Precision}
