/* Platform parameters of the HPS images (runtime.h bk_port_param; host/beearm/wire/params.py):
 * the CPU's own view of itself, so a bench user can check with one get_param that the
 * MMU and caches are on, read the time base, and peek at a physical address. */
#include "beearm/gen/fw_params.h"
#include "cpu.h"
#include "gtimer.h"
#include "runtime.h"

/* FreeRTOS's tick count; the kernel-less image has none (main_freertos.c overrides). */
__attribute__((weak)) uint32_t bk_port_os_ticks(void);
__attribute__((weak)) uint32_t bk_port_os_ticks(void)
{
    return 0;
}

/* The global timer at the moment OS_TICKS was last read (TIMER_AT_OS_TICKS). */
static uint32_t timer_at_os_ticks;

int bk_port_param(uint32_t id, const int32_t *params_rw, int32_t *v)
{
    switch (id) {
        case BK_PARAM_OS_TICKS:
            *v = (int32_t)bk_port_os_ticks();
            timer_at_os_ticks = (uint32_t)bk_gtimer_cycles();
            return 1;
        case BK_PARAM_TIMER_AT_OS_TICKS: *v = (int32_t)timer_at_os_ticks; return 1;
        case BK_PARAM_TIMER_CYCLES: *v = (int32_t)(uint32_t)bk_gtimer_cycles(); return 1;
        case BK_PARAM_TIMER_HZ: *v = (int32_t)BK_BOARD_PERIPHCLK_HZ; return 1;
        case BK_PARAM_CPU_SCTLR: *v = (int32_t)bk_cpu_sctlr(); return 1;
        case BK_PARAM_CPU_TTBR0: *v = (int32_t)bk_cpu_ttbr0(); return 1;
        case BK_PARAM_CPU_L2: *v = bk_cpu_l2_enabled(); return 1;
        case BK_PARAM_PEEK_DATA:
            *v = (int32_t)bk_cpu_peek32((uint32_t)params_rw[BK_PARAM_PEEK_ADDR]);
            return 1;
        default: return 0;
    }
}
