/* episode: one closed-loop tuning episode (plant + the board's control path + eq. 13 and
 * ITAE sums) in C, on the firmware's own objects.
 *
 * The controller side is what fw-host runs, not a copy of it: the table is the one
 * bk_table_parse accepted (the caller's bk_table_t, parsed from the image bytes), the
 * tick is bk_ctrl_step, and sensing and actuation go through armio (fw/runtime/armio.c:
 * counts → Q16.16 with the generated K/shift, duty → PWM-period counts) over the SIL
 * register model of the FPGA bank (fw/runtime/hal_sil.c: tick edge, PWM DUTY/PERIOD →
 * Q1.15) — the very objects fw-host links (make -C fw sil-io), in the order its control
 * loop calls them (fw/port/posix/main_host.c, fw/runtime/runtime.c bk_rt_tick).  What is
 * left out of runtime.c is what does not change a healthy armed run's duties: the
 * supervisor (no fault is raised), the trajectory (the caller gives the set-points),
 * telemetry and the host link.  tests/tuning/test_tuning_sil.py holds the per-tick duties to
 * fw-host's SIL log bit for bit.
 *
 * Per tick k = 0..n-1, from the counts c(0) the caller read after Plant.reset (the bank
 * is reset, probed, configured with the runtime's PWM period, drives off):
 *
 *   bk_hal_sil_sense(k, k·ts_ns, c)                   (tick edge; k = 0 flagged RESTARTED)
 *   bk_io_tick_ack, bk_io_read_snapshot → q_meas      (counts → Q16.16, armio)
 *   k <  arm_at: duty = 0, drives off                 (a DISARMED runtime)
 *   k == arm_at: bk_ctrl_reset, then as below; drives on after the tick (bumpless arm)
 *   k >= arm_at: duty = bk_ctrl_step(rint(tgt·2^16), q_meas, ff)   (rint: round-half-even,
 *                 the host's quantisation of its own set-point stream, as np.round; ff =
 *                 {bk_ff_step(table, Q16.16 q, q̇, q̈) if the table has feedforward, else 0;
 *                 q̇ = rint(target_vel·2^16)}, q̇, q̈ 0 where target_vel/target_acc are NULL)
 *   bk_io_write_duties(duty); bk_io_pet              (DUTY = round(u·PERIOD/2^16), clamped)
 *   bk_hal_sil_actuation → raw_j (Q1.15), enable     (what fw-host answers the plant)
 *   qfrc_applied[0..5] = torque[k]   (if torque != NULL: the disturbance, N·m)
 *   v_j = ((raw_j · 2^-15) · enable_j) · V_bus;  mj_step × substeps   (as plant_fast.c)
 *   c_j     = int32(floor(q_j · cpr_j))                      (as sim/sensors.py, no noise)
 *   e_j     = tgt_j − c_j / cpr_j;  se += ((e_0² + e_1²) + …) + e_5²   (left to right)
 *   t_k     = (double)(k + 1) · ts      (s: the time of the reading, after tick k's step)
 *   ita    += t_k · (((|e_0| + |e_1|) + …) + |e_5|)                 (left to right)
 *
 * se (rad²) is the eq. 13 numerator; ita (rad·s) times ts is the ITAE integral
 * Σ_k t_k·|e_j(k)|·Ts of beearm.tuning.problem's "itae" criterion (ita_out may be NULL).
 * Optional per-tick records (n × 6 each, NULL to skip): duty_out the controller's
 * Q16.16 command, raw_out the Q1.15 duty the bank drove (0 while disarmed), meas_out the
 * Q16.16 angle the firmware read.
 *
 * The model and data are the Python Plant's own (mjModel and mjData pointers from the
 * bindings' _address), so nothing about the plant is duplicated here; the table and the
 * controller state are the caller's buffers (beearm.native.ctrl.NativeCtrl.from_image),
 * built by the libbeearm.so this library links.  The bank model and armio keep their
 * state in file-scope variables (one board per process, as on the board): one episode
 * at a time per process.  Units: rad, N·m, V; Q16.16 for the controller's signals.
 * Limits: the caller resets the plant and the controller; out-of-range angles wrap like
 * the 32-bit counter registers (a NaN state reads as count 0, as numpy's cast does on
 * x86-64).
 *
 * Why it exists: the same episode stepped from Python costs ~170 µs per tick in the
 * interpreter; here it costs the MuJoCo step and the tick.  MuJoCo's profiling timers
 * (d->timer, read by nobody here) are switched off for the episode: mjcb_time points at a
 * function returning 0 and is restored on return, which saves the clock_gettime calls of
 * every mj_step (≈ 3 % of an evaluation; the state and the sums do not change).
 * Build: gcc -O2 -fPIC -ffp-contract=off (no fused multiply-add: the sums must round
 * exactly as numpy's separate multiply and add do).
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <mujoco/mujoco.h>

#include "armio.h"
#include "beearm/ctrl.h"
#include "beearm/gen/protocol_ids.h"
#include "hal.h"
#include "hal_sil.h"

#define NJ 6
/* Watchdog timeout of the episode's bank in ticks; it is petted every tick (runtime.c
 * configures tick_cycles · WDOG_TIMEOUT_TICKS the same way). */
#define WDOG_TICKS 5u

int bk_episode_abi(void);
int bk_episode(const mjModel *m, mjData *d, int substeps, double vbus, const double cpr[NJ],
               bk_ctrl_state_t *s, const bk_table_t *t, size_t n, size_t arm_at,
               const double *target, const double *target_vel, const double *target_acc,
               const double *torque, const int32_t counts0[NJ], uint32_t ts_ns, double ts,
               double *se_out, double *ita_out, int32_t *duty_out, int16_t *raw_out,
               int32_t *meas_out);

