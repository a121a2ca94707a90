/* One joint's FOPID (PI^lambda D^mu, paper eq. 12) / PID controller, fixed point.
 * Bit-exact twin: host/beearm/control/fopid.py:step.
 *
 *   e = sat(target - measured)                                Q16.16 rad
 *   e_i = e if i_band == 0 or |e| <= i_band, else 0             Q16.16 rad
 *   I = D^-lambda e_i   (fracop, anti-windup block, below)      Q16.16 rad s^lambda
 *   D = LP(D^mu v),  v = e (d_source ERROR) or -measured        Q16.16 rad s^-mu
 *       (MEASUREMENT; VELOCITY adds dq_ref: sat(D^mu(-measured) + dq_ref))
 *   LP: F += alpha (D - y), y = round(F / 2^30) with F in Q16.46 (y kept in the state):
 *       no dead band for small alpha (a Q16.16 state would stick once alpha (D - y) < 1 LSB)
 *   u* = round(Kp e) + round(Ki I) + round(Kd D) + u_ff  (each < 2^47 in int64, sum < 2^50;
 *        u_ff the feedforward, Q16.16 duty, any int32)
 *   u  = clamp(u*, u_min, u_max);  sat = sign of the clamp (+1 high, -1 low, 0 none)
 * Anti-windup (conditional integration): the next sample's integrator increment is
 * dropped when it has the sign block = sat * sign(Ki), i.e. when it would drive Ki*I
 * further into the limit the output is already clamped at.  Gains multiply operator
 * outputs only: a gain change (every sample under fuzzy scheduling) leaves all states
 * untouched, so scheduling never resets or corrupts the operators.
 * Integral separation (i_band, Q16.16 rad in [0, 2 rad]; Astrom & Hagglund's conditional
 * integration on the error): outside the band |e| <= i_band the integrator's input is 0,
 * so a large transient error (a set-point step while the joint is still moving) does not
 * charge I; it integrates e again once the joint is inside the band.  The operator's
 * states run on (a fractional D^-lambda keeps its memory; for lambda = 1 I holds after the
 * Tustin half step of the last in-band input).
 * i_band = 0 integrates always (the paper's structure, identical to tables before
 * version 3).  The clamp-based anti-windup above applies in both cases.
 * Limits: |e|, |measured| <= 128 rad (operator input range), gains Q16.16 any sign.
 */
#include "beearm/fracop_impl.h"

bk_fopid_status_t bk_fopid_validate(const bk_fopid_params_t *p)
{
    bk_fopid_status_t st = bk_fracop_validate(&p->integral, BK_FRACOP_INTEGRAL);
    if (st != BK_FOPID_OK)
        return st;
    st = bk_fracop_validate(&p->derivative, BK_FRACOP_DERIVATIVE);
    if (st != BK_FOPID_OK)
        return st;
    if (p->kp < 0 || p->ki < 0 || p->kd < 0)
        return BK_FOPID_E_FIXED_GAIN;
    if (p->d_alpha <= 0 || p->d_alpha > BK_ONE_COEF)
        return BK_FOPID_E_ALPHA;
    if (p->d_source < BK_D_SOURCE_ERROR || p->d_source > BK_D_SOURCE_VELOCITY)
        return BK_FOPID_E_FLAG;
    if (p->i_band < 0 || p->i_band > BK_I_BAND_MAX)
        return BK_FOPID_E_I_BAND;
    if (p->u_min < -BK_DUTY_FULL || p->u_max > BK_DUTY_FULL || p->u_min >= p->u_max)
        return BK_FOPID_E_LIMITS;
    return BK_FOPID_OK;
}

void bk_fopid_reset(bk_fopid_state_t *s)
{
    *s = (bk_fopid_state_t){0};
}

/* y_prev = round(F / 2^30) is kept in the state (it is the previous output). */
static int32_t lowpass(int64_t *state, int32_t *y_prev, int32_t x, int32_t alpha)
{
    *state += (int64_t)alpha * ((int64_t)x - *y_prev); /* |.| < 2^62, |F| stays <= ~2^61 */
    *y_prev = bk_sat32(bk_round_shr64(*state, BK_COEF_FRAC));
    return *y_prev;
}

int32_t bk_fopid_step(bk_fopid_state_t *s, const bk_fopid_params_t *p, int32_t target,
                      int32_t measured, int32_t dq_ref, int32_t u_ff, const int32_t gains[3])
{
    const int32_t kp = gains[BK_GAIN_KP], ki = gains[BK_GAIN_KI], kd = gains[BK_GAIN_KD];
    const int32_t e = bk_sub_sat32(target, measured);
    const int32_t block = s->sat * bk_sign64(ki);
    /* integral separation; i_band in [0, 2^17] so -i_band cannot overflow */
    const int32_t ib = p->i_band;
    const int32_t e_i = (ib != 0 && (e > ib || e < -ib)) ? 0 : e;
    const int32_t i_out = bk_frac_integral(&s->integral, &p->integral, e_i, block);
    const int32_t v = p->d_source != BK_D_SOURCE_ERROR ? bk_neg_sat32(measured) : e;
    int32_t d_raw = bk_frac_derivative(&s->derivative, &p->derivative, v);
    if (p->d_source == BK_D_SOURCE_VELOCITY)
        d_raw = bk_add_sat32(d_raw, dq_ref);
    const int32_t d_out = lowpass(&s->d_filt, &s->d_prev, d_raw, p->d_alpha);

    const int64_t u = bk_round_shr64((int64_t)kp * e, BK_SIG_FRAC) +
                      bk_round_shr64((int64_t)ki * i_out, BK_SIG_FRAC) +
                      bk_round_shr64((int64_t)kd * d_out, BK_SIG_FRAC) + u_ff; /* < 2^50 */
    s->sat = u > p->u_max ? 1 : u < p->u_min ? -1 : 0;
    return (int32_t)bk_clamp64(u, p->u_min, p->u_max);
}
