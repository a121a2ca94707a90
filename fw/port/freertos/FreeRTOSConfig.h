/* FreeRTOS configuration for beearm on the Cyclone V HPS (DE1-SoC), GCC/ARM_CA9 port.
 *
 * Hardware facts this file encodes (Cyclone V HPS TRM, Cortex-A9 MPCore TRM):
 *   - GIC distributor at 0xFFFED000, CPU interface at 0xFFFEC100: the port wants the
 *     distributor base and the CPU interface as an offset from it, hence −0xF00.
 *   - 32 unique priorities implemented by the Cyclone V GIC (5 priority bits).
 *   - The kernel tick comes from the MPU private timer (0xFFFEC600, GIC ID 29, clocked
 *     by PERIPHCLK = mpu_clk / 4); hps_tick.c programs it (configSETUP_TICK_INTERRUPT).
 *   - The control tick is NOT the kernel tick: it is the FPGA tick timer's level IRQ on
 *     f2h_irq0[0] = GIC ID 72, dispatched by vApplicationIRQHandler (hps_irq.c).
 *   - FPU: the control task (kinematics, trajectory, in double precision) and the link
 *     task use VFP/NEON, so every task gets an FPU context (configUSE_TASK_FPU_SUPPORT
 *     2): the A9 port then saves d0–d31 + FPSCR on every context switch.  ISRs must not
 *     use the FPU (compile hps_irq.c with -mgeneral-regs-only), since the port does not
 *     save FPU state on interrupt entry.
 *   - No heap: everything is statically allocated by the OSAL. */
#ifndef FREERTOS_CONFIG_H
#define FREERTOS_CONFIG_H

#ifndef __ASSEMBLER__
#include <stdint.h>
void vConfigureTickInterrupt(void);
void vClearTickInterrupt(void);
void vAssertCalled(const char *file, int line);
#endif

#define configCPU_CLOCK_HZ 800000000UL
#define configPERIPHCLK_HZ (configCPU_CLOCK_HZ / 4UL)
#define configTICK_RATE_HZ 1000
#define configUSE_PREEMPTION 1
#define configUSE_PORT_OPTIMISED_TASK_SELECTION 1
#define configUSE_TICKLESS_IDLE 0
#define configMAX_PRIORITIES 8
#define configMINIMAL_STACK_SIZE 512 /* words */
#define configMAX_TASK_NAME_LEN 12
#define configUSE_16_BIT_TICKS 0
#define configTICK_TYPE_WIDTH_IN_BITS TICK_TYPE_WIDTH_32_BITS
#define configIDLE_SHOULD_YIELD 1
#define configUSE_TASK_NOTIFICATIONS 1
#define configUSE_MUTEXES 1
#define configUSE_RECURSIVE_MUTEXES 0
#define configUSE_COUNTING_SEMAPHORES 1
#define configQUEUE_REGISTRY_SIZE 0
#define configUSE_QUEUE_SETS 0
#define configUSE_TIME_SLICING 0 /* rate-monotonic: equal priorities never share */
#define configUSE_NEWLIB_REENTRANT 0
#define configENABLE_BACKWARD_COMPATIBILITY 0

#define configSUPPORT_STATIC_ALLOCATION 1
#define configSUPPORT_DYNAMIC_ALLOCATION 0

#define configUSE_IDLE_HOOK 0
#define configUSE_TICK_HOOK 0
#define configCHECK_FOR_STACK_OVERFLOW 2
#define configUSE_MALLOC_FAILED_HOOK 0
#define configUSE_DAEMON_TASK_STARTUP_HOOK 0
#define configGENERATE_RUN_TIME_STATS 0
#define configUSE_TRACE_FACILITY 0
#define configUSE_STATS_FORMATTING_FUNCTIONS 0
#define configUSE_CO_ROUTINES 0
#define configUSE_TIMERS 0

/* Cortex-A9 / GIC specifics used by portable/GCC/ARM_CA9. */
#define configINTERRUPT_CONTROLLER_BASE_ADDRESS 0xFFFED000UL
#define configINTERRUPT_CONTROLLER_CPU_INTERFACE_OFFSET (-0xF00L)
#define configUNIQUE_INTERRUPT_PRIORITIES 32
/* Interrupts at numerically lower (more urgent) GIC priority than this may not call the
 * FreeRTOS API; the FPGA tick IRQ is set to exactly this level so it can notify. */
#define configMAX_API_CALL_INTERRUPT_PRIORITY 18
#define configUSE_TASK_FPU_SUPPORT 2
#define configSETUP_TICK_INTERRUPT() vConfigureTickInterrupt()
#define configCLEAR_TICK_INTERRUPT() vClearTickInterrupt()

/* GIC IDs (Cyclone V HPS TRM, GIC interrupt map). */
#define BK_GIC_ID_PRIVATE_TIMER 29u
#define BK_GIC_ID_F2H_IRQ0 72u /* FPGA tick timer IRQ (f2h_irq0[0]) */

#define INCLUDE_vTaskPrioritySet 0
#define INCLUDE_uxTaskPriorityGet 0
#define INCLUDE_vTaskDelete 1
#define INCLUDE_vTaskSuspend 1
#define INCLUDE_vTaskDelayUntil 1
#define INCLUDE_xTaskDelayUntil 1
#define INCLUDE_vTaskDelay 1
#define INCLUDE_xTaskGetCurrentTaskHandle 1
#define INCLUDE_xTaskGetSchedulerState 1

#define configASSERT(x)                                                             \
    do {                                                                            \
        if (!(x)) vAssertCalled(__FILE__, __LINE__);                                \
    } while (0)

#endif
