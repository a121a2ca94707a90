/* Cortex-A9 MMU, caches, SCU, L2 and the fault report (see cpu.h for the map and the
 * order).  Runs once from startup.S on CPU0, after .bss is zeroed, before main(). */
#include "cpu.h"

#include "board.h"
#include "gtimer.h"
#include "uart.h"

#define MMU_ENTRIES 4096u

/* The table must be 16 KiB aligned (TTBR0 with TTBCR.N = 0). */
static uint32_t tt[MMU_ENTRIES] __attribute__((aligned(16384)));
static int l2_on;

#define REG32(a) (*(volatile uint32_t *)(uintptr_t)(a))

/* SCU (PERIPHBASE + 0): control and invalidate-all registers. */
#define SCU_CTRL REG32(BK_BOARD_PERIPHBASE + 0x00u)
#define SCU_INV_ALL REG32(BK_BOARD_PERIPHBASE + 0x0Cu)

/* PL310 registers. */
#define L2_CTRL 0x100u
#define L2_AUX 0x104u
#define L2_TAG_LAT 0x108u
#define L2_DATA_LAT 0x10Cu
#define L2_INT_CLEAR 0x220u
#define L2_SYNC 0x730u
#define L2_INV_WAY 0x77Cu
/* Auxiliary control: instruction and data prefetch (bits 29, 28), shared-attribute
 * override (bit 22: shareable Normal memory stays cacheable in L2) — what the Linux
 * socfpga device tree asks for (prefetch-data, prefetch-instr, arm,shared-override). */
#define L2_AUX_SET ((1u << 29) | (1u << 28) | (1u << 22))

#define MMU_KIND_NORMAL BK_MMU_NORMAL
#define MMU_KIND_DEVICE BK_MMU_DEVICE

static inline void dsb(void)
{
    __asm__ volatile("dsb" ::: "memory");
}
static inline void isb(void)
{
    __asm__ volatile("isb" ::: "memory");
}

uint32_t bk_cpu_sctlr(void)
{
    uint32_t v;
    __asm__ volatile("mrc p15, 0, %0, c1, c0, 0" : "=r"(v));
    return v;
}

uint32_t bk_cpu_ttbr0(void)
{
    uint32_t v;
    __asm__ volatile("mrc p15, 0, %0, c2, c0, 0" : "=r"(v));
    return v;
}

int bk_cpu_l2_enabled(void)
{
    return l2_on;
}

static void build_table(void)
{
    for (uint32_t i = 0; i < MMU_ENTRIES; i++)
        tt[i] = 0; /* fault */
#define X(first, n, kind)                                                     \
    for (uint32_t mb = (first); mb < (uint32_t)(first) + (uint32_t)(n); mb++) \
        tt[mb] = (mb << 20) | MMU_KIND_##kind;
    BK_BOARD_MEMORY_MAP(X)
#undef X
}

/* Invalidate (no clean: nothing valid is in it — caches have been off since entry)
 * every L1 data-cache line by set/way. */
static void l1_dcache_invalidate_all(void)
{
    uint32_t ccsidr;
    __asm__ volatile("mcr p15, 2, %0, c0, c0, 0" ::"r"(0u)); /* CSSELR: L1 data */
    isb();
    __asm__ volatile("mrc p15, 1, %0, c0, c0, 0" : "=r"(ccsidr));
    uint32_t line_shift = (ccsidr & 7u) + 4u;
    uint32_t ways = ((ccsidr >> 3) & 0x3FFu) + 1u;
    uint32_t sets = ((ccsidr >> 13) & 0x7FFFu) + 1u;
    uint32_t way_shift = (uint32_t)__builtin_clz((ways - 1u) | 1u);
    if (ways == 1u)
        way_shift = 0u;
    for (uint32_t w = 0; w < ways; w++)
        for (uint32_t s = 0; s < sets; s++) {
            uint32_t sw = (w << way_shift) | (s << line_shift);
            __asm__ volatile("mcr p15, 0, %0, c7, c6, 2" ::"r"(sw)); /* DCISW */
        }
    dsb();
}

static void l2_enable(void)
{
#if BK_BOARD_L2C_BASE
    const uint32_t b = BK_BOARD_L2C_BASE; /* off here: startup.S turned a boot loader's off */
    REG32(b + L2_TAG_LAT) = BK_BOARD_L2C_TAG_LATENCY;
    REG32(b + L2_DATA_LAT) = BK_BOARD_L2C_DATA_LATENCY;
    REG32(b + L2_AUX) = REG32(b + L2_AUX) | L2_AUX_SET;
    REG32(b + L2_INV_WAY) = 0xFFu; /* all 8 ways */
    while (REG32(b + L2_INV_WAY) & 0xFFu) {
    }
    REG32(b + L2_SYNC) = 0u;
    REG32(b + L2_INT_CLEAR) = 0x1FFu;
    REG32(b + L2_CTRL) = 1u;
    dsb();
    l2_on = 1;
#endif
}

