/* The SIL HAL's index model (hal_sil.c, homing): index events inferred from successive
 * senses' counts, acting per INDEX_CTRL as the RTL's QEP does (docs/gateware.md "Index",
 * docs/cosim.md "Homing").  LATCH+ONESHOT is also checked against the RTL itself by the
 * co-simulation's differential test; this covers the cases the firmware does not make:
 * downward crossings, several indexes in one tick, CLEAR, ONESHOT alone, restarts. */
#include <stdint.h>
#include <string.h>

#include "beearm/gen/arm_config.h"
#include "beearm/gen/protocol_ids.h"
#include "check.h"
#include "hal.h"
#include "hal_sil.h"

static const int32_t M[BK_SIL_CHANNELS] = BK_ARM_MOTOR_COUNTS_INIT;
static uint32_t tick;

static void sense(int32_t c0, uint8_t flags)
{
    int32_t c[BK_SIL_CHANNELS] = {c0, 0, 0, 0, 0, 0};
    tick++;
    bk_hal_sil_sense(tick, (uint64_t)tick * 1000000u, c, 0, flags);
}

static void start(int32_t c0, uint32_t ctl)
{
    bk_hal_sil_reset();
    tick = 0;
    bk_hal_write(BEEARM_TICK_CONTROL_OFFSET, BEEARM_TICK_CONTROL_ENABLE_MASK);
    sense(c0, BK_SENSE_FLAG_RESTARTED);
    bk_hal_write(BEEARM_QEP_STATUS(0), BEEARM_QEP_STATUS_INDEX_MASK);
    bk_hal_write(BEEARM_QEP_INDEX_CTRL(0), ctl);
}

static int32_t rd(uint32_t off)
{
    return (int32_t)bk_hal_read(off);
}

