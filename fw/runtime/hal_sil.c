/* SIL backend of the HAL: a register model of the FPGA bank (see hal_sil.h for what is
 * modelled and why time is the plant's).  One instance per process; the control task
 * and the plant link both run under the runtime's lock, so no locking here. */
#include <string.h>

#include "hal.h"
#include "hal_sil.h"
#include "beearm/gen/arm_config.h"
#include "beearm/gen/protocol_ids.h"

#define NREGS (BEEARM_REG_SPAN / 4u)
#define R(off) regs[(off) / 4u]

static uint32_t regs[NREGS];
static uint32_t active_duty[BK_SIL_CHANNELS], active_period[BK_SIL_CHANNELS];
static uint64_t now_cycles, last_pet_cycles;
/* Index model: one index per motor revolution at the counts ≡ 0 mod motor_counts (as
 * the co-simulated encoders, docs/cosim.md), inferred from the plant's counts between
 * two senses (monotone motion within a tick); CLEAR keeps a count offset. */
static const int32_t motor_counts[BK_SIL_CHANNELS] = BK_ARM_MOTOR_COUNTS_INIT;
static int32_t prev_count[BK_SIL_CHANNELS], count_off[BK_SIL_CHANNELS];
static uint8_t have_prev;

void bk_hal_sil_reset(void)
{
    memset(regs, 0, sizeof regs);
    R(BEEARM_ID_OFFSET) = BEEARM_ID_RESET;
    R(BEEARM_VERSION_OFFSET) = BEEARM_VERSION_RESET;
    R(BEEARM_CAPABILITY_OFFSET) = BEEARM_CAPABILITY_RESET;
    R(BEEARM_CLK_HZ_OFFSET) = BEEARM_CLK_HZ_RESET;
    R(BEEARM_TICK_PERIOD_OFFSET) = BEEARM_TICK_PERIOD_RESET;
    R(BEEARM_WDOG_TIMEOUT_OFFSET) = BEEARM_WDOG_TIMEOUT_RESET;
    for (unsigned ch = 0; ch < BK_SIL_CHANNELS; ch++) {
        R(BEEARM_PWM_PERIOD(ch)) = BEEARM_PWM_PERIOD_RESET;
        R(BEEARM_QEP_EDGE_PERIOD(ch)) = BEEARM_QEP_EDGE_PERIOD_RESET;
        active_duty[ch] = 0;
        active_period[ch] = BEEARM_PWM_PERIOD_RESET;
    }
    now_cycles = last_pet_cycles = 0;
    memset(prev_count, 0, sizeof prev_count);
    memset(count_off, 0, sizeof count_off);
    have_prev = 0;
}

static int64_t floor_div(int64_t a, int64_t n)
{
    return a >= 0 ? a / n : -((-a + n - 1) / n);
}

/* The indexes entered moving from count p to c (plant counts): act per INDEX_CTRL. */
static void index_events(unsigned ch, int32_t p, int32_t c)
{
    if (p == c)
        return;
    int64_t m = motor_counts[ch];
    int up = c > p;
    /* first multiple of m entered: up, in (p, c]; down, in [c, p) */
    int64_t first = up ? (floor_div(p, m) + 1) * m : (floor_div((int64_t)p - 1, m)) * m;
    if (up ? first > c : first < c)
        return;
    int64_t step = up ? m : -m;
    R(BEEARM_QEP_STATUS(ch)) |= BEEARM_QEP_STATUS_INDEX_MASK;
    for (int64_t x = first; up ? x <= c : x >= c; x += step) {
        uint32_t ctl = R(BEEARM_QEP_INDEX_CTRL(ch));
        uint32_t acts = ctl & (BEEARM_QEP_INDEX_CTRL_LATCH_MASK | BEEARM_QEP_INDEX_CTRL_CLEAR_MASK);
        if (!acts)
            break;
        /* latched: the count before the edge into the index state */
        if (ctl & BEEARM_QEP_INDEX_CTRL_LATCH_MASK) {
            R(BEEARM_QEP_INDEX_COUNT(ch)) = (uint32_t)((int32_t)(x - step / m) + count_off[ch]);
            /* and the crossing's direction (STATUS.INDEX_DIR, 1 = down) */
            if (up)
                R(BEEARM_QEP_STATUS(ch)) &= ~BEEARM_QEP_STATUS_INDEX_DIR_MASK;
            else
                R(BEEARM_QEP_STATUS(ch)) |= BEEARM_QEP_STATUS_INDEX_DIR_MASK;
        }
        if (ctl & BEEARM_QEP_INDEX_CTRL_CLEAR_MASK)
            count_off[ch] = (int32_t)-x;
        if (ctl & BEEARM_QEP_INDEX_CTRL_ONESHOT_MASK) {
            R(BEEARM_QEP_INDEX_CTRL(ch)) = 0;
            break;
        }
        if ((up ? c - x : x - c) > 4 * m)
            break; /* a runaway count: the last few do not matter */
    }
}

