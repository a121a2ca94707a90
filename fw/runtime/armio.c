/* Arm I/O over the register bank (see armio.h for units and rules). */
#include "armio.h"

#include "beearm/fixed.h"
#include "hal.h"

static const int64_t count_k[BK_ARM_JOINTS] = BK_ARM_COUNT_TO_Q16_INIT;
static uint32_t pwm_period = BEEARM_PWM_PERIOD_RESET;
static int32_t count_offset[BK_ARM_JOINTS]; /* homing: absolute = QEP count + offset */

void bk_io_set_count_offset(unsigned joint, int32_t off)
{
    if (joint < BK_ARM_JOINTS)
        count_offset[joint] = off;
}

int32_t bk_io_counts_to_q16(int32_t counts, unsigned joint)
{
    /* |counts| <= 2^31, K < 2^27: the product fits int64 (arm_config.h). */
    return bk_sat32(bk_round_shr64((int64_t)counts * count_k[joint], BK_ARM_COUNT_SHIFT));
}

int bk_io_probe(void)
{
    if (bk_hal_read(BEEARM_ID_OFFSET) != BEEARM_ID_MAGIC)
        return BK_IO_E_ID;
    uint32_t ver = bk_hal_read(BEEARM_VERSION_OFFSET);
    if (((ver & BEEARM_VERSION_MAJOR_MASK) >> BEEARM_VERSION_MAJOR_SHIFT) != BEEARM_VERSION_MAJOR)
        return BK_IO_E_VERSION;
    uint32_t caps = bk_hal_read(BEEARM_CAPABILITY_OFFSET);
    uint32_t npwm =
        (caps & BEEARM_CAPABILITY_PWM_CHANNELS_MASK) >> BEEARM_CAPABILITY_PWM_CHANNELS_SHIFT;
    uint32_t nqep =
        (caps & BEEARM_CAPABILITY_QEP_CHANNELS_MASK) >> BEEARM_CAPABILITY_QEP_CHANNELS_SHIFT;
    if (npwm < BK_ARM_JOINTS || nqep < BK_ARM_JOINTS || !(caps & BEEARM_CAPABILITY_WATCHDOG_MASK) ||
        !(caps & BEEARM_CAPABILITY_TICK_MASK))
        return BK_IO_E_CAPS;
    return BK_IO_OK;
}

void bk_io_configure(uint32_t tick_cycles, uint32_t wdog_timeout_cycles, uint32_t period)
{
    bk_io_drives(0);
    pwm_period = period;
    for (unsigned j = 0; j < BK_ARM_JOINTS; j++) {
        bk_hal_write(BEEARM_PWM_DUTY(j), 0);
        bk_hal_write(BEEARM_PWM_PERIOD(j), period);
    }
    bk_hal_write(BEEARM_WDOG_TIMEOUT_OFFSET, wdog_timeout_cycles);
    bk_hal_write(BEEARM_TICK_PERIOD_OFFSET, tick_cycles);
    bk_hal_write(BEEARM_TICK_STATUS_OFFSET,
                 BEEARM_TICK_STATUS_PENDING_MASK | BEEARM_TICK_STATUS_OVERRUN_MASK);
    bk_io_clear_qerr();
    bk_hal_write(BEEARM_TICK_CONTROL_OFFSET,
                 BEEARM_TICK_CONTROL_ENABLE_MASK | BEEARM_TICK_CONTROL_IRQ_ENABLE_MASK);
}

