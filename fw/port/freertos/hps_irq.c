/* Interrupt plumbing for FreeRTOS on the Cyclone V HPS: the kernel tick from the MPU
 * private timer and the control tick from the FPGA.
 *
 * The GCC/ARM_CA9 port's FreeRTOS_IRQ_Handler acknowledges the GIC (reads ICCIAR),
 * calls vApplicationIRQHandler(ICCIAR) with interrupts re-enabled for nesting, and
 * writes ICCEOIR.  We dispatch on the interrupt ID:
 *   29 (private timer)  → FreeRTOS_Tick_Handler (which calls vClearTickInterrupt);
 *   72 (f2h_irq0[0])    → the FPGA tick: wake the control task.  The FPGA's IRQ is a
 *                         level that stays high until the control task acknowledges
 *                         the tick in the register bank, so the ISR masks ID 72 at the
 *                         distributor and the control task unmasks it after the ack
 *                         (bk_hps_tick_irq_rearm) — otherwise the level would re-enter
 *                         the ISR forever.
 * This file must not touch the FPU (the port does not save FPU state for ISRs): it is
 * compiled with -mgeneral-regs-only. */
#include <stdint.h>

#include "FreeRTOS.h"
#include "task.h"

#include "beearm/osal.h"

#define GICD_BASE configINTERRUPT_CONTROLLER_BASE_ADDRESS
#define GICD_ISENABLER(n) (*(volatile uint32_t *)(GICD_BASE + 0x100u + 4u * (n)))
#define GICD_ICENABLER(n) (*(volatile uint32_t *)(GICD_BASE + 0x180u + 4u * (n)))
#define GICD_IPRIORITYR(id) (*(volatile uint8_t *)(GICD_BASE + 0x400u + (id)))
#define GICD_ITARGETSR(id) (*(volatile uint8_t *)(GICD_BASE + 0x800u + (id)))
#define GICD_ICFGR(n) (*(volatile uint32_t *)(GICD_BASE + 0xC00u + 4u * (n)))

#define PTIMER_BASE 0xFFFEC600u
#define PTIMER_LOAD (*(volatile uint32_t *)(PTIMER_BASE + 0x0u))
#define PTIMER_CONTROL (*(volatile uint32_t *)(PTIMER_BASE + 0x8u))
#define PTIMER_ISR (*(volatile uint32_t *)(PTIMER_BASE + 0xCu))

/* GIC priority bytes: the Cyclone V implements the top 5 bits (32 levels). */
#define GIC_PRIO(level) ((uint8_t)((level) << 3))

extern void FreeRTOS_Tick_Handler(void);
void vApplicationIRQHandler(uint32_t ulICCIAR);
void bk_hps_tick_irq_init(bk_osal_event_t *control_tick);
void bk_hps_tick_irq_rearm(void);

static bk_osal_event_t *tick_event;
static volatile uint32_t spurious_irqs;

void vConfigureTickInterrupt(void)
{
    PTIMER_CONTROL = 0;
    PTIMER_LOAD = configPERIPHCLK_HZ / configTICK_RATE_HZ - 1u;
    PTIMER_ISR = 1u;                        /* clear a stale event flag */
    GICD_IPRIORITYR(BK_GIC_ID_PRIVATE_TIMER) = GIC_PRIO(configUNIQUE_INTERRUPT_PRIORITIES - 1);
    GICD_ISENABLER(BK_GIC_ID_PRIVATE_TIMER / 32u) = 1u << (BK_GIC_ID_PRIVATE_TIMER % 32u);
    PTIMER_CONTROL = (1u << 2) | (1u << 1) | 1u; /* IRQ enable, auto-reload, enable */
}

void vClearTickInterrupt(void) { PTIMER_ISR = 1u; }

void bk_hps_tick_irq_init(bk_osal_event_t *control_tick)
{
    uint32_t id = BK_GIC_ID_F2H_IRQ0;
    tick_event = control_tick;
    GICD_ICENABLER(id / 32u) = 1u << (id % 32u);
    GICD_ICFGR(id / 16u) &= ~(2u << (2u * (id % 16u))); /* level-sensitive */
    GICD_ITARGETSR(id) = 0x01u;                         /* CPU0 runs the control task */
    GICD_IPRIORITYR(id) = GIC_PRIO(configMAX_API_CALL_INTERRUPT_PRIORITY);
    GICD_ISENABLER(id / 32u) = 1u << (id % 32u);
}

void bk_hps_tick_irq_rearm(void)
{
    GICD_ISENABLER(BK_GIC_ID_F2H_IRQ0 / 32u) = 1u << (BK_GIC_ID_F2H_IRQ0 % 32u);
}

void vApplicationIRQHandler(uint32_t ulICCIAR)
{
    uint32_t id = ulICCIAR & 0x3FFu;
    if (id == BK_GIC_ID_PRIVATE_TIMER) {
        FreeRTOS_Tick_Handler();
    } else if (id == BK_GIC_ID_F2H_IRQ0 && tick_event) {
        GICD_ICENABLER(id / 32u) = 1u << (id % 32u);
        bk_osal_event_signal_from_isr(tick_event);
    } else {
        spurious_irqs++;
    }
}

/* Static memory the kernel asks for when dynamic allocation is off. */
void vApplicationGetIdleTaskMemory(StaticTask_t **tcb, StackType_t **stack, uint32_t *words);
void vApplicationGetIdleTaskMemory(StaticTask_t **tcb, StackType_t **stack, uint32_t *words)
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

/* A failed kernel assertion stops the core with interrupts off; the FPGA watchdog then
 * bites and forces every drive off — the safe state needs no software. */
void vAssertCalled(const char *file, int line)
{
    (void)file;
    (void)line;
    taskDISABLE_INTERRUPTS();
    for (;;) {
    }
}
