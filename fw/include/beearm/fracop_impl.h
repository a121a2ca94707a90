/* Internal: the fractional operators' per-sample recipe as static inline functions, so the
 * joint controller (fopid.c) runs them without call overhead and with the operator kind
 * known at compile time.  Public entry: bk_fracop_step (fracop.c).  Math, formats and
 * bounds: fw/src/fracop.c; bit-exact twin: host/beearm/control/fracop.py:step. */
#ifndef BEEARM_FRACOP_IMPL_H
#define BEEARM_FRACOP_IMPL_H

#include "beearm/fopid.h"

#define BK_FRAC_ACC_MAX ((int64_t)INT32_MAX * ((int64_t)1 << (BK_INTEG_FRAC - BK_SIG_FRAC)))
#define BK_FRAC_HALF ((int64_t)1 << (BK_COEF_FRAC - 1))
#define BK_FRAC_MASK (((uint64_t)1 << BK_COEF_FRAC) - 1u)

/* The cascade H_f: returns this sample's output v (Q8.24) and the previous one in *v1. */
static inline int32_t bk_frac_sections(bk_fracop_state_t *restrict s,
                                       const bk_fracop_coef_t *restrict c, int32_t x, int32_t *v1)
{
    const int32_t n = c->n_sections;
    int32_t v = bk_shl_sat32(x, BK_SEC_FRAC - BK_SIG_FRAC);
    int32_t x1 = s->z[0];
    for (int32_t i = 0; i < n; i++) {
        const int32_t y1 = s->z[i + 1];
        /* t = acc + 2^29, |acc| < 3 * 2^61 + 2^29: no overflow; y = round(acc / 2^30) */
        const int64_t t = (int64_t)c->b0[i] * v + (int64_t)c->b1[i] * x1 - (int64_t)c->a1[i] * y1 +
                          s->r[i] + BK_FRAC_HALF;
        const int64_t y = bk_shr_floor64(t, BK_COEF_FRAC);
        const int32_t ys = bk_sat32(y);
        /* residue acc - y 2^30 = (t mod 2^30) - 2^29 in [-2^29, 2^29); dropped when the
         * output saturated (it no longer describes a rounding error) */
        const int32_t res = (int32_t)((uint64_t)t & BK_FRAC_MASK) - (int32_t)BK_FRAC_HALF;
        s->r[i] = ys == y ? res : 0;
        s->z[i] = v;
        x1 = y1;
        v = ys;
    }
    *v1 = x1; /* z[n] before this sample */
    s->z[n] = v;
    return v;
}

static inline int32_t bk_frac_derivative(bk_fracop_state_t *restrict s,
                                         const bk_fracop_coef_t *restrict c, int32_t x)
{
    int32_t v1;
    const int32_t v = bk_frac_sections(s, c, x, &v1);
    int64_t d = 3 * (int64_t)v - 4 * (int64_t)v1 + s->v2;
    s->v2 = v1;
    d = bk_clamp64(d, INT32_MIN, INT32_MAX);
    return bk_sat32(bk_round_shr64(d * c->gain_m, (unsigned)c->gain_shift)); /* < 2^62 */
}

static inline int32_t bk_frac_integral(bk_fracop_state_t *restrict s,
                                       const bk_fracop_coef_t *restrict c, int32_t x, int32_t block)
{
    int32_t v1;
    const int32_t v = bk_frac_sections(s, c, x, &v1);
    /* (v + v1) * m < 2^32 * 2^31 = 2^63 */
    const int64_t inc = bk_round_shr64(((int64_t)v + v1) * c->gain_m, (unsigned)c->gain_shift);
    if (block == 0 || bk_sign64(inc) != block)
        s->acc = bk_clamp64(s->acc + inc, -BK_FRAC_ACC_MAX, BK_FRAC_ACC_MAX);
    /* |acc| <= INT32_MAX * 2^24 (bit 23 clear at the bound): the result fits int32 */
    return (int32_t)bk_round_shr64(s->acc, BK_INTEG_FRAC - BK_SIG_FRAC);
}

#endif
