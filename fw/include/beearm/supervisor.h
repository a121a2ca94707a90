/* Supervisor: the arm's safety state machine and loop metrics (pure logic, no OS calls).
 *
 * States (BK_STATE_*, shared with the protocol's telemetry): DISARMED (PWM zero, tables
 * may be swapped) → ARMED (closed loop) → FAULT (sticky code latched, PWM zero).  The
 * control task calls, every tick:
 *
 *     bk_sup_tick_begin(&s, &inputs, &out)   sensor-side checks; out.drive tells whether
 *                                            the controller's duties may reach the PWM
 *     ... control law, duties forced to 0 unless out.drive ...
 *     bk_sup_tick_end(&s, exec_ns)           deadline check and metrics; returns 1 when
 *                                            the FPGA watchdog may be petted
 *
 * Commands (from the link task, between ticks): bk_sup_arm, bk_sup_disarm,
 * bk_sup_clear_fault return a BK_NAK_* reason (BK_NAK_NONE = accepted).  A fault from
 * outside the loop (e.g. an unsafe command) is raised with bk_sup_raise.
 *
 * Faults (BK_FAULT_*, checked while ARMED, first one wins and stays until cleared):
 *   WATCHDOG_BITE   inputs.watchdog_bitten (FPGA status)
 *   QUADRATURE      inputs.qerr_mask != 0 (joint = lowest set bit)
 *   LINK_LOSS       no fresh plant/encoder sample for > link_timeout_ticks ticks, or no
 *                   host frame for > host_timeout_ticks (0 disables the host check)
 *   JOINT_LIMIT     q_measured[j] outside [q_min[j], q_max[j]]
 *   FOLLOWING_ERROR |q_target[j] − q_measured[j]| > following_error_max[j]
 *   DEADLINE_MISS   more than max_consecutive_misses consecutive missed deadlines: a
 *                   tick whose execution exceeded deadline_ns, or that started more
 *                   than one period late (a skipped tick)
 *   ENCODER         a joint's encoder does not follow the drive (stuck phase): for
 *                   BK_SUP_ENC_TICKS consecutive fresh snapshots |duty_prev[j]| >=
 *                   BK_SUP_ENC_DUTY, SAME_DIR read 0, |q_target - q_measured| grown by
 *                   >= BK_SUP_ENC_ERR since the window began, the count within one value of
 *                   the window's first, and the count changed in >= BK_SUP_ENC_CHANGES
 *                   of those ticks (edges seen, all reversing); docs/supervisor.md
 *   INVALID_COMMAND raised by the command handler through bk_sup_raise
 * Angles are rad in Q16.16 (the protocol's unit), times ns, all integer arithmetic.
 *
 * Arming needs: no latched fault (else NAK FAULT_ACTIVE), valid tables, a live plant
 * (a fresh sample within link_timeout_ticks), a configured and un-bitten watchdog, no
 * quadrature error and all joints inside their limits (else NAK NOT_READY; *missing
 * gets the BK_SUP_NEED_* bits).  Leaving FAULT takes bk_sup_clear_fault (→ DISARMED,
 * requests a watchdog re-arm from the HAL) and then a new bk_sup_arm.
 *
 * The watchdog is petted only by a healthy loop: state not FAULT, the tick began and
 * ended in order, and met its deadline.  In FAULT it is deliberately left to bite, so
 * the FPGA holds the outputs safe even if software zeroing failed. */
#ifndef BEEARM_SUPERVISOR_H
#define BEEARM_SUPERVISOR_H

#include <stdint.h>

#include "beearm/gen/protocol_ids.h"

#define BK_SUP_JOINTS 6

/* Arming preconditions (bits of *missing from bk_sup_arm): the protocol's NOT_READY_*
 * bits, which a NAK NOT_READY carries as its detail (defined in host/beearm/wire/spec.py). */
#define BK_SUP_NEED_TABLES BK_NOT_READY_TABLES
#define BK_SUP_NEED_PLANT BK_NOT_READY_PLANT
#define BK_SUP_NEED_WATCHDOG BK_NOT_READY_WATCHDOG
#define BK_SUP_NEED_ENCODERS BK_NOT_READY_ENCODERS /* quadrature error present */
#define BK_SUP_NEED_IN_LIMITS BK_NOT_READY_IN_LIMITS
#define BK_SUP_NEED_CONFIG BK_NOT_READY_CONFIG /* bk_sup_init rejected the configuration */

