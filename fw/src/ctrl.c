/* Six-joint control tick (see beearm/ctrl.h for the math; twin: host/beearm/control/ctrl.py).
 * Bounds: |e - e_prev| < 2^32 in int64, times rate <= 10^5 < 2^17 (ts_ns >= BK_TABLE_TS_NS_MIN):
 * < 2^49, then saturated.  rate = t->rate_hz, derived once per table by bk_table_rate_hz
 * (uint32: 1e9 + ts_ns/2 < 2^32 for every uint32 ts_ns): the tick does no division.  Even an
 * unvalidated ts_ns >= 1 (bk_ctrl_table_build) gives rate <= 10^9 < 2^30: < 2^62, no overflow. */
#include "beearm/ctrl.h"

#include <string.h>

void bk_ctrl_reset(bk_ctrl_state_t *s)
{
    memset(s, 0, sizeof *s);
}

/* Joint j's controller on this tick's gains s->gains[j]. */
static inline int32_t joint_step(bk_ctrl_state_t *s, const bk_table_t *t, int j, int32_t tj,
                                 int32_t mj, const bk_ctrl_ff_t *ff)
{
    const bk_fopid_params_t *p = &t->ctrl[j];
    if (p->d_source != BK_D_SOURCE_ERROR) { /* D sees the measurement: start it at rest */
        tj = bk_sub_sat32(tj, s->origin[j]);
        mj = bk_sub_sat32(mj, s->origin[j]);
    }
    return bk_fopid_step(&s->joint[j], p, tj, mj, ff->dq_ref[j], ff->u[j], s->gains[j]);
}

void bk_ctrl_step(bk_ctrl_state_t *s, const bk_table_t *t, const int32_t target[BK_CTRL_JOINTS],
                  const int32_t measured[BK_CTRL_JOINTS], const bk_ctrl_ff_t *ff,
                  int32_t duty[BK_CTRL_JOINTS])
{
    if (t->kind != BK_TABLE_KIND_PID && t->kind != BK_TABLE_KIND_FUZZY_PID &&
        t->kind != BK_TABLE_KIND_FOPID) {
        /* Not a parsed table (e.g. the zeroed result of a rejected image): safe state. */
        for (int j = 0; j < BK_CTRL_JOINTS; j++)
            duty[j] = 0;
        return;
    }
    static const bk_ctrl_ff_t none; /* ff == NULL: no feedforward, q̇_ref = 0 */
    if (!ff)
        ff = &none;
    const int scheduled = t->kind == BK_TABLE_KIND_FUZZY_PID || t->kind == BK_TABLE_KIND_FOPID;
    const int64_t rate = t->rate_hz; /* round(1e9 / ts_ns), derived when the table was parsed */
    if (!s->primed) {
        /* First tick after reset, once here rather than tested per joint every tick:
         * e_prev = e makes ė = sat((e - e) * rate) = 0, and the shifted joints' origin is
         * this measurement (the same state and outputs as testing primed in the loop). */
        for (int j = 0; j < BK_CTRL_JOINTS; j++) {
            if (scheduled)
                s->e_prev[j] = bk_sub_sat32(target[j], measured[j]);
            if (t->ctrl[j].d_source != BK_D_SOURCE_ERROR)
                s->origin[j] = measured[j];
        }
        s->primed = 1;
    }
    /* The kind is tested once, not per joint: one loop per case, the joint's FOPID/PID
     * step shared (joint_step). */
    if (scheduled) {
        for (int j = 0; j < BK_CTRL_JOINTS; j++) {
            const int32_t e = bk_sub_sat32(target[j], measured[j]);
            const int32_t de = bk_sat32(((int64_t)e - s->e_prev[j]) * rate);
            s->e_prev[j] = e;
            bk_fuzzy_schedule(&t->fuzzy[j], e, de, s->gains[j]);
            duty[j] = joint_step(s, t, j, target[j], measured[j], ff);
        }
    } else {
        for (int j = 0; j < BK_CTRL_JOINTS; j++) {
            const bk_fopid_params_t *p = &t->ctrl[j];
            s->gains[j][BK_GAIN_KP] = p->kp;
            s->gains[j][BK_GAIN_KI] = p->ki;
            s->gains[j][BK_GAIN_KD] = p->kd;
            duty[j] = joint_step(s, t, j, target[j], measured[j], ff);
        }
    }
}
