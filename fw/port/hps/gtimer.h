/* The Cortex-A9 MPCore global timer (PERIPHBASE + 0x200): a 64-bit up-counter at
 * PERIPHCLK (board.h: 231.25 MHz on the DE1-SoC, 100 MHz on the emulated board), shared
 * by both cores — the time base of every HPS image (bk_osal_now_ns on FreeRTOS and bare
 * metal) and the clock the control tick's execution time is measured with.  Started by
 * bk_cpu_init() (cpu.c) before main(), so a read is two device loads, no set-up check. */
#ifndef BEEARM_HPS_GTIMER_H
#define BEEARM_HPS_GTIMER_H

#include <stdint.h>

#include "board.h"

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

/* Exact for any PERIPHCLK (231.25 MHz is not a whole number of MHz): the remainder's
 * product stays below 2^58. */
static inline uint64_t bk_gtimer_ns(void)
{
    const uint64_t f = BK_BOARD_PERIPHCLK_HZ;
    uint64_t c = bk_gtimer_cycles();
    return c / f * 1000000000u + (c % f) * 1000000000u / f;
}

#endif
