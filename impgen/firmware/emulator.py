"""Run functions of a firmware image on an emulated Cortex-M4F or M7 (unicorn) and
measure them: executed instructions, stack high-water mark, ``.text`` bytes.

``Uc(UC_ARCH_ARM, UC_MODE_THUMB)`` with the core's CPU model: unicorn 2.1 replaces any
model by the Cortex-M33 when ``UC_MODE_MCLASS`` is given, whose FPU has no double
precision, so the mode flag is left out; the M4 and M7 models are M-profile cores by
themselves. Their FPU is on from reset (CPACR is set to full access for CP10/CP11 all
the same); the M4 model executes no double-precision FPU instruction, as the real core.
"""

import struct
from dataclasses import dataclass

import numpy as np
import unicorn
from unicorn import arm_const as arm

from ..errors import EmulatorError
from .elf import read_image
from .thumb import instruction_count, is_fpu, it_block

__all__ = ["Call", "Emulator"]

_PAGE = 0x1000
_PAINT = 0xC5  # stack paint byte: a call's high-water mark is its lowest changed byte
_CPACR_FULL = 0xF << 20  # CP10 and CP11: full access
_MAX_INSTRUCTIONS = 200_000_000  # a call that runs longer is stuck in a loop
# result kind: (register, its raw width, the value's struct format), per AAPCS-VFP
_RESULTS = {"int": (arm.UC_ARM_REG_R0, "<I", "<i"),
            "float32": (arm.UC_ARM_REG_S0, "<I", "<f"),
            "float64": (arm.UC_ARM_REG_D0, "<Q", "<d")}


@dataclass(frozen=True)
class Call:
    """One call's result ``value`` (None for a void function) and, when measured,
    ``instructions`` (exact count of the instructions the core issued, those of an IT
    block that fail their condition included), ``stack`` (bytes of stack written below
    the caller's SP) and, when traced, ``fpu`` (executed FPU instructions) and
    ``skipped`` (IT-block instructions that failed their condition)."""

    value: object
    instructions: int = None
    stack: int = None
    fpu: int = None
    skipped: int = None


def _pages(lo, hi):
    return lo & ~(_PAGE - 1), (hi + _PAGE - 1) & ~(_PAGE - 1)