/* Stuck-phase detector (ENCODER fault; why these values: docs/supervisor.md).  With one
 * phase stuck, x4 decoding sees only the other phase's edges, each a legal step that
 * reverses the last: the count alternates between two values, QEPn_STATUS.SAME_DIR
 * stays 0 and no QERR is ever raised, while the motor runs away. */
#define BK_SUP_ENC_TICKS 20u /* window: consecutive ticks (<= 32) */
#define BK_SUP_ENC_DUTY 8192 /* |duty| threshold, Q16.16 of full scale (0.125) */
#define BK_SUP_ENC_CHANGES 2u /* ticks of the window whose count changed, at least */
/* Growth of |q_target - q_measured| over the window, rad Q16.16 (1 mrad = 32 counts of a
 * 500-line encoder behind a 100:1 gear): with a stuck phase the measurement stays while
 * the target moves on, so the error grows.  A loaded joint holding its target (payload
 * +0.5 kg under a nominal feedforward, low integral gain) can dither on one edge at a
 * steady duty above BK_SUP_ENC_DUTY with a steady error of a few mrad: its error does not
 * grow, so it is not taken for a stuck phase. */
#define BK_SUP_ENC_ERR 65

typedef struct {
    uint32_t period_ns; /* nominal tick period */
    uint32_t deadline_ns; /* execution budget per tick (<= period_ns) */
    uint16_t max_consecutive_misses; /* misses tolerated in a row (0: first miss faults) */
    uint32_t link_timeout_ticks; /* plant/encoder silence before LINK_LOSS (>= 1) */
    uint32_t host_timeout_ticks; /* host silence before LINK_LOSS (0: not checked) */
    int32_t following_error_max[BK_SUP_JOINTS]; /* rad Q16.16, > 0 */
    int32_t q_min[BK_SUP_JOINTS]; /* rad Q16.16 */
    int32_t q_max[BK_SUP_JOINTS]; /* rad Q16.16, >= q_min */
} bk_sup_config_t;

typedef struct {
    uint64_t t_sched_ns; /* when this tick should have started (monotonic) */
    uint64_t t_start_ns; /* when it did start */
    uint32_t tick; /* this tick's number: the FPGA tick count of its encoder
                            * snapshot (SIL/HIL: the plant's hil_sense tick), the one
                            * counter that telemetry and latched faults both report */
    uint8_t plant_fresh; /* a new encoder snapshot / hil_sense arrived for this tick */
    uint8_t host_fresh; /* a valid host frame arrived since the last tick */
    uint8_t tables_valid; /* active tables passed validation */
    uint8_t watchdog_configured;
    uint8_t watchdog_bitten; /* FPGA watchdog status: expired */
    uint8_t qerr_mask; /* bit j: quadrature error on joint j (sticky in the FPGA) */
    int32_t q_target[BK_SUP_JOINTS]; /* rad Q16.16 */
    int32_t q_measured[BK_SUP_JOINTS]; /* rad Q16.16 */
    /* stuck-phase detector (ENCODER): */
    int32_t enc_count[BK_SUP_JOINTS]; /* this snapshot's counts (any offset) */
    uint8_t same_dir_mask; /* bit j: QEPn_STATUS.SAME_DIR read this tick */
    int32_t duty_prev[BK_SUP_JOINTS]; /* duties written last tick, applied over the
                                        * period this snapshot closes (Q16.16, ±1.0 =
                                        * full scale) */
} bk_sup_inputs_t;

typedef struct {
    uint8_t drive; /* 1: controller duties may be written; 0: write zeros */
    uint8_t just_armed; /* first tick after arming: reset controller state */
    uint8_t fault_now; /* a fault latched during this call (send the FAULT message) */
    uint8_t watchdog_rearm; /* HAL must clear/re-arm the FPGA watchdog (after clear) */
} bk_sup_out_t;

typedef struct {
    uint32_t exec_min_ns, exec_mean_ns, exec_max_ns; /* since reset; 0 before any tick */
    uint32_t jitter_max_ns; /* max |t_start − t_sched| */
    uint32_t deadline_misses; /* total since reset */
    uint32_t ticks; /* completed ticks since reset */
} bk_sup_metrics_t;

