/* Cortex-A9 set-up shared by every HPS image: MMU (flat map), caches, branch prediction,
 * SCU, L2 (PL310), and the fault report.  Board addresses come from board.h.
 *
 * The translation table (short-descriptor, 4096 × 1 MiB sections, 16 KiB, identity map)
 * is built in .bss from BK_BOARD_MEMORY_MAP:
 *   NORMAL  TEX=001 C=1 B=1 (outer and inner write-back, write-allocate), S=1, AP=11
 *           (full access), executable — DDR;
 *   DEVICE  TEX=000 C=0 B=1 (shareable Device), AP=11, XN=1 — the FPGA bridge, the
 *           HPS peripherals, the MPCore private region: never cached, never executed;
 *   other   descriptor 0 (translation fault): a stray pointer aborts.
 * Domain 0 is a client domain (permissions checked).  Enable order, per the Cortex-A9
 * TRM and the PL310 TRM: invalidate TLBs, I-cache, branch predictor and the L1 D-cache
 * (by set/way) → TTBR0/TTBCR/DACR → ACTLR.SMP|FW → SCU invalidate + enable → SCTLR
 * M, C, I, Z → PL310: latencies, auxiliary control, invalidate all ways, enable. */
#ifndef BEEARM_HPS_CPU_H
#define BEEARM_HPS_CPU_H

#include <stdint.h>

/* Section descriptor bits. */
#define BK_MMU_SECTION 0x2u
#define BK_MMU_B (1u << 2)
#define BK_MMU_C (1u << 3)
#define BK_MMU_XN (1u << 4)
#define BK_MMU_AP_FULL (3u << 10)
#define BK_MMU_TEX1 (1u << 12)
#define BK_MMU_S (1u << 16)
#define BK_MMU_NORMAL \
    (BK_MMU_SECTION | BK_MMU_TEX1 | BK_MMU_C | BK_MMU_B | BK_MMU_S | BK_MMU_AP_FULL)
#define BK_MMU_DEVICE (BK_MMU_SECTION | BK_MMU_B | BK_MMU_XN | BK_MMU_AP_FULL)

/* SCTLR bits the set-up turns on. */
#define BK_SCTLR_M (1u << 0)
#define BK_SCTLR_C (1u << 2)
#define BK_SCTLR_Z (1u << 11)
#define BK_SCTLR_I (1u << 12)

void bk_cpu_init(void);
uint32_t bk_cpu_sctlr(void);
uint32_t bk_cpu_ttbr0(void);
/* 1 once the PL310 is enabled (0 on a board without one). */
int bk_cpu_l2_enabled(void);

/* Fault kinds passed by startup.S. */
enum {
    BK_FAULT_UNDEF = 1,
    BK_FAULT_PABORT = 2,
    BK_FAULT_DABORT = 3,
    BK_FAULT_SWI = 4,
    BK_FAULT_IRQ = 5
};
/* Report on the UART (polled, bypassing the TX ring) and return to the caller, which
 * parks.  The report is one text line between 0x00 delimiters, so a host-side frame
 * decoder resynchronises after it (docs/runtime.md, "Fault report"):
 *   \0beearm FAULT <kind> pc=0x… fsr=0x… far=0x… (<status>)\r\n\0 */
void bk_cpu_fault(uint32_t kind, uint32_t pc);

/* The image could not start its runtime (bk_rt_init's code): one report line in the same
 * framing, then the caller stays inert with the drives off:
 *   \0beearm INERT init=<code> (<why>) -- drives stay off\r\n\0 */
void bk_cpu_report_inert(int32_t code);

/* A 32-bit load from a physical address through the MMU (the PEEK diagnostic); an
 * unmapped address aborts with the fault report. */
uint32_t bk_cpu_peek32(uint32_t addr);

#endif