/* STATUS.DIR / SAME_DIR from two successive senses (monotone motion within a tick): a
 * move of 2 counts or more ends with two edges the same way; a single count keeps
 * SAME_DIR only if it goes the way the last edge went; no move leaves both (the RTL's
 * flags change on counted edges only).  The stuck-phase detector (supervisor.h) reads
 * SAME_DIR, so SIL runs see it as the RTL would for the plant's motion. */
static void dir_flags(unsigned ch, int32_t p, int32_t c)
{
    if (p == c)
        return;
    uint32_t st = R(BEEARM_QEP_STATUS(ch));
    uint32_t down = c < p ? BEEARM_QEP_STATUS_DIR_MASK : 0u;
    int64_t d = (int64_t)c - p;
    int same = d >= 2 || d <= -2 || (st & BEEARM_QEP_STATUS_DIR_MASK) == down;
    st &= ~(BEEARM_QEP_STATUS_DIR_MASK | BEEARM_QEP_STATUS_SAME_DIR_MASK);
    R(BEEARM_QEP_STATUS(ch)) = st | down | (same ? BEEARM_QEP_STATUS_SAME_DIR_MASK : 0u);
}

static int armed(void)
{
    return (R(BEEARM_CONTROL_OFFSET) & BEEARM_CONTROL_ARM_MASK) &&
           !(R(BEEARM_WDOG_STATUS_OFFSET) & BEEARM_WDOG_STATUS_BITTEN_MASK);
}

static void watchdog_advance(void)
{
    if (!(R(BEEARM_CONTROL_OFFSET) & BEEARM_CONTROL_ARM_MASK))
        return;
    if (now_cycles - last_pet_cycles > R(BEEARM_WDOG_TIMEOUT_OFFSET)) {
        R(BEEARM_WDOG_STATUS_OFFSET) |= BEEARM_WDOG_STATUS_BITTEN_MASK;
        R(BEEARM_CONTROL_OFFSET) &= ~BEEARM_CONTROL_ARM_MASK;
    }
}

uint32_t bk_hal_read(uint32_t off)
{
    if (off >= BEEARM_REG_SPAN || (off & 3u))
        return 0;
    switch (off) {
        case BEEARM_STATUS_OFFSET:
            return (armed() ? BEEARM_STATUS_ARMED_MASK : 0u) |
                   ((R(BEEARM_TICK_STATUS_OFFSET) & BEEARM_TICK_STATUS_PENDING_MASK)
                        ? BEEARM_STATUS_TICK_PENDING_MASK
                        : 0u) |
                   ((R(BEEARM_WDOG_STATUS_OFFSET) & BEEARM_WDOG_STATUS_BITTEN_MASK)
                        ? BEEARM_STATUS_BITTEN_MASK
                        : 0u);
        case BEEARM_TIMEBASE_OFFSET: return (uint32_t)now_cycles;
        case BEEARM_WDOG_COUNT_OFFSET:
            return armed() ? (uint32_t)(now_cycles - last_pet_cycles) : 0u;
        case BEEARM_WDOG_STATUS_OFFSET:
            /* RUNNING (RO): the watchdog counts while armed, as the RTL's; found missing by
         * the co-simulation's differential test (docs/cosim.md) */
            return R(off) | (armed() ? BEEARM_WDOG_STATUS_RUNNING_MASK : 0u);
        case BEEARM_WDOG_PET_OFFSET: return 0; /* write-only */
        default: return R(off);
    }
}

