/* The plant side of the SIL HAL (hal_sil.c): how HIL sense/actuate messages meet the
 * register model.
 *
 * Modelled gateware behaviour (the subset the firmware uses; docs/regmap.md):
 *   ID/VERSION/CAPABILITY/CLK_HZ: reset values; SCRATCH: RW.
 *   Tick: bk_hal_sil_sense() is the tick edge: QEP_SNAP_COUNT[j] := counts[j], QEP
 *     STATUS.QERR |= qerr bits (sticky, W1C), TICK_COUNT/SNAP_SEQ := tick,
 *     SNAP_TIMEBASE := sim time in 50 MHz cycles; TICK_STATUS.PENDING set (OVERRUN if
 *     it was still set); TICK_CONTROL must be enabled, else the sense is ignored.
 *   Watchdog: time is the plant's sim time (so lockstep runs are deterministic): when
 *     more than WDOG_TIMEOUT cycles pass after the last pet while armed, it bites:
 *     STATUS.BITTEN, CONTROL.ARM := 0.  Re-arm: W1C BITTEN, then CONTROL.ARM := 1.
 *     A sense flagged SENSE_FLAG_RESTARTED (a new plant session) restarts the interval.
 *   PWM: DUTY/PERIOD/CONFIG as written; bk_hal_sil_actuation() reports duty as a Q1.15
 *     fraction (DUTY/PERIOD, clamped to ±32767) and enable bit j = CONFIG.ENABLE(j) &&
 *     CONTROL.ARM && !BITTEN; disabled drives report duty 0 (what the pins do).
 *     PWM_HOLD is honoured: held channels report their previous duty.
 *   Index: one per motor revolution at the counts ≡ 0 mod BK_ARM_MOTOR_COUNTS (where the
 *     co-simulated encoders have theirs), inferred from two successive senses' counts:
 *     STATUS.INDEX, INDEX_CTRL LATCH (INDEX_COUNT = the count before the edge into the
 *     index state), CLEAR (a count offset from then on) and ONESHOT as the RTL's. */
#ifndef BEEARM_HAL_SIL_H
#define BEEARM_HAL_SIL_H

#include <stdint.h>

#define BK_SIL_CHANNELS 6

void bk_hal_sil_reset(void);
/* A HIL sense message: the tick edge.  Returns 1 if the tick was taken (timer enabled). */
int bk_hal_sil_sense(uint32_t tick, uint64_t sim_time_ns, const int32_t counts[BK_SIL_CHANNELS],
                     uint8_t qerr_mask, uint8_t flags);
/* The drive state the pins would show now. */
void bk_hal_sil_actuation(int16_t duty_q15[BK_SIL_CHANNELS], uint8_t *enable_mask);

#endif
