"""Thumb-2 encodings the emulator needs: instruction lengths, IT blocks and FPU
instructions.

In Thumb-2 an instruction is 32 bits when the top five bits of its first halfword are
0b11101, 0b11110 or 0b11111, else 16 bits (ARMv7-M ARM, A5.1). FPU (VFP) instructions
are the 32-bit coprocessor instructions for coprocessors 10 and 11 (A5.3.18, A6.4).
"""

__all__ = ["instruction_count", "is_fpu", "it_block"]


def _is_wide(halfword):
    return (halfword >> 11) >= 0b11101


def instruction_count(code):
    """Number of instructions in ``code`` (bytes of straight-line Thumb-2, as executed
    from its first byte)."""
    n = i = 0
    while i < len(code):
        i += 4 if _is_wide(code[i] | code[i + 1] << 8) else 2
        n += 1
    return n


def it_block(code, following):
    """Byte offsets, from the end of ``code``, of the instructions an IT instruction
    ``code`` makes conditional (1 to 4 of them, decoded from ``following``, the bytes
    after it); empty when ``code`` is not an IT instruction (A7.7.38)."""
    if len(code) != 2 or code[1] != 0xBF or code[0] & 0x0F == 0:
        return []
    mask = code[0] & 0x0F
    n = 4 - ((mask & -mask).bit_length() - 1)
    offsets, i = [], 0
    for _ in range(n):
        offsets.append(i)
        i += 4 if _is_wide(following[i] | following[i + 1] << 8) else 2
    return offsets


def is_fpu(code):
    """True when ``code`` (the 2 or 4 bytes of one Thumb-2 instruction) is an FPU
    instruction: VLDR/VSTR/VPUSH/VPOP/VLDM/VSTM, VMOV, VMRS/VMSR and the arithmetic."""
    if len(code) != 4:
        return False
    hw1, hw2 = code[0] | code[1] << 8, code[2] | code[3] << 8
    return (hw1 & 0xEC00) == 0xEC00 and (hw2 & 0x0E00) == 0x0A00