/* A version the binding checks, so a stale library is never called with a new layout
 * (2: the ts argument and the ITAE accumulator; 3: the board's path — armio over the SIL
 * bank — arm_at, ts_ns and the per-tick records). */
int bk_episode_abi(void)
{
    return 4;
} /* 4: target_vel/target_acc and the feedforward */

static mjtNum no_time(void)
{
    return 0;
}

static int32_t counter_of(double x)
{
    double c = floor(x);
    /* numpy's float64 → int64 cast on x86-64 (cvttsd2si): NaN and out of range give
     * INT64_MIN; then the 32-bit register wrap (int64 → int32 keeps the low bits). */
    int64_t v = (c >= -9223372036854775808.0 && c < 9223372036854775808.0) ? (int64_t)c : INT64_MIN;
    return (int32_t)(uint32_t)(uint64_t)v;
}

static int32_t q16_of(double x)
{
    double r = rint(x * 65536.0);
    int64_t v = (r >= -9223372036854775808.0 && r < 9223372036854775808.0) ? (int64_t)r : INT64_MIN;
    return (int32_t)(uint32_t)(uint64_t)v;
}

int bk_episode(const mjModel *m, mjData *d, int substeps, double vbus, const double cpr[NJ],
               bk_ctrl_state_t *s, const bk_table_t *t, size_t n, size_t arm_at,
               const double *target, const double *target_vel, const double *target_acc,
               const double *torque, const int32_t counts0[NJ], uint32_t ts_ns, double ts,
               double *se_out, double *ita_out, int32_t *duty_out, int16_t *raw_out,
               int32_t *meas_out)
{
    if (!m || !d || !s || !t || !target || !counts0 || !se_out || substeps < 1 || m->nu != NJ ||
        m->nv < NJ || !(ts > 0.0 && ts < 1.0) || ts_ns == 0)
        return -1;
    bk_hal_sil_reset();
    if (bk_io_probe() != BK_IO_OK)
        return -2;
    uint32_t tick_cycles = (uint32_t)((uint64_t)ts_ns * BEEARM_CLK_HZ / 1000000000u);
    bk_io_configure(tick_cycles, tick_cycles * WDOG_TICKS, BEEARM_PWM_PERIOD_RESET);
    int drives_on = 0;
    bk_io_snapshot_t snap;
    memset(&snap, 0, sizeof snap);
    int32_t counts[NJ], tq[NJ], tqd[NJ], tqdd[NJ], duty[NJ];
    bk_ctrl_ff_t ff;
    memset(&ff, 0, sizeof ff);
    int16_t raw[NJ];
    uint8_t en = 0;
    for (int j = 0; j < NJ; j++)
        counts[j] = counts0[j];
    double se = 0.0, ita = 0.0;
    mjfTime timer = mjcb_time;
    mjcb_time = no_time;
    for (size_t k = 0; k < n; k++) {
        const double *tgt = &target[k * NJ];
        bk_hal_sil_sense((uint32_t)k, (uint64_t)k * ts_ns, counts, 0,
                         k == 0 ? BK_SENSE_FLAG_RESTARTED : 0);
        if (bk_io_tick_pending()) {
            (void)bk_io_tick_ack();
            bk_io_read_snapshot(&snap);
        }
        if (k >= arm_at) {
            if (k == arm_at)
                bk_ctrl_reset(s);
            for (int j = 0; j < NJ; j++) {
                tq[j] = q16_of(tgt[j]);
                tqd[j] = target_vel ? q16_of(target_vel[k * NJ + (size_t)j]) : 0;
                tqdd[j] = target_acc ? q16_of(target_acc[k * NJ + (size_t)j]) : 0;
            }
            /* as runtime.c: the set-point's velocity, and the feedforward when the table has one */
            memcpy(ff.dq_ref, tqd, sizeof ff.dq_ref);
            if (t->ff_on)
                bk_ff_step(t->ff, t->gravity, tq, tqd, tqdd, ff.u);
            bk_ctrl_step(s, t, tq, snap.q, &ff, duty);
            if (!drives_on)
                bk_io_drives(1);
            drives_on = 1;
        } else {
            memset(duty, 0, sizeof duty);
        }
        bk_io_write_duties(duty);
        bk_io_pet();
        bk_hal_sil_actuation(raw, &en);
        if (duty_out)
            memcpy(&duty_out[k * NJ], duty, sizeof duty);
        if (raw_out)
            memcpy(&raw_out[k * NJ], raw, sizeof raw);
        if (meas_out)
            memcpy(&meas_out[k * NJ], snap.q, sizeof snap.q);
        if (torque)
            for (int j = 0; j < NJ; j++)
                d->qfrc_applied[j] = torque[k * NJ + (size_t)j];
        for (int j = 0; j < NJ; j++) {
            double u = (double)raw[j] * (1.0 / 32768.0);
            double mask = (en >> j) & 1u ? 1.0 : 0.0;
            d->ctrl[j] = u * mask * vbus;
        }
        for (int i = 0; i < substeps; i++)
            mj_step(m, d);
        double sk = 0.0, ak = 0.0;
        for (int j = 0; j < NJ; j++) {
            counts[j] = counter_of(d->qpos[j] * cpr[j]);
            double e = tgt[j] - (double)counts[j] / cpr[j];
            sk += e * e;
            ak += fabs(e);
        }
        se += sk;
        ita += (double)(k + 1) * ts * ak;
    }
    mjcb_time = timer;
    bk_io_drives(0);
    *se_out = se;
    if (ita_out)
        *ita_out = ita;
    return 0;
}