void bk_cpu_init(void)
{
    build_table();
    dsb();
    __asm__ volatile("mcr p15, 0, %0, c8, c7, 0" ::"r"(0u)); /* TLBIALL */
    __asm__ volatile("mcr p15, 0, %0, c7, c5, 0" ::"r"(0u)); /* ICIALLU */
    __asm__ volatile("mcr p15, 0, %0, c7, c5, 6" ::"r"(0u)); /* BPIALL */
    l1_dcache_invalidate_all();
    dsb();
    isb();

    /* TTBR0: the table, table walks inner and outer write-back write-allocate
     * (IRGN = 01: bit 6; RGN = 01: bits 4:3), shareable (bit 1). */
    uint32_t ttbr0 = (uint32_t)(uintptr_t)tt | (1u << 6) | (1u << 3) | (1u << 1);
    __asm__ volatile("mcr p15, 0, %0, c2, c0, 2" ::"r"(0u)); /* TTBCR: N = 0 */
    __asm__ volatile("mcr p15, 0, %0, c2, c0, 0" ::"r"(ttbr0));
    __asm__ volatile("mcr p15, 0, %0, c3, c0, 0" ::"r"(1u)); /* DACR: domain 0 client */
    isb();

    /* ACTLR: SMP (bit 6: take part in coherency, so shareable Normal memory is cached
     * in L1) and FW (bit 0: cache/TLB maintenance broadcast). */
    uint32_t actlr;
    __asm__ volatile("mrc p15, 0, %0, c1, c0, 1" : "=r"(actlr));
    actlr |= (1u << 6) | (1u << 0);
    __asm__ volatile("mcr p15, 0, %0, c1, c0, 1" ::"r"(actlr));
    isb();

    SCU_INV_ALL = 0x0000000Fu; /* CPU0's four ways of the SCU tag RAMs */
    SCU_CTRL = SCU_CTRL | 1u;
    dsb();

    uint32_t sctlr = bk_cpu_sctlr();
    sctlr |= BK_SCTLR_M | BK_SCTLR_C | BK_SCTLR_Z | BK_SCTLR_I;
    dsb();
    __asm__ volatile("mcr p15, 0, %0, c1, c0, 0" ::"r"(sctlr) : "memory");
    isb();

    l2_enable();
    BK_GTIMER_CONTROL = 1u; /* the time base runs from boot (prescaler 0) */
}

uint32_t bk_cpu_peek32(uint32_t addr)
{
    return REG32(addr);
}

/* ---- fault report -------------------------------------------------------------- */

static void put(const char *s)
{
    while (*s)
        bk_uart_putc_raw((uint8_t)*s++);
}

static void put_hex(uint32_t v)
{
    char b[11] = "0x";
    for (int i = 0; i < 8; i++)
        b[2 + i] = "0123456789abcdef"[(v >> (28 - 4 * i)) & 0xFu];
    b[10] = 0;
    put(b);
}

/* DFSR/IFSR status (FS[4] | FS[3:0], short-descriptor format, ARMv7 ARM B3.13.3). */
static const char *fault_status(uint32_t fsr)
{
    switch (((fsr >> 6) & 0x10u) | (fsr & 0xFu)) {
        case 0x01: return "alignment fault";
        case 0x05: return "translation fault, section: unmapped address";
        case 0x07: return "translation fault, page";
        case 0x09: return "domain fault, section";
        case 0x0D: return "permission fault, section";
        case 0x08: return "synchronous external abort: nothing answered at that address";
        case 0x16: return "asynchronous external abort";
        case 0x02: return "debug event";
        default: return "other";
    }
}

static void put_dec(int32_t v)
{
    char b[12];
    int n = 0;
    uint32_t u = v < 0 ? 0u - (uint32_t)v : (uint32_t)v;
    do {
        b[n++] = (char)('0' + u % 10u);
        u /= 10u;
    } while (u);
    if (v < 0)
        bk_uart_putc_raw('-');
    while (n)
        bk_uart_putc_raw((uint8_t)b[--n]);
}

void bk_cpu_report_inert(int32_t code)
{
    const char *why = "bad compiled-in table or period";
    if (code == -11)
        why = "no beearm register bank at the FPGA bridge (ID mismatch: no or another bitstream)";
    else if (code == -12)
        why = "register-map major version differs from the firmware's";
    else if (code == -13)
        why = "the bitstream has fewer channels than joints, or no tick/watchdog";
    bk_uart_putc_raw(0);
    put("beearm INERT init=");
    put_dec(code);
    put(" (");
    put(why);
    put(") -- drives stay off\r\n");
    bk_uart_putc_raw(0);
}

void bk_cpu_fault(uint32_t kind, uint32_t pc)
{
    uint32_t fsr = 0, far = 0;
    const char *what = "?";
    switch (kind) {
        case BK_FAULT_UNDEF: what = "UNDEFINED_INSTRUCTION"; break;
        case BK_FAULT_PABORT:
            what = "PREFETCH_ABORT";
            __asm__ volatile("mrc p15, 0, %0, c5, c0, 1" : "=r"(fsr)); /* IFSR */
            __asm__ volatile("mrc p15, 0, %0, c6, c0, 2" : "=r"(far)); /* IFAR */
            break;
        case BK_FAULT_DABORT:
            what = "DATA_ABORT";
            __asm__ volatile("mrc p15, 0, %0, c5, c0, 0" : "=r"(fsr)); /* DFSR */
            __asm__ volatile("mrc p15, 0, %0, c6, c0, 0" : "=r"(far)); /* DFAR */
            break;
        case BK_FAULT_SWI: what = "SVC_WITHOUT_KERNEL"; break;
        default: what = "UNEXPECTED_IRQ_OR_FIQ"; break;
    }
    bk_uart_putc_raw(0);
    put("beearm FAULT ");
    put(what);
    put(" pc=");
    put_hex(pc);
    put(" fsr=");
    put_hex(fsr);
    put(" far=");
    put_hex(far);
    if (kind == BK_FAULT_DABORT || kind == BK_FAULT_PABORT) {
        put(" (");
        put(fault_status(fsr));
        put(")");
    }
    put(" -- core parked, drives off by the FPGA watchdog\r\n");
    bk_uart_putc_raw(0);
}
