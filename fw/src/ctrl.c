/* Six-joint control tick (see beearm/ctrl.h for the math; twin: host/beearm/control/ctrl.py).
 * Bounds: e - e_prev < 2^32 in int64, times rate <= 10^5 < 2^17: < 2^49, then saturated;
 * 1e9 + ts_ns/2 < 2^32 for ts_ns <= BK_TABLE_TS_NS_MAX (uint32 division, once per tick). */
#include "beearm/ctrl.h"

#include <string.h>

void bk_ctrl_reset(bk_ctrl_state_t *s)
{
    memset(s, 0, sizeof *s);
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
    /* ts_ns >= BK_TABLE_TS_NS_MIN > 0 after validation; guard anyway (a zeroed table). */
    const int64_t rate = t->ts_ns ? (int64_t)((1000000000u + t->ts_ns / 2u) / t->ts_ns) : 0;
    for (int j = 0; j < BK_CTRL_JOINTS; j++) {
        const bk_fopid_params_t *p = &t->ctrl[j];
        int32_t *g = s->gains[j];
        if (scheduled) {
            const int32_t e = bk_sub_sat32(target[j], measured[j]);
            const int32_t de = s->primed ? bk_sat32(((int64_t)e - s->e_prev[j]) * rate) : 0;
            s->e_prev[j] = e;
            bk_fuzzy_schedule(&t->fuzzy[j], e, de, g);
        } else {
            g[BK_GAIN_KP] = p->kp;
            g[BK_GAIN_KI] = p->ki;
            g[BK_GAIN_KD] = p->kd;
        }
        int32_t tj = target[j], mj = measured[j];
        if (p->d_source != BK_D_SOURCE_ERROR) { /* D sees the measurement: start it at rest */
            if (!s->primed)
                s->origin[j] = measured[j];
            tj = bk_sub_sat32(tj, s->origin[j]);
            mj = bk_sub_sat32(mj, s->origin[j]);
        }
        duty[j] = bk_fopid_step(&s->joint[j], p, tj, mj, ff->dq_ref[j], ff->u[j], g);
    }
    s->primed = 1;
}
