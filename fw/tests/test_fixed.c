/* Fixed-point primitives: known values, rounding rule, saturation, and the full-range
 * extremes (INT64_MIN/MAX, INT32_MIN/MAX, shift 1 and 62) that would trip the
 * sanitize build's -fsanitize=undefined if any formulation had undefined behaviour.
 * Bit-exactness against host/fixedpoint.py on 10^5 random vectors: tests/test_control.py. */
#include <stdint.h>

#include "beearm/fixed.h"
#include "check.h"

static void test_round_shift(void)
{
    CHECK_EQ_INT(bk_round_shr64(5, 1), 3); /* 2.5 -> 3: half up */
    CHECK_EQ_INT(bk_round_shr64(-5, 1), -2); /* -2.5 -> -2: half up, not away from zero */
    CHECK_EQ_INT(bk_round_shr64(-6, 2), -1); /* -1.5 -> -1 */
    CHECK_EQ_INT(bk_round_shr64(-7, 2), -2); /* -1.75 -> -2 */
    CHECK_EQ_INT(bk_shr_floor64(-1, 62), -1);
    CHECK_EQ_INT(bk_shr_floor64(-5, 1), -3);
    CHECK_EQ_INT(bk_round_shr64(INT64_MAX, 1), (int64_t)1 << 62);
    CHECK_EQ_INT(bk_round_shr64(INT64_MIN, 1), -((int64_t)1 << 62));
    CHECK_EQ_INT(bk_round_shr64(INT64_MAX, 62), 2);
    CHECK_EQ_INT(bk_round_shr64(INT64_MIN, 62), -2);
    CHECK_EQ_INT(bk_shr_floor64(INT64_MIN, 62), -2);
    /* Exhaustive small range against the definition floor((v + 2^(s-1)) / 2^s). */
    int bad = 0;
    for (int64_t v = -4096; v <= 4096; v++)
        for (unsigned s = 1; s <= 8; s++) {
            int64_t num = v + ((int64_t)1 << (s - 1)), den = (int64_t)1 << s;
            int64_t want = num / den - ((num % den != 0) && (num < 0));
            bad += bk_round_shr64(v, s) != want;
        }
    CHECK_EQ_INT(bad, 0);
}

static void test_saturation(void)
{
    CHECK_EQ_INT(bk_sat32(INT64_MAX), INT32_MAX);
    CHECK_EQ_INT(bk_sat32(INT64_MIN), INT32_MIN);
    CHECK_EQ_INT(bk_add_sat32(INT32_MAX, 1), INT32_MAX);
    CHECK_EQ_INT(bk_sub_sat32(INT32_MIN, 1), INT32_MIN);
    CHECK_EQ_INT(bk_neg_sat32(INT32_MIN), INT32_MAX);
    CHECK_EQ_INT(bk_mul_q16(INT32_MIN, INT32_MIN), INT32_MAX);
    CHECK_EQ_INT(bk_mul_q16(INT32_MIN, INT32_MAX), INT32_MIN);
    CHECK_EQ_INT(bk_mul_q16(3 * BK_ONE_SIG, BK_ONE_SIG / 2), 3 * BK_ONE_SIG / 2);
    CHECK_EQ_INT(bk_mul_q30(INT32_MIN, INT32_MIN), INT32_MAX);
    CHECK_EQ_INT(bk_mul_q30(-3, BK_ONE_COEF / 2), -1); /* -1.5 -> -1 */
    CHECK_EQ_INT(bk_shl_sat32(INT32_MIN, 31), INT32_MIN);
    CHECK_EQ_INT(bk_shl_sat32(-1, 8), -256);
    CHECK_EQ_INT(bk_shl_sat32(1 << 23, 8), INT32_MAX);
}

static void test_division(void)
{
    CHECK_EQ_INT(bk_div_round_s64(7, 2), 4); /* 3.5 -> 4 */
    CHECK_EQ_INT(bk_div_round_s64(-7, 2), -3); /* -3.5 -> -3 */
    CHECK_EQ_INT(bk_div_round_s64(-8, 3), -3); /* -2.67 -> -3 */
    CHECK_EQ_INT(bk_div_round_s64((int64_t)1 << 61, 1), (int64_t)1 << 61);
    CHECK_EQ_INT(bk_div_round_s64(-((int64_t)1 << 61), (int64_t)1 << 61), -1);
}

int main(void)
{
    test_round_shift();
    test_saturation();
    test_division();
    return check_summary();
}