class Emulator:
    """A firmware image (a :class:`~impgen.firmware.toolchain.Firmware`) loaded on an
    emulated core of its kind; :meth:`call` runs one of its functions."""

    def __init__(self, firmware):
        self.firmware = firmware
        image = read_image(firmware.elf)
        self.functions = image.functions
        self.data = image.data
        sym = image.symbols
        self._halt = self.functions["impgen_halt"][0]
        self._stack = (sym["__stack_bottom"], sym["__stack_top"])
        self._arena = (sym["__arena_start"], sym["__arena_end"])
        uc = unicorn.Uc(unicorn.UC_ARCH_ARM, unicorn.UC_MODE_THUMB)
        uc.ctl_set_cpu_model(getattr(unicorn.arm_const, firmware.core.unicorn_model))
        self._flash_base = sym["__flash_start"]
        self._flash = bytearray(sym["__flash_end"] - self._flash_base)
        for lo, hi in ((sym["__flash_start"], sym["__flash_end"]),
                       (sym["__ram_start"], sym["__ram_end"])):
            lo, hi = _pages(lo, hi)
            uc.mem_map(lo, hi - lo)
        for address, data, _ in image.segments:
            uc.mem_write(address, data)
            offset = address - self._flash_base
            if 0 <= offset < len(self._flash):
                self._flash[offset:offset + len(data)] = data
        uc.reg_write(arm.UC_ARM_REG_C1_C0_2, uc.reg_read(arm.UC_ARM_REG_C1_C0_2) | _CPACR_FULL)
        self._uc = uc
        self._blocks = {}  # (block address, bytes) -> instructions in it
        self._hook = (None, None)  # (kind, unicorn handle)
        self._count = self._fpu = self._skipped = 0
        self._it = []  # addresses of the IT block being traced, not yet seen

    def text_bytes(self, name):
        """Bytes of ``.text`` of function ``name`` (its symbol's size)."""
        return self.functions[name][1]

    def read(self, name, dtype):
        """The current value of variable ``name`` (a global or static of the image, by
        its ELF symbol) as a flat numpy array of ``dtype``, copied out of RAM."""
        if name not in self.data:
            raise EmulatorError(f"{self.firmware.elf.name}: no variable {name!r}")
        address, size = self.data[name]
        return np.frombuffer(bytes(self._uc.mem_read(address, size)), dtype).copy()

    # --- hooks: a block hook counts exactly and fast; a code hook is the slow reference
    def _on_block(self, uc, address, size, _):
        try:
            self._count += self._blocks[address, size]
        except KeyError:
            n = 0 if address == self._halt else instruction_count(self._code(address, size))
            self._blocks[address, size] = n
            self._count += n
        if self._count > _MAX_INSTRUCTIONS:
            uc.emu_stop()

    def _on_code(self, uc, address, size, _):
        # unicorn calls no code hook for an instruction of an IT block whose condition
        # fails; the core still issues it (as a NOP, one cycle on an M4), and so do the
        # block counts: the IT instruction says which addresses follow, those not seen
        # were skipped.
        while self._it and self._it[0] != address:
            self._it.pop(0)
            self._skipped += 1
        if self._it:
            self._it.pop(0)
        if address == self._halt:
            return
        if self._count > _MAX_INSTRUCTIONS:
            uc.emu_stop()
        code = self._code(address, size)
        self._count += 1
        self._fpu += is_fpu(code)
        block = it_block(code, self._code(address + size, 16))
        if block:
            self._it = [address + size + offset for offset in block]

    def _code(self, address, size):
        offset = address - self._flash_base
        return bytes(self._flash[offset:offset + size])

    def _set_hook(self, kind):
        if self._hook[0] == kind:
            return
        if self._hook[1] is not None:
            self._uc.hook_del(self._hook[1])
        handle = None
        if kind:
            callback, event = ((self._on_block, unicorn.UC_HOOK_BLOCK) if kind == "block"
                               else (self._on_code, unicorn.UC_HOOK_CODE))
            handle = self._uc.hook_add(event, callback)
        self._hook = (kind, handle)
        self._uc.ctl_flush_tb()  # blocks translated before a hook change do not see it

    # --- arguments per AAPCS-VFP: core registers r0-r3, FPU registers s0-s15 / d0-d7,
    #     then the stack
    def _place(self, args):
        uc, free = self._uc, self._arena[0]
        core, vfp, stack, arrays = [], [False] * 16, [], []
        vfp_open = True
        for arg in args:
            if isinstance(arg, np.ndarray):
                if not arg.flags.c_contiguous:
                    raise TypeError("array arguments must be C-contiguous")
                free = (free + 7) & ~7
                if free + arg.nbytes > self._arena[1]:
                    raise EmulatorError("the arguments do not fit in the RAM arena")
                uc.mem_write(free, arg.tobytes())
                arrays.append((free, arg))
                word, free = free, free + arg.nbytes
            elif arg is None:
                word = 0
            elif isinstance(arg, (bool, int, np.integer)):
                word = int(arg) & 0xFFFFFFFF
            elif isinstance(arg, (float, np.floating)):
                single = isinstance(arg, np.float32)
                width = 1 if single else 2
                slot = next((i for i in range(0, 16, width) if not any(vfp[i:i + width])),
                            None) if vfp_open else None
                raw = np.asarray(arg, np.float32 if single else np.float64).tobytes()
                if slot is None:
                    vfp_open = False
                    if not single and len(stack) % 2:
                        stack.append(0)
                    stack += struct.unpack(f"<{width}I", raw)
                else:
                    vfp[slot:slot + width] = [True] * width
                    reg = (arm.UC_ARM_REG_S0 + slot if single
                           else arm.UC_ARM_REG_D0 + slot // 2)
                    uc.reg_write(reg, int.from_bytes(raw, "little"))
                continue
            else:
                raise TypeError(f"cannot pass {type(arg).__name__} to firmware")
            (core if len(core) < 4 else stack).append(word)
        for i, word in enumerate(core):
            uc.reg_write(arm.UC_ARM_REG_R0 + i, word)
        sp = (self._stack[1] - 4 * len(stack)) & ~7
        if stack:
            uc.mem_write(sp, struct.pack(f"<{len(stack)}I", *stack))
        return sp, arrays

    def call(self, name, *args, result=None, measure=False, trace=False):
        """Run function ``name`` with ``args`` and return its :class:`Call`.

        ``args``: numpy arrays (copied to RAM, passed by pointer, copied back into the same
        array after the call, so outputs appear in place), ints (core registers), Python
        floats (double) and ``np.float32`` (single). ``result``: None, "int", "float32"
        or "float64". ``measure`` counts executed instructions (a block hook) and the
        stack high-water mark (the stack painted before the call); ``trace`` counts with a
        per-instruction hook instead (slow; also counts FPU instructions). Plain calls run
        with no hook.
        """
        if name not in self.functions:
            raise EmulatorError(f"{self.firmware.elf.name}: no function {name!r}")
        uc = self._uc
        self._set_hook("code" if trace else "block" if measure else None)
        sp, arrays = self._place(args)
        if measure or trace:
            uc.mem_write(self._stack[0], bytes([_PAINT]) * (sp - self._stack[0]))
        uc.reg_write(arm.UC_ARM_REG_SP, sp)
        uc.reg_write(arm.UC_ARM_REG_LR, self._halt | 1)
        self._count = self._fpu = self._skipped = 0
        self._it = []
        start = self.functions[name][0]
        try:
            # a plain call is bounded by unicorn's own counter (C, no Python callback)
            uc.emu_start(start | 1, self._halt, count=0 if self._hook[0] else _MAX_INSTRUCTIONS)
        except unicorn.UcError as exc:
            raise EmulatorError(self._fault(name, exc)) from None
        pc = uc.reg_read(arm.UC_ARM_REG_PC)
        if pc != self._halt:
            raise EmulatorError(f"{name} did not return within {_MAX_INSTRUCTIONS} "
                                f"instructions (stopped at {pc:#x})")
        for address, arr in arrays:
            if arr.flags.writeable:
                arr[...] = np.frombuffer(uc.mem_read(address, arr.nbytes),
                                         arr.dtype).reshape(arr.shape)
        value = None
        if result:
            reg, raw, fmt = _RESULTS[result]
            value = struct.unpack(fmt, struct.pack(raw, uc.reg_read(reg)))[0]
        if not (measure or trace):
            return Call(value)
        painted = np.frombuffer(uc.mem_read(self._stack[0], sp - self._stack[0]), np.uint8)
        changed = np.flatnonzero(painted != _PAINT)
        stack = int(len(painted) - changed[0]) if len(changed) else 0
        if not trace:
            return Call(value, self._count, stack)
        skipped = self._skipped + len(self._it)
        return Call(value, self._count + skipped, stack, self._fpu, skipped)

    def _fault(self, name, exc):
        """The message for a fault during a call of ``name``."""
        pc = self._uc.reg_read(arm.UC_ARM_REG_PC)
        sp = self._uc.reg_read(arm.UC_ARM_REG_SP)
        where = next((f for f, (a, s) in self.functions.items() if a <= pc < a + s), "?")
        hint = (" (stack overflow: the stack is "
                f"{self._stack[1] - self._stack[0]} bytes)" if sp <= self._stack[0] + 64 else "")
        return f"{name}: {exc} at pc={pc:#x} in {where}{hint}"
