/* Unit test of the SIL HAL (runtime/hal_sil.c): the register model of the FPGA bank that
 * fw-host and the board's HIL image run on must behave like the gateware where the
 * firmware can see it (docs/regmap.md, hal_sil.h): read-only and W1C registers, stored
 * fields masked to their defined bits, the tick edge and snapshot from a HIL sense,
 * overrun, the watchdog in plant time (bite, refusal to re-arm while bitten, restart on a
 * new plant session), and the PWM state reported to the plant (Q1.15 duty, enables,
 * PWM_HOLD).  Random vectors check the duty conversion against its definition. */
#include <stdint.h>

#include "check.h"
#include "hal.h"
#include "hal_sil.h"
#include "beearm/gen/protocol_ids.h"

static uint32_t lcg = 12345u;
static uint32_t rnd(void)
{
    lcg = lcg * 1664525u + 1013904223u;
    return lcg;
}

static const int32_t zero_counts[BK_SIL_CHANNELS] = {0};

static void test_reset_and_read_only(void)
{
    bk_hal_sil_reset();
    CHECK_EQ_INT(bk_hal_read(BEEARM_ID_OFFSET), BEEARM_ID_RESET);
    CHECK_EQ_INT(bk_hal_read(BEEARM_VERSION_OFFSET), BEEARM_VERSION_RESET);
    bk_hal_write(BEEARM_ID_OFFSET, 0xDEADBEEFu);
    bk_hal_write(BEEARM_SNAP_SEQ_OFFSET, 77u);
    CHECK_EQ_INT(bk_hal_read(BEEARM_ID_OFFSET), BEEARM_ID_RESET);
    CHECK_EQ_INT(bk_hal_read(BEEARM_SNAP_SEQ_OFFSET), 0);
    bk_hal_write(BEEARM_SCRATCH_OFFSET, 0xA5A5A5A5u);
    CHECK_EQ_INT(bk_hal_read(BEEARM_SCRATCH_OFFSET), 0xA5A5A5A5u);
    CHECK_EQ_INT(bk_hal_read(BEEARM_REG_SPAN), 0); /* outside the span */
    CHECK_EQ_INT(bk_hal_read(BEEARM_SCRATCH_OFFSET + 1), 0); /* unaligned */
}

static void test_qep_fields_masked(void)
{
    bk_hal_sil_reset();
    for (unsigned ch = 0; ch < BK_SIL_CHANNELS; ch++) {
        bk_hal_write(BEEARM_QEP_INDEX_CTRL(ch), 0xFFFFFFFFu);
        bk_hal_write(BEEARM_QEP_FILTER(ch), 0xFFFFFFFFu);
        CHECK_EQ_INT(bk_hal_read(BEEARM_QEP_INDEX_CTRL(ch)),
                     BEEARM_QEP_INDEX_CTRL_LATCH_MASK | BEEARM_QEP_INDEX_CTRL_CLEAR_MASK |
                         BEEARM_QEP_INDEX_CTRL_ONESHOT_MASK);
        CHECK_EQ_INT(bk_hal_read(BEEARM_QEP_FILTER(ch)),
                     BEEARM_QEP_FILTER_DIV_MASK | BEEARM_QEP_FILTER_LEN_MASK);
    }
}

