/* Fixed-point primitives of the control law (bit-exact twin: host/beearm/fixedpoint.py).
 *
 * Formats (value = raw * 2^-FRAC, constants in the generated beearm/gen/qformat.h):
 *   Q16.16 int32  signals in joint units (rad, rad/s), gains Kp/Ki/Kd, duty (±1.0 = full)
 *   Q2.30  int32  coefficients, derivative low-pass alpha            range [-2, 2)
 *   Q8.24  int32  fractional-operator section states                 range ±128
 *   Q23.40 int64  fractional integrator accumulator                  range ±8.4e6
 *   int64         every product/sum before narrowing (bounds stated at each use)
 *
 * Rounding: every right shift that drops bits rounds HALF UP (towards +inf on ties),
 * computed as floor(v/2^s) + bit(s-1) of v, which cannot overflow.  Narrowing saturates.
 *
 * No undefined behaviour: signed products are formed in int64 from int32 operands (exact);
 * scaling up by 2^s is a multiplication on a value whose range is known; right shifts of
 * negative values are written ~(~v >> s), which is defined and equals floor(v / 2^s)
 * (gcc and clang compile it to one arithmetic shift); shift counts are in [0, 62].
 * Checked by the sanitize build (-fsanitize=undefined) of fw/tests/test_fixed.c.
 */
#ifndef BEEARM_FIXED_H
#define BEEARM_FIXED_H

#include <stdint.h>

#include "beearm/gen/qformat.h"

/* floor(v / 2^s) for 0 <= s <= 62. */
static inline int64_t bk_shr_floor64(int64_t v, unsigned s)
{
    return v >= 0 ? (v >> s) : ~(~v >> s);
}

/* Round-half-up of v / 2^s for 1 <= s <= 62, valid for every int64 v. */
static inline int64_t bk_round_shr64(int64_t v, unsigned s)
{
    return bk_shr_floor64(v, s) + (int64_t)(((uint64_t)v >> (s - 1u)) & 1u);
}

static inline int32_t bk_sat32(int64_t v)
{
    return v > INT32_MAX ? INT32_MAX : v < INT32_MIN ? INT32_MIN : (int32_t)v;
}

static inline int64_t bk_clamp64(int64_t v, int64_t lo, int64_t hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

static inline int32_t bk_clamp32(int32_t v, int32_t lo, int32_t hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

static inline int32_t bk_add_sat32(int32_t a, int32_t b)
{
    return bk_sat32((int64_t)a + b);
}

static inline int32_t bk_sub_sat32(int32_t a, int32_t b)
{
    return bk_sat32((int64_t)a - b);
}

static inline int32_t bk_neg_sat32(int32_t a)
{
    return bk_sat32(-(int64_t)a);
}

/* Q16.16 x Q16.16 -> Q16.16 (|product| < 2^62). */
static inline int32_t bk_mul_q16(int32_t a, int32_t b)
{
    return bk_sat32(bk_round_shr64((int64_t)a * b, BK_SIG_FRAC));
}

/* x (any Qm.n) x Q2.30 coefficient -> same Qm.n (|product| < 2^62). */
static inline int32_t bk_mul_q30(int32_t x, int32_t c)
{
    return bk_sat32(bk_round_shr64((int64_t)x * c, BK_COEF_FRAC));
}

/* v * 2^s saturated to int32, 0 <= s <= 31 (the defined form of v << s). */
static inline int32_t bk_shl_sat32(int32_t v, unsigned s)
{
    return bk_sat32((int64_t)v * ((int64_t)1 << s));
}

/* Round-half-up of n / d for d > 0 and |n| <= 2^61 (floor((2n + d) / (2d))). */
static inline int64_t bk_div_round_s64(int64_t n, int64_t d)
{
    int64_t num = 2 * n + d, den = 2 * d;
    int64_t q = num / den; /* C truncates toward zero; correct to floor below */
    if ((num % den != 0) && (num < 0))
        q -= 1;
    return q;
}

static inline int32_t bk_sign64(int64_t v)
{
    return (v > 0) - (v < 0);
}

#endif
