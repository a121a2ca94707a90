/* MMIO backend of the HAL: the FPGA register bank behind the HPS lightweight
 * HPS-to-FPGA bridge.  On bare metal / FreeRTOS the bank is at its physical address
 * BEEARM_REG_BASE (0xFF200000, MMU off or identity-mapped as Device memory).  Under
 * Linux on the HPS, a process maps /dev/mem at that address and hands the mapping to
 * bk_hal_mmio_map() before the first access.  Accesses are single 32-bit volatile
 * loads/stores: the bridge is 32 bits wide and the bank does not support byte lanes
 * for reads.  Every access goes through bk_mmio_read32/bk_mmio_write32 (hal.h): volatile
 * accesses here, AXI4-Lite transactions on the Verilated core in the co-simulation build
 * (the same source compiled with -DBK_MMIO_COSIM). */
#include <stddef.h>

#include "hal.h"

void bk_hal_mmio_map(volatile void *base);

static volatile uint32_t *bank = (volatile uint32_t *)(uintptr_t)BEEARM_REG_BASE;

void bk_hal_mmio_map(volatile void *base)
{
    if (base)
        bank = (volatile uint32_t *)base;
}

uint32_t bk_hal_read(uint32_t offset)
{
    if (offset >= BEEARM_REG_SPAN || (offset & 3u))
        return 0;
    return bk_mmio_read32(&bank[offset / 4u]);
}

void bk_hal_write(uint32_t offset, uint32_t value)
{
    if (offset >= BEEARM_REG_SPAN || (offset & 3u))
        return;
    bk_mmio_write32(&bank[offset / 4u], value);
}
