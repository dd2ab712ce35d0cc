/* SAM3X8E: 512 KB flash at 0x80000 in two planes (the image in plane 0; the settings in the
 * last two pages of plane 1, 0xFFE00 and 0xFFF00), 96 KB SRAM (SRAM0 mirrored at 0x20070000,
 * just below SRAM1 at 0x20080000: one block). */
ENTRY(reset_handler)
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00080000, LENGTH = 256K
    RAM (rwx) : ORIGIN = 0x20070000, LENGTH = 96K
}
_stack_top = ORIGIN(RAM) + LENGTH(RAM);
SECTIONS
{
    .isr_vector : { KEEP(*(.isr_vector)) KEEP(*(.twr_id)) . = ALIGN(4); } > FLASH
    .text : { *(.text*) *(.rodata*) . = ALIGN(4); } > FLASH
    .ARM.exidx : { *(.ARM.exidx*) } > FLASH
    _data_load = LOADADDR(.data);
    .data : { _data_start = .; *(.data*) . = ALIGN(4); _data_end = .; } > RAM AT > FLASH
    .bss (NOLOAD) : { _bss_start = .; *(.bss*) *(COMMON) . = ALIGN(4); _bss_end = .; } > RAM AT > RAM
    _stack_min = 4K;
    ASSERT(_bss_end + _stack_min <= _stack_top, "no room for the stack")
}
