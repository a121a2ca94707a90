/* Cortex-A9 start-up, shared by every HPS image (FreeRTOS and kernel-less, MMIO and
 * HIL) on every board (fw/board/<board>/board.h: the DE1-SoC, the emulated board).
 *
 * Entered at _start in SVC mode — by U-Boot on the DE1-SoC (`bootelf`, docs/runtime.md
 * "Bring-up on the board"), by QEMU on the emulated board, where both CPUs start here.
 * In order:
 *   1. IRQ/FIQ off; any CPU but CPU0 (MPIDR.CPUID) parks in WFE for good (the firmware
 *      is single-core; U-Boot keeps CPU1 in reset on the board, QEMU does not);
 *   2. if whoever ran before us left the D-cache or the MMU on, clean and invalidate L1
 *      and the L2 controller and turn them off, so no dirty line of ours is lost when
 *      bk_cpu_init() later invalidates the caches;
 *   3. our vector table through VBAR; a stack per exception mode (sizes in hps.ld);
 *   4. VFP/NEON on (CPACR cp10/cp11, FPEXC.EN): the firmware is -mfloat-abi=hard, so
 *      before any C;
 *   5. .data copied (a no-op when loaded in RAM) and .bss zeroed;
 *   6. bk_cpu_init() (cpu.c): flat translation table, MMU, L1 caches, branch
 *      prediction, SCU, L2 — the image runs cached from here on;
 *   7. main() in SVC mode; FreeRTOS's vTaskStartScheduler() never returns.
 * IRQ and SVC go to the FreeRTOS port's handlers when linked with the kernel.  Undefined
 * instructions and aborts save the faulting context and call bk_cpu_fault() (cpu.c),
 * which reports what faulted on the UART and parks the core: the FPGA watchdog, no
 * longer petted, then forces every drive off. */
#include "board.h"

    .syntax unified
    .arm

    .section .vectors, "ax"
    .align 5
    .global bk_vectors
bk_vectors:
    ldr pc, =_start
    ldr pc, =bk_undef_entry
    ldr pc, =FreeRTOS_SWI_Handler
    ldr pc, =bk_pabort_entry
    ldr pc, =bk_dabort_entry
    nop
    ldr pc, =FreeRTOS_IRQ_Handler
    ldr pc, =bk_fiq_entry

    .text
    .global _start
_start:
    cpsid if
    mrc p15, 0, r0, c0, c0, 5           /* MPIDR */
    ands r0, r0, #3                     /* CPUID */
    bne bk_park_secondary

    /* 2. Caches left on by a boot loader: clean + invalidate, then off. */
    mrc p15, 0, r0, c1, c0, 0           /* SCTLR */
    tst r0, #(1 << 2)                   /* C */
    blne bk_l1_dcache_clean_inv_all
#if BK_BOARD_L2C_BASE
    ldr r4, =BK_BOARD_L2C_BASE
    ldr r0, [r4, #0x100]                /* REG1_CONTROL */
    tst r0, #1
    beq 1f
    ldr r0, =0xFF                       /* all 8 ways */
    str r0, [r4, #0x7FC]                /* CLEAN_INV_WAY */
0:  ldr r0, [r4, #0x7FC]
    tst r0, #0xFF
    bne 0b
    mov r0, #0
    str r0, [r4, #0x730]                /* CACHE_SYNC */
    str r0, [r4, #0x100]                /* L2 off */
1:
#endif
    mrc p15, 0, r0, c1, c0, 0
    bic r0, r0, #(1 << 0)               /* M */
    bic r0, r0, #(1 << 2)               /* C */
    bic r0, r0, #(1 << 11)              /* Z */
    bic r0, r0, #(1 << 12)              /* I */
    bic r0, r0, #(1 << 13)              /* V = 0: VBAR is used */
    mcr p15, 0, r0, c1, c0, 0
    isb

    /* 3. Vectors and stacks. */
    ldr r0, =bk_vectors
    mcr p15, 0, r0, c12, c0, 0          /* VBAR */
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

    /* 4. VFP/NEON. */
    mrc p15, 0, r0, c1, c0, 2           /* CPACR: cp10, cp11 full access */
    orr r0, r0, #(0xF << 20)
    mcr p15, 0, r0, c1, c0, 2
    isb
    mov r0, #(1 << 30)                  /* FPEXC.EN */
    vmsr fpexc, r0

    /* 5. .data, .bss. */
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

    /* 6, 7. */
    bl bk_cpu_init
    bl main
3:  wfi
    b 3b

/* Secondary CPUs: nothing for them to do; WFE with interrupts off, for good. */
bk_park_secondary:
    dsb
4:  wfe
    b 4b

/* Clean and invalidate every L1 data-cache line by set/way (ARMv7 ARM B4.2.1): the
 * Cortex-A9 has one data cache level below the point of coherency that matters here.
 * Uses r0-r3, r5-r7 (no memory: it runs before the stacks are ours). */
    .global bk_l1_dcache_clean_inv_all
bk_l1_dcache_clean_inv_all:
    mov r3, #0
    mcr p15, 2, r3, c0, c0, 0           /* CSSELR = L1 data */
    isb
    mrc p15, 1, r0, c0, c0, 0           /* CCSIDR */
    and r1, r0, #7                      /* log2(line words) - 2 */
    add r1, r1, #4                      /* set shift = log2(line bytes) */
    ldr r3, =0x3FF
    and r3, r3, r0, lsr #3              /* ways - 1 */
    clz r5, r3                          /* way shift */
    ldr r7, =0x7FFF
    and r7, r7, r0, lsr #13             /* sets - 1 */
5:  mov r6, r3                          /* way */
6:  lsl r2, r6, r5
    orr r2, r2, r7, lsl r1              /* way | set (level 0) */
    mcr p15, 0, r2, c7, c14, 2          /* DCCISW */
    subs r6, r6, #1
    bge 6b
    subs r7, r7, #1
    bge 5b
    dsb
    bx lr

/* Fault entries: r0 = kind, r1 = the faulting instruction's address, then C.  The mode's
 * own stack (hps.ld) holds the C frame; nothing returns. */
    .weak FreeRTOS_SWI_Handler, FreeRTOS_IRQ_Handler
    .global bk_undef_entry, bk_pabort_entry, bk_dabort_entry, bk_fiq_entry
bk_undef_entry:
    sub r1, lr, #4                      /* ARM state: the undefined instruction */
    mov r0, #1
    b bk_fault_common
bk_pabort_entry:
    sub r1, lr, #4
    mov r0, #2
    b bk_fault_common
bk_dabort_entry:
    sub r1, lr, #8                      /* the load/store that aborted */
    mov r0, #3
    b bk_fault_common
FreeRTOS_SWI_Handler:                   /* weak: only without a kernel */
    sub r1, lr, #4
    mov r0, #4
    b bk_fault_common
FreeRTOS_IRQ_Handler:                   /* weak: an IRQ where none is enabled */
bk_fiq_entry:
    sub r1, lr, #4
    mov r0, #5
bk_fault_common:
    cpsid if
    bl bk_cpu_fault
7:  wfi
    b 7b
    .ltorg
