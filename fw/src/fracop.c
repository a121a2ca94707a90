/* Fractional operators s^q in fixed point (bit-exact twin: host/beearm/control/fracop.py:step).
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
 *   (the recipe itself is in beearm/fracop_impl.h, inlined into the controller)
 *   derivative: d = clamp32(3 v - 4 v1 + v2);  out = sat32(round(d * m / 2^sh))   < 2^62
 *   integral:   inc = round((v + v1) * m / 2^sh)                                   < 2^63
 *               acc += inc unless sign(inc) == block (anti-windup), clamped to the
 *               Q16.16 range in Q23.40; out = round(acc / 2^24)
 * Limits: |x| <= 128 (section state range), outputs saturate to Q16.16.
 */
#include "beearm/fracop_impl.h"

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
    return c->kind == BK_FRACOP_DERIVATIVE ? bk_frac_derivative(s, c, x)
                                           : bk_frac_integral(s, c, x, block);
}
