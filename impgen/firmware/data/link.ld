/* link.ld: memory map of the emulated Cortex-M board that impgen.firmware builds for.
 *
 * Flash (code and constants) at 0x08000000 as on an STM32; RAM at 0x20000000 with the
 * stack at its bottom, so that a stack overflow runs into unmapped memory and faults
 * instead of corrupting data. The emulator places call arguments in the arena after
 * .bss. The __*_start/__*_end symbols tell the emulator what to map. */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1M
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 512K
}

ENTRY(impgen_halt)

SECTIONS
{
    .text : ALIGN(4)
    {
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > FLASH

    .stack (NOLOAD) : ALIGN(8)
    {
        __stack_bottom = .;
        . += 64K;
        __stack_top = .;
    } > RAM

    .data : ALIGN(4)
    {
        *(.data .data.*)
        . = ALIGN(4);
    } > RAM AT > FLASH

    .bss (NOLOAD) : ALIGN(4)
    {
        *(.bss .bss.* COMMON)
        . = ALIGN(8);
    } > RAM

    __arena_start = .;
    __arena_end = ORIGIN(RAM) + LENGTH(RAM);
    __flash_start = ORIGIN(FLASH);
    __flash_end = ORIGIN(FLASH) + LENGTH(FLASH);
    __ram_start = ORIGIN(RAM);
    __ram_end = ORIGIN(RAM) + LENGTH(RAM);

    /* no C++ exceptions on this board: no unwind tables */
    /DISCARD/ : { *(.ARM.exidx*) *(.ARM.extab*) }
}
