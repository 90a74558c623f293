"""Build and run tests/support/mathf_ulp.c, the ulp sweep of the single-precision math functions,
on the host: ``build(folder)`` compiles it, ``measure(exe, step, grid)`` runs it and
returns {name: Result}."""

import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from impgen.runtime.compiler import CFLAGS
from impgen.codegen.mathf import CONSTANTS, mathf_c

__all__ = ["FLAGS", "Result", "build", "measure"]

HERE = Path(__file__).resolve().parent
# The float build's flags, and no contraction into fused multiply-adds on the host, so
# that each operation rounds as written (a core that fuses is measured by its own test).
FLAGS = (*CFLAGS, "-Wdouble-promotion", "-Wfloat-conversion", "-fno-math-errno",
         "-ffp-contract=off")


@dataclass(frozen=True)
class Result:
    worst: float  # max error, ulp of the correctly rounded result
    at: tuple  # the input(s) where it occurs
    count: int  # inputs tested
    bad: int  # wrong special results (NaN, infinity, sign of zero, |y| > 1)
    first_bad: tuple


def build(folder, cc="cc", extra=()):
    """Compile the sweep against the rendered functions (prefix ``t``) in ``folder``, with
    the flags ``extra`` added."""
    folder = Path(folder)
    fast = CONSTANTS["SC_FAST"][0]
    (folder / "mathf_t.h").write_text(
        "#include <stdint.h>\n" + f"#define T_SC_FAST {fast!r}f\n"
        + "\n".join(mathf_c("t")) + "\n", encoding="utf-8")
    exe = folder / "mathf_ulp"
    subprocess.run([shutil.which(cc) or cc, *FLAGS, *extra, "-I", str(folder), "-o", str(exe),
                    str(HERE / "mathf_ulp.c"), "-lm"], check=True)
    return exe


def measure(exe, step, grid, only=None):
    """{function: Result} over every ``step``-th float bit pattern (1: all of them) and a
    ``grid`` x ``grid`` net for atan2; ``only`` runs one of sincos, tan, atan, atan2,
    tanh, exp, log."""
    args = [str(exe), str(step), str(grid)] + ([only] if only else [])
    out = subprocess.run(args, capture_output=True, text=True, check=True).stdout
    results = {}
    for line in out.splitlines():
        name, worst, x, y, count, bad, bx, by = line.split()
        results[name] = Result(float(worst), (float(x), float(y)), int(count), int(bad),
                               (float(bx), float(by)))
    return results


M4F = ("-target", "thumb-freestanding-eabihf", "-mcpu=cortex_m4+vfp4d16sp", "-O2", "-g0",
       "-ffreestanding", "-fno-math-errno", "-Wno-unused-command-line-argument")
_WRAP = {"sincosf": "void f(float x, float *s, float *c) { t_sincosf(x, s, c); }",
         "atan2f": "float f(float y, float x) { return t_atan2f(y, x); }"}


def thumb(folder, name):
    """Compile ``name`` alone (what a generated file using only it gets) for the
    Cortex-M4F with the cross compiler of the test extra; returns (static instruction
    count of the function, instructions that use double or call anything)."""
    import re
    import sys

    folder = Path(folder)
    src, asm = folder / f"{name}.c", folder / f"{name}.s"
    wrap = _WRAP.get(name, f"float f(float x) {{ return t_{name}(x); }}")
    src.write_text("#include <stdint.h>\n" + "\n".join(mathf_c("t", [name])) + "\n" + wrap
                   + "\n", encoding="utf-8")
    subprocess.run([sys.executable, "-m", "ziglang", "cc", *M4F, *FLAGS[:1], *FLAGS[2:],
                    "-S", "-o", str(asm), str(src)], check=True)
    count, suspect, inside = 0, [], False
    for line in asm.read_text(encoding="utf-8", errors="replace").splitlines():
        s = line.strip()
        if re.match(r"^[A-Za-z_][\w.]*:", line):
            inside = line.startswith("f:")
            continue
        if not s or s.startswith((".", "@")) or re.match(r"^[\w.]+:", s):
            continue
        if re.search(r"\.f64|__aeabi|\bd\d+\b", s) or re.match(r"^(bl|blx)\b", s) or \
                re.match(r"^b(\.w)?\s+[A-Za-z_]", s):
            suspect.append(s)
        count += inside
    return count, suspect
