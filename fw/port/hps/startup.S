/* Cortex-A9 start-up for the Cyclone V HPS (DE1-SoC), shared by the FreeRTOS image and
 * the kernel-less bare-metal image of the control path.
 *
 * Entered at _start in SVC mode by U-Boot (the image is linked at 0x00100000 in DDR,
 * see hps.ld; `go 0x100000` or a U-Boot `bootm` of the raw binary).  It:
 *   1. installs our vector table through VBAR (U-Boot leaves its own at 0x0),
 *   2. gives every exception mode its own stack (sizes in hps.ld),
 *   3. enables VFP/NEON (CPACR cp10/cp11 full access, FPEXC.EN) — the firmware is
 *      built -mfloat-abi=hard, so this must precede any C code,
 *   4. copies .data (a no-op when loaded in RAM as here) and zeroes .bss,
 *   5. calls main() in SVC mode; FreeRTOS's vTaskStartScheduler() never returns.
 * IRQ and SVC go to the FreeRTOS port's handlers when linked with the kernel; the
 * bare-metal image has no IRQs enabled and gets the weak defaults (a fault loop). */
    .syntax unified
    .arm

    .section .vectors, "ax"
    .align 5
    .global bk_vectors
bk_vectors:
    ldr pc, =_start
    ldr pc, =bk_undef_handler
    ldr pc, =FreeRTOS_SWI_Handler
    ldr pc, =bk_pabort_handler
    ldr pc, =bk_dabort_handler
    nop
    ldr pc, =FreeRTOS_IRQ_Handler
    ldr pc, =bk_fiq_handler

    .text
    .global _start
_start:
    cpsid if
    ldr r0, =bk_vectors
    mcr p15, 0, r0, c12, c0, 0          /* VBAR */
    mrc p15, 0, r0, c1, c0, 0           /* SCTLR: V=0 so VBAR is used */
    bic r0, r0, #(1 << 13)
    mcr p15, 0, r0, c1, c0, 0
    isb

    cps #0x12                           /* IRQ */
    ldr sp, =__irq_stack_top
    cps #0x11                           /* FIQ */
    ldr sp, =__fiq_stack_top
    cps #0x17                           /* ABT */
    ldr sp, =__abt_stack_top
    cps #0x1B                           /* UND */
    ldr sp, =__und_stack_top
    cps #0x1F                           /* SYS (FreeRTOS tasks run here) */
    ldr sp, =__sys_stack_top
    cps #0x13                           /* SVC */
    ldr sp, =__svc_stack_top

    mrc p15, 0, r0, c1, c0, 2           /* CPACR: cp10, cp11 full access */
    orr r0, r0, #(0xF << 20)
    mcr p15, 0, r0, c1, c0, 2
    isb
    mov r0, #(1 << 30)                  /* FPEXC.EN */
    vmsr fpexc, r0

    ldr r0, =__data_load
    ldr r1, =__data_start
    ldr r2, =__data_end
1:  cmp r1, r2
    ldrlo r3, [r0], #4
    strlo r3, [r1], #4
    blo 1b

    ldr r1, =__bss_start
    ldr r2, =__bss_end
    mov r3, #0
2:  cmp r1, r2
    strlo r3, [r1], #4
    blo 2b

    bl main
3:  wfi
    b 3b

/* Unexpected exceptions park the core with interrupts off; the FPGA watchdog, no
 * longer petted, then forces every drive off (see docs/gateware.md). */
    .weak FreeRTOS_SWI_Handler, FreeRTOS_IRQ_Handler
    .global bk_undef_handler, bk_pabort_handler, bk_dabort_handler, bk_fiq_handler
FreeRTOS_SWI_Handler:
FreeRTOS_IRQ_Handler:
bk_undef_handler:
bk_pabort_handler:
bk_dabort_handler:
bk_fiq_handler:
    cpsid if
4:  wfi
    b 4b
    .ltorg
