/* STM32F407VG: 1 MB flash, 128 KB SRAM (the 64 KB CCM is not used). */
ENTRY(reset_handler)
MEMORY
{
    FLASH (rx) : ORIGIN = 0x08000000, LENGTH = 1024K
    RAM (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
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
    /* what a reset keeps: the fault handler's record for the next boot (startup clears none of it) */
    .noinit (NOLOAD) : { *(.noinit*) . = ALIGN(4); _noinit_end = .; } > RAM
    /* the stack: what is left; the build checks 4 KB of it are free */
    _stack_min = 4K;
    ASSERT(_noinit_end + _stack_min <= _stack_top, "no room for the stack")
}