static void test_tick_edge_snapshot_overrun_w1c(void)
{
    bk_hal_sil_reset();
    int32_t c[BK_SIL_CHANNELS] = {1, -2, 3, -4, 2147483647, (int32_t)0x80000000u};
    CHECK_EQ_INT(bk_hal_sil_sense(5, 5000000u, c, 0, 0), 0); /* timer disabled: ignored */
    CHECK_EQ_INT(bk_hal_read(BEEARM_TICK_STATUS_OFFSET), 0);
    bk_hal_write(BEEARM_TICK_CONTROL_OFFSET, BEEARM_TICK_CONTROL_ENABLE_MASK);
    CHECK_EQ_INT(bk_hal_sil_sense(6, 6000000u, c, 0x21u, 0), 1);
    for (unsigned ch = 0; ch < BK_SIL_CHANNELS; ch++)
        CHECK_EQ_INT((int32_t)bk_hal_read(BEEARM_QEP_SNAP_COUNT(ch)), c[ch]);
    CHECK_EQ_INT(bk_hal_read(BEEARM_SNAP_SEQ_OFFSET), 6);
    CHECK_EQ_INT(bk_hal_read(BEEARM_SNAP_TIMEBASE_OFFSET), 6000000u / 20u); /* 50 MHz cycles */
    CHECK(bk_hal_read(BEEARM_QEP_STATUS(0)) & BEEARM_QEP_STATUS_QERR_MASK);
    CHECK(!(bk_hal_read(BEEARM_QEP_STATUS(1)) & BEEARM_QEP_STATUS_QERR_MASK));
    CHECK(bk_hal_read(BEEARM_QEP_STATUS(5)) & BEEARM_QEP_STATUS_QERR_MASK);
    CHECK_EQ_INT(bk_hal_read(BEEARM_TICK_STATUS_OFFSET), BEEARM_TICK_STATUS_PENDING_MASK);
    CHECK(bk_hal_read(BEEARM_STATUS_OFFSET) & BEEARM_STATUS_TICK_PENDING_MASK);
    /* a second edge before PENDING was cleared is an overrun */
    bk_hal_sil_sense(7, 7000000u, c, 0, 0);
    CHECK(bk_hal_read(BEEARM_TICK_STATUS_OFFSET) & BEEARM_TICK_STATUS_OVERRUN_MASK);
    /* W1C: writing 1 clears exactly that bit; sticky QERR likewise */
    bk_hal_write(BEEARM_TICK_STATUS_OFFSET, BEEARM_TICK_STATUS_PENDING_MASK);
    CHECK_EQ_INT(bk_hal_read(BEEARM_TICK_STATUS_OFFSET), BEEARM_TICK_STATUS_OVERRUN_MASK);
    bk_hal_write(BEEARM_QEP_STATUS(0), BEEARM_QEP_STATUS_QERR_MASK);
    CHECK(!(bk_hal_read(BEEARM_QEP_STATUS(0)) & BEEARM_QEP_STATUS_QERR_MASK));
    CHECK(bk_hal_read(BEEARM_QEP_STATUS(5)) & BEEARM_QEP_STATUS_QERR_MASK);
}

static void test_watchdog_in_plant_time(void)
{
    bk_hal_sil_reset();
    bk_hal_write(BEEARM_TICK_CONTROL_OFFSET, BEEARM_TICK_CONTROL_ENABLE_MASK);
    uint32_t timeout = bk_hal_read(BEEARM_WDOG_TIMEOUT_OFFSET); /* cycles */
    uint64_t ns_per_cycle = 1000000000u / BEEARM_CLK_HZ;
    bk_hal_write(BEEARM_CONTROL_OFFSET, BEEARM_CONTROL_ARM_MASK);
    CHECK(bk_hal_read(BEEARM_STATUS_OFFSET) & BEEARM_STATUS_ARMED_MASK);
    /* exactly the timeout after the arming: still alive; one cycle more: bitten */
    bk_hal_sil_sense(1, (uint64_t)timeout * ns_per_cycle, zero_counts, 0, 0);
    CHECK(bk_hal_read(BEEARM_STATUS_OFFSET) & BEEARM_STATUS_ARMED_MASK);
    bk_hal_write(BEEARM_WDOG_PET_OFFSET, BEEARM_WDOG_PET_MAGIC);
    bk_hal_sil_sense(2, (uint64_t)(2u * timeout) * ns_per_cycle, zero_counts, 0, 0);
    CHECK(bk_hal_read(BEEARM_STATUS_OFFSET) & BEEARM_STATUS_ARMED_MASK); /* petted */
    bk_hal_sil_sense(3, (uint64_t)(3u * timeout + 1u) * ns_per_cycle, zero_counts, 0, 0);
    CHECK(!(bk_hal_read(BEEARM_STATUS_OFFSET) & BEEARM_STATUS_ARMED_MASK));
    CHECK(bk_hal_read(BEEARM_WDOG_STATUS_OFFSET) & BEEARM_WDOG_STATUS_BITTEN_MASK);
    bk_hal_write(BEEARM_CONTROL_OFFSET, BEEARM_CONTROL_ARM_MASK); /* refused while bitten */
    CHECK(!(bk_hal_read(BEEARM_STATUS_OFFSET) & BEEARM_STATUS_ARMED_MASK));
    bk_hal_write(BEEARM_WDOG_STATUS_OFFSET, BEEARM_WDOG_STATUS_BITTEN_MASK);
    bk_hal_write(BEEARM_CONTROL_OFFSET, BEEARM_CONTROL_ARM_MASK);
    CHECK(bk_hal_read(BEEARM_STATUS_OFFSET) & BEEARM_STATUS_ARMED_MASK);
    /* a wrong pet value is flagged */
    bk_hal_write(BEEARM_WDOG_PET_OFFSET, BEEARM_WDOG_PET_MAGIC ^ 1u);
    CHECK(bk_hal_read(BEEARM_WDOG_STATUS_OFFSET) & BEEARM_WDOG_STATUS_BAD_PET_MASK);
    /* a new plant session (time back to 0, announced by the flag) restarts the interval
     * instead of biting */
    bk_hal_sil_sense(0, 0, zero_counts, 0, BK_SENSE_FLAG_RESTARTED);
    bk_hal_sil_sense(1, (uint64_t)timeout * ns_per_cycle, zero_counts, 0, 0);
    CHECK(bk_hal_read(BEEARM_STATUS_OFFSET) & BEEARM_STATUS_ARMED_MASK);
    /* plant time going back without the flag: overdue, an armed watchdog bites */
    bk_hal_write(BEEARM_WDOG_PET_OFFSET, BEEARM_WDOG_PET_MAGIC);
    bk_hal_sil_sense(2, 0, zero_counts, 0, 0);
    CHECK(!(bk_hal_read(BEEARM_STATUS_OFFSET) & BEEARM_STATUS_ARMED_MASK));
    CHECK(bk_hal_read(BEEARM_WDOG_STATUS_OFFSET) & BEEARM_WDOG_STATUS_BITTEN_MASK);
}

