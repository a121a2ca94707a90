/* Fractional operators s^q in fixed point (bit-exact twin: host/fracop.py:step).
 *
 * Math (docs/control.md has the derivation and the measured accuracy):
 *   D^mu x      ~ K * BDF2( H_f(x) ),    f = mu - 1,     mu     in [0.05, 1.95]
 *   D^-lambda x ~ K * TUSTIN( H_f(x) ),  f = 1 - lambda, lambda in [0.05, 1.95]
 *   H_f(s) = prod_k (s + wz_k)/(s + wp_k): Oustaloup's recursive distribution of N
 *   zero/pole pairs over [wb, wh] (default 0.05 rad/s .. 2/Ts), each pair discretised by
 *   the bilinear transform and scaled to peak gain 1 (so in-band signals keep their size
 *   inside the cascade); BDF2 = (3 - 4 z^-1 + z^-2)/(2 Ts) (second-order backward
 *   difference: half the phase error of a plain backward difference is gone at 1 kHz),
 *   TUSTIN = (Ts/2)(1 + z^-1)/(1 - z^-1) (exact -90 degrees).  K, 1/(2Ts) or Ts/2 and the
 *   format change are one mantissa/shift gain.
 * Units: x Q16.16 (joint units), output Q16.16 (joint units * s^-q).
 *
 * Fixed point, per sample (bounds make every int64 sum overflow-free):
 *   v0 = sat32(x * 2^8)                                    Q16.16 -> Q8.24
 *   section i: acc = b0 v + b1 z[i] - a1 z[i+1] + r[i]     |.| <= 3 * 2^61 + 2^29 < 2^63
 *              y = round(acc / 2^30) (sat32), r[i] = acc - y 2^30 (first-order error
 *              feedback: the rounding error is DC-free, no dead band near poles at z ~ 1)
 *   derivative: d = clamp32(3 v - 4 v1 + v2);  out = sat32(round(d * m / 2^sh))   < 2^62
 *   integral:   inc = round((v + v1) * m / 2^sh)                                   < 2^63
 *               acc += inc unless sign(inc) == block (anti-windup), clamped to the
 *               Q16.16 range in Q23.40; out = round(acc / 2^24)
 * Limits: |x| <= 128 (section state range), outputs saturate to Q16.16.
 */
#include "beearm/fopid.h"

#define ACC_MAX ((int64_t)INT32_MAX * ((int64_t)1 << (BK_INTEG_FRAC - BK_SIG_FRAC)))

static int coef_magnitude_ok(int32_t c, int32_t limit_inclusive)
{
    return c >= -limit_inclusive && c <= limit_inclusive;
}

bk_fopid_status_t bk_fracop_validate(const bk_fracop_coef_t *c, int32_t kind)
{
    if (c->kind != kind || (kind != BK_FRACOP_INTEGRAL && kind != BK_FRACOP_DERIVATIVE))
        return BK_FOPID_E_KIND;
    if (c->n_sections < 0 || c->n_sections > BK_FRAC_MAX_SECTIONS)
        return BK_FOPID_E_SECTIONS;
    if (c->order < BK_ORDER_MIN || c->order > BK_ORDER_MAX)
        return BK_FOPID_E_ORDER;
    if ((c->n_sections == 0) != (c->order == BK_ONE_SIG))
        return BK_FOPID_E_ORDER;
    if (c->gain_m <= 0 || c->gain_shift < BK_FRAC_SHIFT_MIN || c->gain_shift > BK_FRAC_SHIFT_MAX)
        return BK_FOPID_E_GAIN;
    for (int32_t i = 0; i < BK_FRAC_MAX_SECTIONS; i++) {
        if (i >= c->n_sections) {
            if (c->b0[i] != 0 || c->b1[i] != 0 || c->a1[i] != 0)
                return BK_FOPID_E_COEF;
            continue;
        }
        if (!coef_magnitude_ok(c->b0[i], BK_ONE_COEF) || !coef_magnitude_ok(c->b1[i], BK_ONE_COEF))
            return BK_FOPID_E_COEF;
        if (!coef_magnitude_ok(c->a1[i], BK_ONE_COEF - 1))
            return BK_FOPID_E_UNSTABLE;
    }
    return BK_FOPID_OK;
}

void bk_fracop_reset(bk_fracop_state_t *s)
{
    *s = (bk_fracop_state_t){0};
}

int32_t bk_fracop_step(bk_fracop_state_t *s, const bk_fracop_coef_t *c, int32_t x, int32_t block)
{
    const int32_t n = c->n_sections;
    int32_t v = bk_shl_sat32(x, BK_SEC_FRAC - BK_SIG_FRAC);
    for (int32_t i = 0; i < n; i++) {
        int64_t acc = (int64_t)c->b0[i] * v + (int64_t)c->b1[i] * s->z[i] -
                      (int64_t)c->a1[i] * s->z[i + 1] + s->r[i];
        int64_t y = bk_round_shr64(acc, BK_COEF_FRAC);
        int32_t ys = bk_sat32(y);
        /* Saturated: drop the residue (it no longer describes a rounding error). */
        s->r[i] = ys == y ? (int32_t)(acc - y * ((int64_t)1 << BK_COEF_FRAC)) : 0;
        s->z[i] = v;
        v = ys;
    }
    const int32_t v1 = s->z[n];
    s->z[n] = v;
    if (c->kind == BK_FRACOP_DERIVATIVE) {
        int64_t d = 3 * (int64_t)v - 4 * (int64_t)v1 + s->v2;
        s->v2 = v1;
        d = bk_clamp64(d, INT32_MIN, INT32_MAX);
        return bk_sat32(bk_round_shr64(d * c->gain_m, (unsigned)c->gain_shift));
    }
    int64_t inc = bk_round_shr64(((int64_t)v + v1) * c->gain_m, (unsigned)c->gain_shift);
    if (block == 0 || bk_sign64(inc) != block)
        s->acc = bk_clamp64(s->acc + inc, -ACC_MAX, ACC_MAX);
    return bk_sat32(bk_round_shr64(s->acc, BK_INTEG_FRAC - BK_SIG_FRAC));
}
