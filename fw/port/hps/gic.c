/* GIC set-up and per-interrupt configuration (see gic.h). */
#include "gic.h"

#define REG32(a) (*(volatile uint32_t *)(uintptr_t)(a))
#define REG8(a) (*(volatile uint8_t *)(uintptr_t)(a))

#define GICD_CTLR REG32(BK_GICD_BASE + 0x000u)
#define GICD_TYPER REG32(BK_GICD_BASE + 0x004u)
#define GICD_ISENABLER(n) REG32(BK_GICD_BASE + 0x100u + 4u * (n))
#define GICD_ICENABLER(n) REG32(BK_GICD_BASE + 0x180u + 4u * (n))
#define GICD_ICPENDR(n) REG32(BK_GICD_BASE + 0x280u + 4u * (n))
#define GICD_IPRIORITYR(id) REG8(BK_GICD_BASE + 0x400u + (id))
#define GICD_ITARGETSR(id) REG8(BK_GICD_BASE + 0x800u + (id))
#define GICD_ICFGR(n) REG32(BK_GICD_BASE + 0xC00u + 4u * (n))

#define GICC_CTLR REG32(BK_GICC_BASE + 0x00u)
#define GICC_PMR REG32(BK_GICC_BASE + 0x04u)
#define GICC_BPR REG32(BK_GICC_BASE + 0x08u)

static uint32_t prio_shift(void)
{
    uint32_t bits = 0;
    for (uint32_t n = BK_BOARD_GIC_PRIORITY_LEVELS; n > 1u; n >>= 1)
        bits++;
    return 8u - bits;
}

uint8_t bk_gic_priority_byte_for(uint32_t level)
{
    return (uint8_t)(level << prio_shift());
}

void bk_gic_init(void)
{
    GICD_CTLR = 0u;
    uint32_t lines = 32u * ((GICD_TYPER & 0x1Fu) + 1u);
    for (uint32_t n = 0; n < lines / 32u; n++) {
        GICD_ICENABLER(n) = 0xFFFFFFFFu;
        GICD_ICPENDR(n) = 0xFFFFFFFFu;
    }
    GICC_PMR = 0xFFu;
    GICC_BPR = 0u;
    GICD_CTLR = 1u;
    GICC_CTLR = 1u;
}

void bk_gic_configure(uint32_t id, uint32_t level, int edge)
{
    bk_gic_disable(id);
    if (id >= 32u) { /* SGIs/PPIs have fixed targets and (on the A9) fixed configuration */
        uint32_t cfg = GICD_ICFGR(id / 16u) & ~(2u << (2u * (id % 16u)));
        GICD_ICFGR(id / 16u) = cfg | ((edge ? 2u : 0u) << (2u * (id % 16u)));
        GICD_ITARGETSR(id) = 0x01u; /* CPU0 runs the control task */
    }
    GICD_IPRIORITYR(id) = bk_gic_priority_byte_for(level);
    bk_gic_enable(id);
}

void bk_gic_enable(uint32_t id)
{
    GICD_ISENABLER(id / 32u) = 1u << (id % 32u);
}
void bk_gic_disable(uint32_t id)
{
    GICD_ICENABLER(id / 32u) = 1u << (id % 32u);
}
uint8_t bk_gic_priority_byte(uint32_t id)
{
    return GICD_IPRIORITYR(id);
}
