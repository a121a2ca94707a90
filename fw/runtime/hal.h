/* HAL: 32-bit access to the FPGA register bank (beearm/gen/regmap.h offsets).
 *
 * Two backends, chosen at link time; the code above them cannot tell which it runs on:
 *   hal_mmio.c  the real bank behind the HPS lightweight bridge (0xFF200000): volatile
 *               loads/stores (bare metal / FreeRTOS), or a /dev/mem mapping (Linux on
 *               the HPS) set with bk_hal_mmio_map();
 *   hal_sil.c   software-in-the-loop: a register model of the gateware's documented
 *               behaviour (docs/regmap.md) whose encoder snapshot and tick come from the
 *               plant link (HIL sense) and whose PWM state goes back out on it (HIL
 *               actuate).  See hal_sil.h for the plant side.
 * Offsets are byte offsets, 4-byte aligned, below BEEARM_REG_SPAN; others read 0 and
 * writes are dropped (the bank answers SLVERR there). */
#ifndef BEEARM_HAL_H
#define BEEARM_HAL_H

#include <stdint.h>

#include "beearm/gen/regmap.h"

uint32_t bk_hal_read(uint32_t offset);
void bk_hal_write(uint32_t offset, uint32_t value);

#endif
