"""Cross-compile C for a Cortex-M core into a bare-metal ELF, with zig's clang from pip.

The cores are data (:data:`CORES`). :func:`cross_compile` builds C sources into an image
for the board of ``data/link.ld`` (flash at 0x08000000, RAM at 0x20000000) and refuses,
with a :class:`~impgen.errors.BuildError`, a build whose code would not use the core's FPU
(an ``-mcpu`` spelling without the FPU silently gives soft-float calls) or that calls
libm while libm is not allowed.
"""

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from ..errors import BuildError
from .elf import read_object

__all__ = ["Core", "CORES", "BASE_FLAGS", "LIBM", "Firmware", "cross_compile"]

DATA = Path(__file__).resolve().parent / "data"

# Both targets take floating-point arguments in FPU registers (AAPCS-VFP).
BASE_FLAGS = ("-target", "thumb-freestanding-eabihf", "-O2", "-ffreestanding",
              "-fno-math-errno", "-fno-unwind-tables", "-fno-asynchronous-unwind-tables")


@dataclass(frozen=True)
class Core:
    """A Cortex-M core: its zig ``-mcpu`` spelling, the arm-none-eabi-gcc flags for the
    same core, the unicorn CPU model that emulates it, the ``Tag_FP_arch`` its objects
    must carry, and whether its FPU does double precision."""

    name: str
    mcpu: str
    gcc_flags: tuple
    unicorn_model: str
    fp_arch: int
    double_in_hardware: bool


