/* The Cortex-A9 MPCore global timer (PERIPHBASE + 0x200): a 64-bit up-counter at
 * PERIPHCLK (board.h: 231.25 MHz on the DE1-SoC, 100 MHz on the emulated board), shared
 * by both cores — the time base of every HPS image (bk_osal_now_ns on FreeRTOS and bare
 * metal) and the clock the control tick's execution time is measured with.  Started by
 * bk_cpu_init() (cpu.c) before main(), so a read is two device loads, no set-up check. */
#ifndef BEEARM_HPS_GTIMER_H
#define BEEARM_HPS_GTIMER_H

#include <stdint.h>

#include "board.h"
#include "gtimer_ns.h"

#define BK_GTIMER_COUNT_LO (*(volatile uint32_t *)(BK_BOARD_PERIPHBASE + 0x200u))
#define BK_GTIMER_COUNT_HI (*(volatile uint32_t *)(BK_BOARD_PERIPHBASE + 0x204u))
#define BK_GTIMER_CONTROL (*(volatile uint32_t *)(BK_BOARD_PERIPHBASE + 0x208u))

static inline uint64_t bk_gtimer_cycles(void)
{
    uint32_t hi, lo; /* running since bk_cpu_init (start-up), before any reader */
    do { /* the halves are not latched together: re-read until hi is stable */
        hi = BK_GTIMER_COUNT_HI;
        lo = BK_GTIMER_COUNT_LO;
    } while (hi != BK_GTIMER_COUNT_HI);
    return ((uint64_t)hi << 32) | lo;
}

/* ⌊cycles·10^9/PERIPHCLK⌋ exactly, for every 64-bit count, without a 64-bit division
 * (gtimer_ns.h: the ratio reduced to N/D = 160/37 on the DE1-SoC, 10/1 emulated, then a
 * long division by the small constant D in 32-bit steps). */
_Static_assert(BK_NS_DEN(BK_BOARD_PERIPHCLK_HZ) >= 1u && BK_NS_DEN(BK_BOARD_PERIPHCLK_HZ) <= 65536u,
               "gtimer_ns.h: PERIPHCLK/gcd(10^9, PERIPHCLK) must be at most 2^16");
_Static_assert((uint64_t)BK_NS_NUM(BK_BOARD_PERIPHCLK_HZ) * BK_NS_DEN(BK_BOARD_PERIPHCLK_HZ) <
                   (UINT64_C(1) << 32),
               "gtimer_ns.h: N*D must fit 32 bits");

static inline uint64_t bk_gtimer_ns(void)
{
    return BK_CYCLES_TO_NS(bk_gtimer_cycles(), BK_BOARD_PERIPHCLK_HZ);
}

#endif
