/* FreeRTOS configuration for beearm on the Cortex-A9 HPS (GCC/ARM_CA9 port), for every
 * board of fw/board/ (the DE1-SoC, the emulated board): addresses, clocks and the GIC's
 * priority bits come from board.h.
 *
 * Kernel versions: written for and tested with FreeRTOS-Kernel V11 (CI builds V11.3.0
 * from ../shared/third_party/FreeRTOS-Kernel).  V11 refuses the pre-V11 names used
 * together with their replacements, so this file uses only the new ones
 * (configTICK_TYPE_WIDTH_IN_BITS, INCLUDE_xTaskDelayUntil): V10.5 and later accept
 * them too; older kernels (which knew only configUSE_16_BIT_TICKS /
 * INCLUDE_vTaskDelayUntil) are not supported.
 *
 * Interrupts the image uses, against the port's rules (levels: 0 most urgent;
 * GIC priority byte = level << portPRIORITY_SHIFT):
 *   | source              | GIC ID | level                                  | API |
 *   | FPGA tick (f2h_irq0)| 72     | configMAX_API_CALL_INTERRUPT_PRIORITY  | FromISR: allowed (not more urgent than the max API level) |
 *   | kernel tick         | 29     | portLOWEST_USABLE_INTERRUPT_PRIORITY   | tick handler |
 *   | UART                | —      | polled by the link task: no interrupt  |     |
 * The lowest level (configUNIQUE_INTERRUPT_PRIORITIES − 1) equals the unmasked priority
 * mask the port programs, so the GIC would never forward it: the kernel tick sits one
 * level above (hps_irq.c asserts it at start-up).
 *   - The control tick is NOT the kernel tick: the FPGA tick timer's level IRQ wakes the
 *     control task (hps_irq.c).
 *   - FPU: the control task (kinematics, trajectory, in double precision) and the link
 *     task use VFP/NEON, so every task gets an FPU context (configUSE_TASK_FPU_SUPPORT
 *     2): the port saves d0–d31 + FPSCR on every context switch.  Interrupts: the IRQ
 *     handler is vApplicationFPUSafeIRQHandler (hps_irq.c), so the port's
 *     vApplicationIRQHandler saves the caller-saved VFP registers and FPSCR before any C
 *     runs in IRQ context — the kernel, the OSAL and anything they call may use the FPU
 *     (the compiler is free to), by construction rather than by luck.
 *   - No heap: everything is statically allocated by the OSAL. */
#ifndef FREERTOS_CONFIG_H
#define FREERTOS_CONFIG_H

#include "board.h"

#ifndef __ASSEMBLER__
#include <stdint.h>
void vConfigureTickInterrupt(void);
void vClearTickInterrupt(void);
void vAssertCalled(const char *file, int line);
#endif

#define configCPU_CLOCK_HZ ((unsigned long)BK_BOARD_CPU_HZ)
#define configPERIPHCLK_HZ ((unsigned long)BK_BOARD_PERIPHCLK_HZ)
#define configTICK_RATE_HZ 1000
#define configUSE_PREEMPTION 1
#define configUSE_PORT_OPTIMISED_TASK_SELECTION 1
#define configUSE_TICKLESS_IDLE 0
#define configMAX_PRIORITIES 8
#define configMINIMAL_STACK_SIZE 512 /* words */
#define configMAX_TASK_NAME_LEN 12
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

/* Cortex-A9 / GIC specifics used by portable/GCC/ARM_CA9: the distributor base, and the
 * CPU interface as an offset from it (PERIPHBASE + 0x100 − (PERIPHBASE + 0x1000)). */
#define configINTERRUPT_CONTROLLER_BASE_ADDRESS ((unsigned long)BK_BOARD_PERIPHBASE + 0x1000UL)
#define configINTERRUPT_CONTROLLER_CPU_INTERFACE_OFFSET (-0xF00L)
#define configUNIQUE_INTERRUPT_PRIORITIES BK_BOARD_GIC_PRIORITY_LEVELS
/* Interrupts more urgent (numerically lower) than this level may not call the FreeRTOS
 * API; the port requires it above half the levels.  The FPGA tick IRQ is set to exactly
 * this level so it can notify the control task.  32 levels: 18; 256 levels: 144. */
#define configMAX_API_CALL_INTERRUPT_PRIORITY \
    (configUNIQUE_INTERRUPT_PRIORITIES / 2 + configUNIQUE_INTERRUPT_PRIORITIES / 16)
#define configUSE_TASK_FPU_SUPPORT 2
#define configSETUP_TICK_INTERRUPT() vConfigureTickInterrupt()
#define configCLEAR_TICK_INTERRUPT() vClearTickInterrupt()

/* GIC IDs (board.h). */
#define BK_GIC_ID_PRIVATE_TIMER BK_BOARD_GIC_ID_PRIVATE_TIMER
#define BK_GIC_ID_F2H_IRQ0 BK_BOARD_GIC_ID_FPGA_TICK /* FPGA tick timer IRQ (f2h_irq0[0]) */

#define INCLUDE_vTaskPrioritySet 0
#define INCLUDE_uxTaskPriorityGet 0
#define INCLUDE_vTaskDelete 1
#define INCLUDE_vTaskSuspend 1
#define INCLUDE_xTaskDelayUntil 1
#define INCLUDE_vTaskDelay 1
#define INCLUDE_xTaskGetCurrentTaskHandle 1
#define INCLUDE_xTaskGetSchedulerState 1

#define configASSERT(x)                        \
    do {                                       \
        if (!(x))                              \
            vAssertCalled(__FILE__, __LINE__); \
    } while (0)

#endif