CORES = {
    # FPv4-SP-D16: single precision in hardware, double in software (compiler-rt).
    "m4f": Core("m4f", "cortex_m4+vfp4d16sp",
                ("-mcpu=cortex-m4", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"),
                "UC_CPU_ARM_CORTEX_M4", 6, False),
    # FPv5-D16 (LLVM's fp-armv8d16): single and double precision in hardware.
    "m7": Core("m7", "cortex_m7+fp_armv8d16",
               ("-mcpu=cortex-m7", "-mfpu=fpv5-d16", "-mfloat-abi=hard"),
               "UC_CPU_ARM_CORTEX_M7", 8, True),
}

# The C99 <math.h> functions (and their float and long double forms): a reference to
# one of them from the C being built is a libm call.
LIBM = frozenset(
    f"{base}{suffix}"
    for base in ("acos", "acosh", "asin", "asinh", "atan", "atan2", "atanh", "cbrt", "ceil",
                 "copysign", "cos", "cosh", "erf", "erfc", "exp", "exp2", "expm1", "fabs",
                 "fdim", "floor", "fma", "fmax", "fmin", "fmod", "frexp", "hypot", "ilogb",
                 "ldexp", "lgamma", "llrint", "llround", "log", "log10", "log1p", "log2",
                 "logb", "lrint", "lround", "modf", "nan", "nearbyint", "nextafter",
                 "nexttoward", "pow", "remainder", "remquo", "rint", "round", "scalbln",
                 "scalbn", "sin", "sincos", "sinh", "sqrt", "tan", "tanh", "tgamma", "trunc")
    for suffix in ("", "f", "l"))

# Run-time ABI helpers that mean arithmetic in software: never needed for single
# precision on a core with an FPU, and for double precision only on a core without one.
_SOFT_SINGLE = frozenset(f"__aeabi_{op}" for op in (
    "fadd", "fsub", "frsub", "fmul", "fdiv", "fcmpeq", "fcmplt", "fcmple", "fcmpge",
    "fcmpgt", "fcmpun", "f2iz", "f2uiz", "i2f", "ui2f"))
_SOFT_DOUBLE = frozenset(f"__aeabi_{op}" for op in (
    "dadd", "dsub", "drsub", "dmul", "ddiv", "dcmpeq", "dcmplt", "dcmple", "dcmpge",
    "dcmpgt", "dcmpun", "d2iz", "d2uiz", "i2d", "ui2d", "f2d", "d2f"))


@dataclass(frozen=True)
class Firmware:
    """A linked image: ``elf`` its path, ``core`` the :class:`Core` it runs on,
    ``functions`` the functions defined by the C sources, ``helpers`` the run-time ABI
    helpers (``__aeabi_*`` and others from compiler-rt) and ``libm`` the math functions
    the C sources call."""

    elf: Path
    core: Core
    functions: frozenset
    helpers: frozenset
    libm: frozenset


def _zig(*args):
    """Run ``python -m ziglang`` with ``args``; raise BuildError with its output if it fails."""
    cmd = [sys.executable, "-m", "ziglang", *map(str, args)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(f"{' '.join(cmd)} failed:\n{(proc.stderr or proc.stdout).strip()}")
    return proc


def _check_fpu(src, info, core):
    """Refuse the object ``info`` of ``src`` if compiled without ``core``'s FPU or
    calling soft-float helpers."""
    want_sp_only = not core.double_in_hardware
    if info.fp_arch != core.fp_arch or info.sp_only != want_sp_only:
        raise BuildError(
            f"{src}: compiled for FPU Tag_FP_arch={info.fp_arch} "
            f"(single only: {info.sp_only}), not the {core.name}'s {core.fp_arch} "
            f"(single only: {want_sp_only}); '-mcpu={core.mcpu}' gives soft-float code")
    soft = info.undefined & (_SOFT_SINGLE | (_SOFT_DOUBLE if core.double_in_hardware
                                             else frozenset()))
    if soft:
        raise BuildError(f"{src}: calls the software floating point helpers "
                         f"{', '.join(sorted(soft))} although the {core.name} has an FPU "
                         f"for them (check the C flags)")


def _libm_object(core, out_dir):
    """data/libm.zig compiled for ``core`` (the math functions compiler-rt lacks)."""
    obj = out_dir / f"libm-{core.name}.o"
    _zig("build-obj", "-target", "thumb-freestanding-eabihf", f"-mcpu={core.mcpu}",
         "-O", "ReleaseFast", "-fno-unwind-tables", f"-femit-bin={obj}", DATA / "libm.zig")
    return obj


def cross_compile(sources, core, out_dir, include_dirs=(), flags=(), allow_libm=False,
                  name="firmware"):
    """Build C ``sources`` for ``core`` (a :class:`Core` or a key of :data:`CORES`) into
    ``out_dir/<name>.elf``; returns its :class:`Firmware`.

    Every source is compiled with :data:`BASE_FLAGS`, the core's ``-mcpu``, the
    ``include_dirs`` and then ``flags`` (so the caller's flags win), against the
    declarations-only <math.h> and <string.h> of ``data/include``. zig links its
    compiler-rt, which brings the ``__aeabi_*`` helpers of double precision on the M4F
    and ``memcpy``/``memset``. Every function the sources define is kept.

    A libm call is refused unless ``allow_libm`` (a double build that calls sin, cos,
    atan2...), which links compiler-rt's math functions and ``data/libm.zig``.
    """
    core = CORES[core] if isinstance(core, str) else core
    out_dir, sources = Path(out_dir), [Path(s) for s in sources]
    (out_dir / "obj").mkdir(parents=True, exist_ok=True)
    common = [*BASE_FLAGS, f"-mcpu={core.mcpu}"]
    objects = []
    for i, src in enumerate([*sources, DATA / "startup.c"]):
        obj = out_dir / "obj" / f"{i}-{src.stem}.o"
        _zig("cc", *common, *[f"-I{d}" for d in include_dirs], "-isystem", DATA / "include",
             *flags, "-c", src, "-o", obj)
        objects.append((src, read_object(obj)))
    for src, info in objects:
        _check_fpu(src, info, core)
    objects = [info for _, info in objects]
    defined = frozenset().union(*(o.functions for o in objects))
    needed = frozenset().union(*(o.undefined for o in objects)) - defined
    libm = needed & LIBM
    if libm and not allow_libm:
        users = sorted(str(src) for src, o in zip(sources, objects) if o.undefined & libm)
        raise BuildError(f"{name}: {', '.join(users)} call{'s' if len(users) == 1 else ''} "
                         f"libm ({', '.join(sorted(libm))}), but this build links no math "
                         f"library; firmware C must not need libm (allow_libm=True links "
                         f"compiler-rt's and zig's for a double build)")
    link_objects = [o.path for o in objects]
    if libm:
        link_objects.append(_libm_object(core, out_dir / "obj"))
    elf = out_dir / f"{name}.elf"
    tmp = elf.with_suffix(f".{os.getpid()}.tmp")
    keep = [f"-Wl,-u,{f}" for f in sorted(defined)]
    _zig("cc", *common, "-T", DATA / "link.ld", "-Wl,-e,impgen_halt", *keep, *link_objects,
         "-o", tmp)
    os.replace(tmp, elf)
    return Firmware(elf, core, defined - {"impgen_halt"}, frozenset(needed - LIBM), libm)