int main(void)
{
    const uint32_t L = BEEARM_QEP_INDEX_CTRL_LATCH_MASK, C = BEEARM_QEP_INDEX_CTRL_CLEAR_MASK,
                   O = BEEARM_QEP_INDEX_CTRL_ONESHOT_MASK;
    int32_t m = M[0];
    CHECK(m > 4);

    /* up across m: latched the count before the edge into the index state, one-shot done */
    start(m - 10, L | O);
    CHECK_EQ_INT(rd(BEEARM_QEP_STATUS(0)) & BEEARM_QEP_STATUS_INDEX_MASK, 0);
    sense(m + 5, 0);
    CHECK_EQ_INT(rd(BEEARM_QEP_INDEX_COUNT(0)), m - 1);
    CHECK_EQ_INT(rd(BEEARM_QEP_INDEX_CTRL(0)), 0);
    CHECK(rd(BEEARM_QEP_STATUS(0)) & BEEARM_QEP_STATUS_INDEX_MASK);
    CHECK_EQ_INT(rd(BEEARM_QEP_SNAP_COUNT(0)), m + 5);
    CHECK_EQ_INT(rd(BEEARM_QEP_STATUS(0)) & BEEARM_QEP_STATUS_INDEX_DIR_MASK, 0); /* up */
    sense(2 * m + 5, 0); /* one-shot: the next index does not act */
    CHECK_EQ_INT(rd(BEEARM_QEP_INDEX_COUNT(0)), m - 1);

    /* down across m: the count before was m + 1 */
    start(m + 10, L);
    sense(m - 5, 0);
    CHECK_EQ_INT(rd(BEEARM_QEP_INDEX_COUNT(0)), m + 1);
    CHECK(rd(BEEARM_QEP_STATUS(0)) & BEEARM_QEP_STATUS_INDEX_DIR_MASK); /* down, as the RTL's */
    CHECK_EQ_INT(rd(BEEARM_QEP_INDEX_COUNT(0)) - 1, m); /* homing.c's rule */
    CHECK_EQ_INT(rd(BEEARM_QEP_INDEX_CTRL(0)), L); /* no ONESHOT: stays armed */
    sense(m + 5, 0); /* back up across it: up again, latched m - 1 */
    CHECK_EQ_INT(rd(BEEARM_QEP_INDEX_COUNT(0)), m - 1);
    CHECK_EQ_INT(rd(BEEARM_QEP_STATUS(0)) & BEEARM_QEP_STATUS_INDEX_DIR_MASK, 0);

    /* DIR / SAME_DIR from successive counts (the stuck-phase detector reads SAME_DIR) */
    const uint32_t D = BEEARM_QEP_STATUS_DIR_MASK, S = BEEARM_QEP_STATUS_SAME_DIR_MASK;
    start(100, 0);
    sense(105, 0); /* several counts up: the last two edges went up */
    CHECK_EQ_INT(rd(BEEARM_QEP_STATUS(0)) & (D | S), S);
    sense(104, 0); /* one down: reversed */
    CHECK_EQ_INT(rd(BEEARM_QEP_STATUS(0)) & (D | S), D);
    sense(104, 0); /* no edge: flags kept */
    CHECK_EQ_INT(rd(BEEARM_QEP_STATUS(0)) & (D | S), D);
    sense(103, 0); /* one more down: same direction */
    CHECK_EQ_INT(rd(BEEARM_QEP_STATUS(0)) & (D | S), D | S);
    sense(104, 0); /* a dithering count: every edge reverses */
    CHECK_EQ_INT(rd(BEEARM_QEP_STATUS(0)) & (D | S), 0);
    sense(103, 0);
    CHECK_EQ_INT(rd(BEEARM_QEP_STATUS(0)) & (D | S), D);

    /* several indexes in one tick without ONESHOT: every one acts, the last one stays */
    start(m - 10, L);
    sense(2 * m + 5, 0);
    CHECK_EQ_INT(rd(BEEARM_QEP_INDEX_COUNT(0)), 2 * m - 1);
    /* ... with ONESHOT only the first */
    start(m - 10, L | O);
    sense(2 * m + 5, 0);
    CHECK_EQ_INT(rd(BEEARM_QEP_INDEX_COUNT(0)), m - 1);

    /* CLEAR + ONESHOT: the count is 0 at the index and stays relative to it */
    start(m - 10, C | O);
    sense(m + 5, 0);
    CHECK_EQ_INT(rd(BEEARM_QEP_SNAP_COUNT(0)), 5);
    sense(m + 100, 0);
    CHECK_EQ_INT(rd(BEEARM_QEP_SNAP_COUNT(0)), 100);
    sense(2 * m + 7, 0); /* done: the next index clears nothing */
    CHECK_EQ_INT(rd(BEEARM_QEP_SNAP_COUNT(0)), m + 7);

    /* ONESHOT alone acts on nothing and waits */
    start(m - 10, O);
    sense(m + 5, 0);
    CHECK_EQ_INT(rd(BEEARM_QEP_INDEX_CTRL(0)), O);
    CHECK_EQ_INT(rd(BEEARM_QEP_INDEX_COUNT(0)), 0);

    /* landing exactly on the index is entering it; staying there is not */
    start(m - 1, L | O);
    sense(m - 1, 0);
    CHECK_EQ_INT(rd(BEEARM_QEP_INDEX_CTRL(0)), L | O);
    sense(m, 0);
    CHECK_EQ_INT(rd(BEEARM_QEP_INDEX_CTRL(0)), 0);
    CHECK_EQ_INT(rd(BEEARM_QEP_INDEX_COUNT(0)), m - 1);

    /* negative counts, both directions */
    start(-10, L);
    sense(5, 0);
    CHECK_EQ_INT(rd(BEEARM_QEP_INDEX_COUNT(0)), -1);
    start(-m + 10, L);
    sense(-m - 10, 0);
    CHECK_EQ_INT(rd(BEEARM_QEP_INDEX_COUNT(0)), -m + 1);

    /* a new plant session is not a crossing */
    start(m - 10, L | O);
    sense(m + 5, BK_SENSE_FLAG_RESTARTED);
    CHECK_EQ_INT(rd(BEEARM_QEP_INDEX_CTRL(0)), L | O);

    return check_summary();
}
