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
 * writes are dropped (the bank answers SLVERR there).
 *
 * The MMIO access layer: every bus access of hal_mmio.c goes through the one pair of
 * inline functions below.  On the board (the default) they are single volatile 32-bit
 * loads/stores, so the board's code is what it was without them.  A co-simulation build
 * (-DBK_MMIO_COSIM, fw/port/cosim, docs/cosim.md) compiles the same hal_mmio.c with
 * them routed to bk_cosim_bus_read/write: each access becomes one cycle-accurate
 * AXI4-Lite transaction on a Verilator model of the shipped core Verilog. */
#ifndef BEEARM_HAL_H
#define BEEARM_HAL_H

#include <stdint.h>

#include "beearm/gen/regmap.h"

uint32_t bk_hal_read(uint32_t offset);
void bk_hal_write(uint32_t offset, uint32_t value);

#ifdef BK_MMIO_COSIM
/* The bus of the co-simulated core (fw/port/cosim/cosim.cc): byte addresses as the CPU
 * issues them (BEEARM_REG_BASE + offset). */
uint32_t bk_cosim_bus_read(uintptr_t addr);
void bk_cosim_bus_write(uintptr_t addr, uint32_t value);

static inline uint32_t bk_mmio_read32(const volatile uint32_t *p)
{
    return bk_cosim_bus_read((uintptr_t)p);
}
static inline void bk_mmio_write32(volatile uint32_t *p, uint32_t v)
{
    bk_cosim_bus_write((uintptr_t)p, v);
}
#else
static inline uint32_t bk_mmio_read32(const volatile uint32_t *p)
{
    return *p;
}
static inline void bk_mmio_write32(volatile uint32_t *p, uint32_t v)
{
    *p = v;
}
#endif

#endif
