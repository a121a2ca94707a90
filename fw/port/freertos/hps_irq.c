/* Interrupt plumbing for FreeRTOS on the Cortex-A9 HPS: the GIC, the kernel tick from
 * the MPU private timer and the control tick from the FPGA (addresses: board.h).
 *
 * The GCC/ARM_CA9 port's FreeRTOS_IRQ_Handler acknowledges the GIC (reads ICCIAR) and
 * calls vApplicationIRQHandler(ICCIAR) with interrupts re-enabled for nesting, then
 * writes ICCEOIR.  We define vApplicationFPUSafeIRQHandler, not vApplicationIRQHandler:
 * the port's own (weak) vApplicationIRQHandler then saves FPSCR and the caller-saved VFP
 * registers (d0–d7, d16–d31) around ours, so the kernel, the OSAL and whatever they call
 * from here may use the FPU — which GCC is free to do in any code built with
 * -mfpu=neon.  The dispatch (FreeRTOSConfig.h has the priority table):
 *   kernel tick (private timer, PPI 29) → FreeRTOS_Tick_Handler (which calls
 *                         vClearTickInterrupt);
 *   FPGA tick (f2h_irq0[0], SPI 72)     → wake the control task.  The FPGA's IRQ is a
 *                         level that stays high until the control task acknowledges the
 *                         tick in the register bank, so the ISR masks it at the
 *                         distributor and the control task unmasks it after the ack
 *                         (bk_hps_tick_irq_rearm) — otherwise the level would re-enter
 *                         the ISR forever.
 * Nothing relies on the boot loader: vConfigureTickInterrupt() (called by the port when
 * the scheduler starts) enables the GIC distributor and CPU interface itself. */
#include <stdint.h>

#include "FreeRTOS.h"
#include "task.h"

#include "beearm/osal.h"
#include "gic.h"
#include "uart.h"

#define PTIMER_BASE (BK_BOARD_PERIPHBASE + 0x600u)
#define PTIMER_LOAD (*(volatile uint32_t *)(PTIMER_BASE + 0x0u))
#define PTIMER_CONTROL (*(volatile uint32_t *)(PTIMER_BASE + 0x8u))
#define PTIMER_ISR (*(volatile uint32_t *)(PTIMER_BASE + 0xCu))

/* The levels of FreeRTOSConfig.h's table, checked against the port's rules here. */
#define KERNEL_TICK_LEVEL portLOWEST_USABLE_INTERRUPT_PRIORITY
#define FPGA_TICK_LEVEL configMAX_API_CALL_INTERRUPT_PRIORITY
_Static_assert(KERNEL_TICK_LEVEL < configUNIQUE_INTERRUPT_PRIORITIES - 1,
               "the lowest level equals the unmasked priority mask: never forwarded");
_Static_assert(FPGA_TICK_LEVEL >= configMAX_API_CALL_INTERRUPT_PRIORITY,
               "an ISR that calls the FreeRTOS API must not be more urgent than the max API level");
_Static_assert(FPGA_TICK_LEVEL < KERNEL_TICK_LEVEL, "the control tick pre-empts the kernel tick");

extern void FreeRTOS_Tick_Handler(void);
void vApplicationFPUSafeIRQHandler(uint32_t ulICCIAR);
void bk_hps_tick_irq_init(bk_osal_event_t *control_tick);
void bk_hps_tick_irq_rearm(void);
uint32_t bk_hps_spurious_irqs(void);

static bk_osal_event_t *tick_event;
static volatile uint32_t spurious_irqs;
static int gic_ready;

static void gic_once(void)
{
    if (!gic_ready) {
        bk_gic_init();
        gic_ready = 1;
    }
}

void vConfigureTickInterrupt(void)
{
    gic_once();
    PTIMER_CONTROL = 0;
    PTIMER_LOAD = configPERIPHCLK_HZ / configTICK_RATE_HZ - 1u;
    PTIMER_ISR = 1u; /* clear a stale event flag */
    bk_gic_configure(BK_GIC_ID_PRIVATE_TIMER, KERNEL_TICK_LEVEL, 1);
    configASSERT(bk_gic_priority_byte(BK_GIC_ID_PRIVATE_TIMER) ==
                 (uint8_t)(KERNEL_TICK_LEVEL << portPRIORITY_SHIFT));
    PTIMER_CONTROL = (1u << 2) | (1u << 1) | 1u; /* IRQ enable, auto-reload, enable */
}

void vClearTickInterrupt(void)
{
    PTIMER_ISR = 1u;
}