static int16_t expected_q15(uint32_t duty_field, uint32_t period)
{
    int32_t d = (int32_t)((duty_field & BEEARM_PWM_DUTY_VALUE_MASK) ^ 0x10000u) - 0x10000;
    if (period < 2)
        return 0;
    long long q = ((long long)d * 32767) / (long long)period; /* C division: toward zero */
    if (q > 32767)
        q = 32767;
    if (q < -32767)
        q = -32767;
    return (int16_t)q;
}

static void test_pwm_actuation(void)
{
    int16_t q[BK_SIL_CHANNELS];
    uint8_t en;
    bk_hal_sil_reset();
    for (unsigned ch = 0; ch < BK_SIL_CHANNELS; ch++) {
        bk_hal_write(BEEARM_PWM_CONFIG(ch), BEEARM_PWM_CONFIG_ENABLE_MASK);
        bk_hal_write(BEEARM_PWM_DUTY(ch), 1000u);
    }
    bk_hal_sil_actuation(q, &en); /* not armed: the pins are off */
    CHECK_EQ_INT(en, 0);
    for (unsigned ch = 0; ch < BK_SIL_CHANNELS; ch++)
        CHECK_EQ_INT(q[ch], 0);
    bk_hal_write(BEEARM_CONTROL_OFFSET, BEEARM_CONTROL_ARM_MASK);
    for (int n = 0; n < 20000; n++) {
        uint32_t period = 2u + rnd() % 5000u;
        uint32_t duty = rnd() & BEEARM_PWM_DUTY_VALUE_MASK;
        unsigned ch = rnd() % BK_SIL_CHANNELS;
        unsigned enable = rnd() & 1u;
        bk_hal_write(BEEARM_PWM_HOLD_OFFSET, 0);
        bk_hal_write(BEEARM_PWM_PERIOD(ch), period);
        bk_hal_write(BEEARM_PWM_DUTY(ch), duty);
        bk_hal_write(BEEARM_PWM_CONFIG(ch), enable ? BEEARM_PWM_CONFIG_ENABLE_MASK : 0u);
        bk_hal_sil_actuation(q, &en);
        CHECK_EQ_INT(q[ch], enable ? expected_q15(duty, period) : 0);
        CHECK_EQ_INT((en >> ch) & 1u, enable);
        /* held: a new duty does not reach the pins until the hold is released */
        bk_hal_write(BEEARM_PWM_HOLD_OFFSET, 1u << ch);
        bk_hal_write(BEEARM_PWM_DUTY(ch), duty ^ 0x155u);
        bk_hal_sil_actuation(q, &en);
        CHECK_EQ_INT(q[ch], enable ? expected_q15(duty, period) : 0);
    }
}

int main(void)
{
    test_reset_and_read_only();
    test_qep_fields_masked();
    test_tick_edge_snapshot_overrun_w1c();
    test_watchdog_in_plant_time();
    test_pwm_actuation();
    return check_summary();
}