typedef struct {
    uint8_t code; /* BK_FAULT_* (NONE when no fault) */
    uint8_t joint; /* 0..5, 255: not joint-specific */
    uint32_t tick; /* number of the tick in which it latched (or, raised between
                     * ticks, of the latest tick): bk_sup_inputs_t.tick */
    int32_t detail; /* per code: FOLLOWING_ERROR target − measured, JOINT_LIMIT measured
                     * angle (rad Q16.16); DEADLINE_MISS the tick's exec time (ns);
                     * LINK_LOSS ticks of silence, > 0 plant, < 0 host;
                     * QUADRATURE the error mask; ENCODER the duty (Q16.16);
                     * others 0 or the raiser's value */
} bk_sup_fault_t;

typedef struct {
    bk_sup_config_t cfg;
    uint8_t cfg_ok;
    uint8_t state; /* BK_STATE_* */
    bk_sup_fault_t fault; /* latched fault (code NONE unless state FAULT) */
    bk_sup_fault_t last_cleared;
    uint32_t tick; /* number of the latest tick begun (bk_sup_inputs_t.tick) */
    uint8_t in_tick; /* between tick_begin and tick_end */
    uint8_t tick_late; /* this tick started more than a period late */
    uint8_t arm_pending; /* armed since the last tick_begin */
    uint8_t rearm_pending; /* watchdog re-arm to report */
    uint8_t plant_seen;
    uint16_t consecutive_misses;
    uint32_t ticks_since_plant, ticks_since_host;
    /* stuck-phase detector, per joint: window length, count range, change history */
    uint8_t enc_run[BK_SUP_JOINTS];
    uint8_t enc_have; /* enc_last holds a snapshot */
    int32_t enc_lo[BK_SUP_JOINTS], enc_hi[BK_SUP_JOINTS], enc_last[BK_SUP_JOINTS];
    uint32_t enc_changed[BK_SUP_JOINTS]; /* bit k: the count changed k fresh ticks ago */
    int32_t enc_e0[BK_SUP_JOINTS]; /* |error| at the window's start, rad Q16.16 */
    int32_t enc_grow[BK_SUP_JOINTS]; /* |error| now minus enc_e0 */
    bk_sup_inputs_t last; /* inputs of the latest tick (arming preconditions) */
    /* metrics */
    uint64_t exec_sum_ns;
    uint32_t exec_min_ns, exec_max_ns, jitter_max_ns, misses, metric_ticks;
} bk_sup_t;

/* Starts DISARMED.  Returns 0, or -1 if the configuration is unusable (deadline 0 or
 * above the period, link timeout 0, a following-error limit <= 0, q_min > q_max):
 * arming is then refused with NOT_READY / BK_SUP_NEED_CONFIG. */
int bk_sup_init(bk_sup_t *s, const bk_sup_config_t *cfg);

void bk_sup_tick_begin(bk_sup_t *s, const bk_sup_inputs_t *in, bk_sup_out_t *out);
/* exec_ns: execution time of the tick now ending.  Returns 1: pet the watchdog. */
int bk_sup_tick_end(bk_sup_t *s, uint32_t exec_ns);

uint8_t bk_sup_arm(bk_sup_t *s, uint8_t *missing);
uint8_t bk_sup_disarm(bk_sup_t *s);
uint8_t bk_sup_clear_fault(bk_sup_t *s);
/* Latch a fault (any state except an already latched one: first fault wins). Returns 1
 * if it latched. */
int bk_sup_raise(bk_sup_t *s, uint8_t code, uint8_t joint, int32_t detail);

/* Table images may be swapped in only while disarmed (never while ARMED or FAULT). */
int bk_sup_may_swap_tables(const bk_sup_t *s);

void bk_sup_metrics(const bk_sup_t *s, bk_sup_metrics_t *m);
void bk_sup_metrics_reset(bk_sup_t *s);

/* Protocol records: the supervisor's part of a telemetry record (tick, state, fault,
 * loop metrics; the caller fills targets, measurements, duties, gains and status) and
 * the FAULT message of the latched fault (returns 0 if none is latched). */
void bk_sup_fill_telemetry(const bk_sup_t *s, bk_msg_telemetry_t *t);
int bk_sup_fault_message(const bk_sup_t *s, bk_msg_fault_t *f);

#endif
