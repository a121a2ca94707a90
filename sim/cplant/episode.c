/* episode: one closed-loop tuning episode (plant + firmware tick + eq. 13 and ITAE sums) in C.
 *
 * The reference is beearm.tuning._episode (Python); this loop does the same IEEE-double
 * operations in the same order, so the summed squared error is bit-identical (tested by
 * tests/test_tuning_episode.py).  Per tick k = 0..n-1, starting from the counts c(0) the
 * caller read after Plant.reset:
 *
 *   tgt     = target[k]                                    (rad, precomputed by the caller)
 *   q_j     = c_j / cpr_j                                  (double division)
 *   duty    = bk_ctrl_step(rint(tgt·2^16), rint(q·2^16))    (Q16.16 in and out; rint is
 *                                                            round-half-even, as np.round)
 *   qfrc_applied[0..5] = torque[k]   (if torque != NULL: the disturbance, N·m)
 *   v_j     = (V_bus · clip(duty_j·2^-16, −1, 1)) · mask_j  (mask = 1: enable 0x3F;
 *                                                            as sim/plant.py voltages_for)
 *   ctrl := v;  mj_step × substeps                           (as sim/plant.py advance)
 *   c_j     = int32(floor(q_j · cpr_j))                      (as sim/sensors.py, no noise)
 *   e_j     = tgt_j − c_j / cpr_j;  se += ((e_0² + e_1²) + …) + e_5²   (left to right)
 *   t_k     = (double)(k + 1) · ts      (s: the time of the reading, after tick k's step)
 *   ita    += t_k · (((|e_0| + |e_1|) + …) + |e_5|)                 (left to right)
 *
 * se (rad²) is the eq. 13 numerator; ita (rad·s) times ts is the ITAE integral
 * Σ_k t_k·|e_j(k)|·Ts of beearm.tuning's "itae" criterion (ita_out may be NULL).
 *
 * The model and data are the Python Plant's own (mjModel and mjData pointers from the bindings'
 * _address), so nothing about the plant is duplicated here; the controller state and
 * table are NativeCtrl's buffers, built by the same libbeearm.so this library links.
 * Units: rad, N·m, V; Q16.16 for the controller's signals.  Limits: the caller resets the
 * plant and the controller; out-of-range angles wrap like the 32-bit counter registers
 * (a NaN state reads as count 0, as numpy's cast does on x86-64).
 *
 * Why it exists: the same episode stepped from Python costs ~170 µs per tick in the
 * interpreter; here it costs the MuJoCo step and the tick.
 * Build: gcc -O2 -fPIC -ffp-contract=off (no fused multiply-add: the sums must round
 * exactly as numpy's separate multiply and add do).
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include <mujoco/mujoco.h>

#include "beearm/ctrl.h"

#define NJ 6

int bk_episode_abi(void);
int bk_episode(const mjModel *m, mjData *d, int substeps, double vbus, const double cpr[NJ],
               bk_ctrl_state_t *s, const bk_table_t *t, size_t n, const double *target,
               const double *torque, const int32_t counts0[NJ], double ts, double *se_out,
               double *ita_out);

/* A version the binding checks, so a stale library is never called with a new layout
 * (2: the ts argument and the ITAE accumulator). */
int bk_episode_abi(void) { return 2; }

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
               bk_ctrl_state_t *s, const bk_table_t *t, size_t n, const double *target,
               const double *torque, const int32_t counts0[NJ], double ts, double *se_out,
               double *ita_out)
{
    if (!m || !d || !s || !t || !target || !counts0 || !se_out || substeps < 1 || m->nu != NJ || m->nv < NJ ||
        !(ts > 0.0 && ts < 1.0))
        return -1;
    int32_t counts[NJ], tq[NJ], mq[NJ], duty[NJ];
    for (int j = 0; j < NJ; j++) counts[j] = counts0[j];
    double se = 0.0, ita = 0.0;
    for (size_t k = 0; k < n; k++) {
        const double *tgt = &target[k * NJ];
        for (int j = 0; j < NJ; j++) {
            tq[j] = q16_of(tgt[j]);
            mq[j] = q16_of((double)counts[j] / cpr[j]);
        }
        bk_ctrl_step(s, t, tq, mq, duty);
        if (torque)
            for (int j = 0; j < NJ; j++) d->qfrc_applied[j] = torque[k * NJ + (size_t)j];
        for (int j = 0; j < NJ; j++) {
            double u = (double)duty[j] / 65536.0;
            u = u > 1.0 ? 1.0 : (u < -1.0 ? -1.0 : u);
            d->ctrl[j] = vbus * u * 1.0;
        }
        for (int i = 0; i < substeps; i++) mj_step(m, d);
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
    *se_out = se;
    if (ita_out) *ita_out = ita;
    return 0;
}