void bk_hps_tick_irq_init(bk_osal_event_t *control_tick)
{
    gic_once();
    tick_event = control_tick;
    bk_gic_configure(BK_GIC_ID_F2H_IRQ0, FPGA_TICK_LEVEL, 0); /* level-sensitive */
}

void bk_hps_tick_irq_rearm(void)
{
    bk_gic_enable(BK_GIC_ID_F2H_IRQ0);
}

uint32_t bk_hps_spurious_irqs(void)
{
    return spurious_irqs;
}

void vApplicationFPUSafeIRQHandler(uint32_t ulICCIAR)
{
    uint32_t id = ulICCIAR & 0x3FFu;
#ifdef BK_TEST_CLOBBER_FPU_IN_IRQ
    /* Test builds only (tests/fw/test_emulator.py): scribble over every VFP register and
     * FPSCR the AAPCS lets a callee clobber, as compiled code in an ISR may.  A task's
     * floating point survives only if the port saved them around this handler. */
    __asm__ volatile(
        "vmov.i64 d0, #0xff00ff00ff00ff00\n vmov.i64 d1, #0xff00ff00ff00ff00\n"
        "vmov d2, d0\n vmov d3, d0\n vmov d4, d0\n vmov d5, d0\n vmov d6, d0\n vmov d7, d0\n"
        "vmov d16, d0\n vmov d17, d0\n vmov d18, d0\n vmov d19, d0\n vmov d20, d0\n"
        "vmov d21, d0\n vmov d22, d0\n vmov d23, d0\n vmov d24, d0\n vmov d25, d0\n"
        "vmov d26, d0\n vmov d27, d0\n vmov d28, d0\n vmov d29, d0\n vmov d30, d0\n"
        "vmov d31, d0\n"
        "mov r3, #0x00c00000\n vmsr fpscr, r3\n" /* round towards zero */
        ::
            : "r3", "d0", "d1", "d2", "d3", "d4", "d5", "d6", "d7", "d16", "d17", "d18", "d19",
              "d20", "d21", "d22", "d23", "d24", "d25", "d26", "d27", "d28", "d29", "d30", "d31");
#endif
    if (id == BK_GIC_ID_PRIVATE_TIMER) {
        FreeRTOS_Tick_Handler();
    } else if (id == BK_GIC_ID_F2H_IRQ0 && tick_event) {
        bk_gic_disable(id);
        bk_osal_event_signal_from_isr(tick_event);
    } else if (id != 1023u) { /* 1023: spurious by the GIC's own account */
        spurious_irqs++;
    }
}

/* Static memory the kernel asks for when dynamic allocation is off. */
void vApplicationGetIdleTaskMemory(StaticTask_t **tcb, StackType_t **stack,
                                   configSTACK_DEPTH_TYPE *words);
void vApplicationGetIdleTaskMemory(StaticTask_t **tcb, StackType_t **stack,
                                   configSTACK_DEPTH_TYPE *words)
{
    static StaticTask_t idle_tcb;
    static StackType_t idle_stack[configMINIMAL_STACK_SIZE];
    *tcb = &idle_tcb;
    *stack = idle_stack;
    *words = configMINIMAL_STACK_SIZE;
}

void vApplicationStackOverflowHook(TaskHandle_t task, char *name);
void vApplicationStackOverflowHook(TaskHandle_t task, char *name)
{
    (void)task;
    (void)name;
    vAssertCalled(__FILE__, __LINE__);
}

/* A failed kernel assertion reports file and line on the UART (the fault report's
 * format, docs/runtime.md) and stops the core with interrupts off; the FPGA watchdog
 * then bites and forces every drive off — the safe state needs no software. */
void vAssertCalled(const char *file, int line)
{
    taskDISABLE_INTERRUPTS();
    char num[12];
    int n = 0;
    unsigned v = line > 0 ? (unsigned)line : 0u;
    do {
        num[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v && n < 11);
    bk_uart_putc_raw(0);
    for (const char *p = "beearm FAULT ASSERT "; *p; p++)
        bk_uart_putc_raw((uint8_t)*p);
    for (const char *p = file; p && *p; p++)
        bk_uart_putc_raw((uint8_t)*p);
    bk_uart_putc_raw(':');
    while (n)
        bk_uart_putc_raw((uint8_t)num[--n]);
    for (const char *p = " -- core parked, drives off by the FPGA watchdog\r\n"; *p; p++)
        bk_uart_putc_raw((uint8_t)*p);
    bk_uart_putc_raw(0);
    for (;;) {
    }
}
