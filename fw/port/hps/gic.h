/* The Cortex-A9 MPCore's GIC (PL390-class, GICv1): distributor at PERIPHBASE + 0x1000,
 * CPU interface at PERIPHBASE + 0x100 (board.h).
 *
 * Priorities are *levels* 0 … BK_BOARD_GIC_PRIORITY_LEVELS − 1 (0 most urgent); the
 * priority byte written is level << (8 − implemented bits).  The CPU interface forwards
 * an interrupt only if its priority is strictly more urgent than the priority mask, so
 * the numerically lowest level (LEVELS − 1) can never be taken once the mask is 0xFF —
 * the lowest *usable* level is LEVELS − 2 (FreeRTOS: portLOWEST_USABLE_INTERRUPT_PRIORITY).
 * Nothing here relies on a boot loader: bk_gic_init() enables the distributor and CPU0's
 * interface itself. */
#ifndef BEEARM_HPS_GIC_H
#define BEEARM_HPS_GIC_H

#include <stdint.h>

#include "board.h"

#define BK_GICD_BASE (BK_BOARD_PERIPHBASE + 0x1000u)
#define BK_GICC_BASE (BK_BOARD_PERIPHBASE + 0x100u)

/* Distributor on, CPU interface on, mask fully open (0xFF), binary point 0 (no
 * sub-priorities: FreeRTOS's port requires it), every interrupt disabled. */
void bk_gic_init(void);
/* Route `id` to CPU0 at priority `level`, level-sensitive or edge, and enable it. */
void bk_gic_configure(uint32_t id, uint32_t level, int edge);
void bk_gic_enable(uint32_t id);
void bk_gic_disable(uint32_t id);
/* Priority byte of `id` as the distributor holds it (for the start-up check). */
uint8_t bk_gic_priority_byte(uint32_t id);
uint8_t bk_gic_priority_byte_for(uint32_t level);

#endif
