/* Linker script for beearm on the Cyclone V HPS: one image in DDR at 0x00100000 (where
 * U-Boot loads a bare-metal application), run from RAM, so .data needs no copy.
 * The MPU private peripherals (0xFFFEC000), the lightweight HPS-to-FPGA bridge
 * (0xFF200000: our register bank) and the on-chip RAM (0xFFFF0000) lie outside it. */
ENTRY(_start)

MEMORY
{
    DDR (rwx) : ORIGIN = 0x00100000, LENGTH = 0x3FF00000
}

IRQ_STACK_SIZE = 0x1000;
FIQ_STACK_SIZE = 0x400;
ABT_STACK_SIZE = 0x400;
UND_STACK_SIZE = 0x400;
SVC_STACK_SIZE = 0x2000;
SYS_STACK_SIZE = 0x4000;

SECTIONS
{
    .text : {
        KEEP(*(.vectors))
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > DDR

    .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > DDR

    __data_load = .;
    .data : {
        __data_start = .;
        *(.data .data.*)
        . = ALIGN(4);
        __data_end = .;
    } > DDR

    .bss (NOLOAD) : {
        __bss_start = .;
        *(.bss .bss.* COMMON)
        . = ALIGN(4);
        __bss_end = .;
    } > DDR

    .stacks (NOLOAD) : {
        . = ALIGN(8);
        . += IRQ_STACK_SIZE; __irq_stack_top = .;
        . += FIQ_STACK_SIZE; __fiq_stack_top = .;
        . += ABT_STACK_SIZE; __abt_stack_top = .;
        . += UND_STACK_SIZE; __und_stack_top = .;
        . += SVC_STACK_SIZE; __svc_stack_top = .;
        . += SYS_STACK_SIZE; __sys_stack_top = .;
    } > DDR

    end = .;        /* newlib's sbrk end marker (unused: no heap in the control path) */
}
