"""Firmware for Cortex-M cores, built and run without leaving Python's package index.

:mod:`.toolchain` cross-compiles C for a Cortex-M4F or M7 with zig's clang (the
``ziglang`` wheel) into a bare-metal ELF, refusing soft-float code and libm calls;
:mod:`.emulator` runs its functions on an emulated core (the ``unicorn`` wheel) and
measures executed instructions, stack high-water mark and ``.text`` bytes; :mod:`.elf`
reads the ELF files (``pyelftools``) and :mod:`.thumb` decodes the few Thumb-2 facts the
counting needs. None of this is needed to generate or use impgen's C.
"""

from .emulator import Call, Emulator
from .toolchain import CORES, Core, Firmware, cross_compile

__all__ = ["Call", "Emulator", "CORES", "Core", "Firmware", "cross_compile"]