void bk_hal_write(uint32_t off, uint32_t v)
{
    if (off >= BEEARM_REG_SPAN || (off & 3u))
        return;
    switch (off) {
        case BEEARM_ID_OFFSET:
        case BEEARM_VERSION_OFFSET:
        case BEEARM_CAPABILITY_OFFSET:
        case BEEARM_CLK_HZ_OFFSET:
        case BEEARM_STATUS_OFFSET:
        case BEEARM_TIMEBASE_OFFSET:
        case BEEARM_TICK_COUNT_OFFSET:
        case BEEARM_SNAP_TIMEBASE_OFFSET:
        case BEEARM_SNAP_SEQ_OFFSET:
        case BEEARM_WDOG_COUNT_OFFSET: return; /* RO */
        case BEEARM_CONTROL_OFFSET:
            if ((v & BEEARM_CONTROL_ARM_MASK) &&
                (R(BEEARM_WDOG_STATUS_OFFSET) & BEEARM_WDOG_STATUS_BITTEN_MASK))
                v &= ~BEEARM_CONTROL_ARM_MASK; /* refused while bitten */
            if ((v & BEEARM_CONTROL_ARM_MASK) && !(R(off) & BEEARM_CONTROL_ARM_MASK))
                last_pet_cycles = now_cycles; /* arming starts the watchdog */
            R(off) = v & BEEARM_CONTROL_ARM_MASK;
            return;
        case BEEARM_TICK_STATUS_OFFSET:
        case BEEARM_WDOG_STATUS_OFFSET:
            R(off) &= ~v; /* W1C */
            return;
        case BEEARM_WDOG_PET_OFFSET:
            if (v == BEEARM_WDOG_PET_MAGIC)
                last_pet_cycles = now_cycles;
            else
                R(BEEARM_WDOG_STATUS_OFFSET) |= BEEARM_WDOG_STATUS_BAD_PET_MASK;
            return;
        default: break;
    }
    if (off >= BEEARM_QEP_BASE && off < BEEARM_QEP_BASE + BK_SIL_CHANNELS * BEEARM_QEP_STRIDE) {
        uint32_t reg = (off - BEEARM_QEP_BASE) % BEEARM_QEP_STRIDE;
        if (reg == BEEARM_QEP_STATUS(0) - BEEARM_QEP_BASE)
            R(off) &= ~(v & (BEEARM_QEP_STATUS_QERR_MASK | BEEARM_QEP_STATUS_INDEX_MASK));
        /* stored like the bank's fields: undefined bits read back 0; the index acts at the
         * next sense that crosses one (index_events) */
        else if (reg == BEEARM_QEP_INDEX_CTRL(0) - BEEARM_QEP_BASE)
            R(off) = v & (BEEARM_QEP_INDEX_CTRL_LATCH_MASK | BEEARM_QEP_INDEX_CTRL_CLEAR_MASK |
                          BEEARM_QEP_INDEX_CTRL_ONESHOT_MASK);
        else if (reg == BEEARM_QEP_FILTER(0) - BEEARM_QEP_BASE)
            R(off) = v & (BEEARM_QEP_FILTER_DIV_MASK | BEEARM_QEP_FILTER_LEN_MASK);
        /* counts come from the plant: LOAD and the RO registers are not writable here */
        return;
    }
    /* PWM registers and the rest: stored.  New duties/periods take effect at the next
     * actuation unless held: the plant steps whole ticks, far longer than one 50 µs PWM
     * period, so a period boundary always lies in between. */
    R(off) = v;
}