void bk_io_read_snapshot(bk_io_snapshot_t *s)
{
    uint32_t seq0 = bk_hal_read(BEEARM_SNAP_SEQ_OFFSET);
    s->qerr_mask = 0;
    s->same_dir_mask = 0;
    for (unsigned j = 0; j < BK_ARM_JOINTS; j++) {
        s->counts[j] = (int32_t)(bk_hal_read(BEEARM_QEP_SNAP_COUNT(j)) + (uint32_t)count_offset[j]);
        s->q[j] = bk_io_counts_to_q16(s->counts[j], j);
        uint32_t st = bk_hal_read(BEEARM_QEP_STATUS(j));
        if (st & BEEARM_QEP_STATUS_QERR_MASK)
            s->qerr_mask = (uint8_t)(s->qerr_mask | (1u << j));
        if (st & BEEARM_QEP_STATUS_SAME_DIR_MASK)
            s->same_dir_mask = (uint8_t)(s->same_dir_mask | (1u << j));
    }
    uint32_t seq1 = bk_hal_read(BEEARM_SNAP_SEQ_OFFSET);
    s->tick_seq = seq1;
    s->coherent = seq0 == seq1;
}

int bk_io_tick_pending(void)
{
    return (bk_hal_read(BEEARM_TICK_STATUS_OFFSET) & BEEARM_TICK_STATUS_PENDING_MASK) != 0;
}

int bk_io_tick_ack(void)
{
    uint32_t st = bk_hal_read(BEEARM_TICK_STATUS_OFFSET);
    bk_hal_write(BEEARM_TICK_STATUS_OFFSET,
                 st & (BEEARM_TICK_STATUS_PENDING_MASK | BEEARM_TICK_STATUS_OVERRUN_MASK));
    return (st & BEEARM_TICK_STATUS_OVERRUN_MASK) != 0;
}

void bk_io_write_duties(const int32_t u[BK_ARM_JOINTS])
{
    bk_hal_write(BEEARM_PWM_HOLD_OFFSET, (1u << BK_ARM_JOINTS) - 1u);
    for (unsigned j = 0; j < BK_ARM_JOINTS; j++) {
        int64_t d = bk_round_shr64((int64_t)u[j] * (int64_t)pwm_period, 16);
        d = bk_clamp64(d, -(int64_t)pwm_period, (int64_t)pwm_period);
        bk_hal_write(BEEARM_PWM_DUTY(j), (uint32_t)d & BEEARM_PWM_DUTY_VALUE_MASK);
    }
    bk_hal_write(BEEARM_PWM_HOLD_OFFSET, 0);
}

void bk_io_drives(int on)
{
    uint32_t cfg = (BEEARM_PWM_CONFIG_MODE_PWM_DIR << BEEARM_PWM_CONFIG_MODE_SHIFT) |
                   (BEEARM_PWM_CONFIG_ALIGN_CENTRE << BEEARM_PWM_CONFIG_ALIGN_SHIFT);
    if (!on)
        bk_hal_write(BEEARM_CONTROL_OFFSET, 0);
    for (unsigned j = 0; j < BK_ARM_JOINTS; j++) {
        if (!on)
            bk_hal_write(BEEARM_PWM_DUTY(j), 0);
        bk_hal_write(BEEARM_PWM_CONFIG(j), cfg | (on ? BEEARM_PWM_CONFIG_ENABLE_MASK : 0u));
    }
    if (on)
        bk_hal_write(BEEARM_CONTROL_OFFSET, BEEARM_CONTROL_ARM_MASK);
}

void bk_io_pet(void)
{
    bk_hal_write(BEEARM_WDOG_PET_OFFSET, BEEARM_WDOG_PET_MAGIC);
}

int bk_io_bitten(void)
{
    return (bk_hal_read(BEEARM_WDOG_STATUS_OFFSET) & BEEARM_WDOG_STATUS_BITTEN_MASK) != 0;
}

void bk_io_watchdog_clear(void)
{
    bk_hal_write(BEEARM_WDOG_STATUS_OFFSET,
                 BEEARM_WDOG_STATUS_BITTEN_MASK | BEEARM_WDOG_STATUS_BAD_PET_MASK);
}

void bk_io_clear_qerr(void)
{
    for (unsigned j = 0; j < BK_ARM_JOINTS; j++)
        bk_hal_write(BEEARM_QEP_STATUS(j),
                     BEEARM_QEP_STATUS_QERR_MASK | BEEARM_QEP_STATUS_INDEX_MASK);
}