int bk_hal_sil_sense(uint32_t tick, uint64_t sim_time_ns, const int32_t counts[BK_SIL_CHANNELS],
                     uint8_t qerr_mask, uint8_t flags)
{
    /* 50 MHz cycles of plant time: ns * 50e6 / 1e9 = ns / 20. */
    uint64_t t = sim_time_ns / (1000000000u / (uint64_t)BEEARM_CLK_HZ);
    /* A new plant session (SENSE_FLAG_RESTARTED: the plant's clock restarted, e.g. for a
     * controller that outlives its runs, like a board in HIL mode): the watchdog's
     * interval restarts in the new timebase.  Plant time going backwards WITHOUT the
     * flag is not a session the plant announced: the interval then reads as overdue and
     * an armed watchdog bites (drives off).  The FPGA's own timebase never goes back, so
     * the gateware has no such case. */
    if (flags & BK_SENSE_FLAG_RESTARTED)
        last_pet_cycles = t;
    now_cycles = t;
    watchdog_advance();
    if (!(R(BEEARM_TICK_CONTROL_OFFSET) & BEEARM_TICK_CONTROL_ENABLE_MASK))
        return 0;
    if (flags & BK_SENSE_FLAG_RESTARTED)
        have_prev = 0;
    for (unsigned ch = 0; ch < BK_SIL_CHANNELS; ch++) {
        if (have_prev) {
            index_events(ch, prev_count[ch], counts[ch]);
            dir_flags(ch, prev_count[ch], counts[ch]);
        }
        prev_count[ch] = counts[ch];
        R(BEEARM_QEP_COUNT(ch)) = (uint32_t)(counts[ch] + count_off[ch]);
        R(BEEARM_QEP_SNAP_COUNT(ch)) = (uint32_t)(counts[ch] + count_off[ch]);
        if (qerr_mask & (1u << ch))
            R(BEEARM_QEP_STATUS(ch)) |= BEEARM_QEP_STATUS_QERR_MASK;
    }
    if (R(BEEARM_TICK_STATUS_OFFSET) & BEEARM_TICK_STATUS_PENDING_MASK)
        R(BEEARM_TICK_STATUS_OFFSET) |= BEEARM_TICK_STATUS_OVERRUN_MASK;
    R(BEEARM_TICK_STATUS_OFFSET) |= BEEARM_TICK_STATUS_PENDING_MASK;
    R(BEEARM_TICK_COUNT_OFFSET) = tick;
    R(BEEARM_SNAP_SEQ_OFFSET) = tick;
    R(BEEARM_SNAP_TIMEBASE_OFFSET) = (uint32_t)now_cycles;
    have_prev = 1;
    return 1;
}

void bk_hal_sil_actuation(int16_t duty_q15[BK_SIL_CHANNELS], uint8_t *enable_mask)
{
    uint32_t hold = R(BEEARM_PWM_HOLD_OFFSET);
    uint8_t en = 0;
    for (unsigned ch = 0; ch < BK_SIL_CHANNELS; ch++) {
        if (!(hold & (1u << ch))) {
            active_duty[ch] = R(BEEARM_PWM_DUTY(ch));
            active_period[ch] = R(BEEARM_PWM_PERIOD(ch)) & BEEARM_PWM_PERIOD_VALUE_MASK;
        }
        /* DUTY is a 17-bit two's-complement field: sign-extend it. */
        int32_t d = (int32_t)((active_duty[ch] & BEEARM_PWM_DUTY_VALUE_MASK) ^ 0x10000u) - 0x10000;
        int32_t p = (int32_t)active_period[ch];
        int on = armed() && (R(BEEARM_PWM_CONFIG(ch)) & BEEARM_PWM_CONFIG_ENABLE_MASK) && p >= 2;
        int64_t q15 = on ? ((int64_t)d * 32767) / p : 0;
        if (q15 > 32767)
            q15 = 32767;
        if (q15 < -32767)
            q15 = -32767;
        duty_q15[ch] = (int16_t)q15;
        if (on)
            en = (uint8_t)(en | (1u << ch));
    }
    *enable_mask = en;
}
