/* Fractional operators and the FOPID/PID joint controller: integer-order exactness,
 * anti-windup, gain changes that leave every state untouched, validation reason codes,
 * and a full-range sweep (extreme coefficients, gains and inputs) whose only purpose is
 * to let the sanitize build prove there is no undefined behaviour on any path.
 * Bit-exactness against host/fracop.py / host/fopid.py: tests/test_control.py. */
#include <stdint.h>
#include <string.h>

#include "beearm/fopid.h"
#include "check.h"

static uint64_t rng = 0x9e3779b97f4a7c15u;
static uint32_t rnd(void)
{
    rng = rng * 6364136223846793005u + 1442695040888963407u;
    return (uint32_t)(rng >> 32);
}
static int32_t rnd_i32(void)
{
    uint32_t u = rnd();
    switch (u & 7u) {
        case 0: return INT32_MIN;
        case 1: return INT32_MAX;
        default: return (int32_t)(rnd() ^ (u << 16)); /* conversion of uint32: defined in gcc */
    }
}

/* Integer-order operators at Ts = 1 ms (the constants host/fracop.py:design produces). */
static bk_fracop_coef_t tustin_1ms(void)
{
    return (bk_fracop_coef_t){
        .kind = BK_FRACOP_INTEGRAL, .order = BK_ONE_SIG, .gain_m = 1099511628, .gain_shift = 25};
}
static bk_fracop_coef_t bdf2_1ms(void)
{
    return (bk_fracop_coef_t){
        .kind = BK_FRACOP_DERIVATIVE, .order = BK_ONE_SIG, .gain_m = 2097152000, .gain_shift = 30};
}

static bk_fopid_params_t pid_params(void)
{
    bk_fopid_params_t p = {.integral = tustin_1ms(),
                           .derivative = bdf2_1ms(),
                           .kp = 2 * BK_ONE_SIG,
                           .ki = BK_ONE_SIG,
                           .kd = BK_ONE_SIG / 10,
                           .d_alpha = BK_ONE_COEF,
                           .d_source = 0,
                           .u_min = -BK_DUTY_FULL,
                           .u_max = BK_DUTY_FULL};
    return p;
}

static void test_integer_orders(void)
{
    bk_fracop_state_t s;
    bk_fracop_coef_t c = tustin_1ms();
    CHECK_EQ_INT(bk_fracop_validate(&c, BK_FRACOP_INTEGRAL), BK_FOPID_OK);
    bk_fracop_reset(&s);
    int32_t y = 0;
    for (int k = 0; k < 1000; k++)
        y = bk_fracop_step(&s, &c, BK_ONE_SIG, 0);
    CHECK_NEAR(y / 65536.0, 0.9995, 2.0 / 65536); /* Tustin after k = 999: (k + 1/2) Ts */

    bk_fracop_coef_t d = bdf2_1ms();
    CHECK_EQ_INT(bk_fracop_validate(&d, BK_FRACOP_DERIVATIVE), BK_FOPID_OK);
    bk_fracop_reset(&s);
    for (int k = 0; k < 100; k++)
        y = bk_fracop_step(&s, &d, k * 655, 0); /* ramp of 0.01 rad/ms = 9.99 rad/s */
    CHECK_EQ_INT(y, 655 * 1000);
}

static void test_anti_windup(void)
{
    bk_fopid_params_t p = pid_params();
    p.kp = BK_ONE_SIG / 2;
    p.ki = 50 * BK_ONE_SIG;
    p.u_max = BK_DUTY_FULL / 2;
    bk_fopid_state_t s;
    bk_fopid_reset(&s);
    const int32_t g[3] = {p.kp, p.ki, 0};
    int32_t u = 0;
    for (int k = 0; k < 5000; k++) /* e = 1 rad for 5 s: Kp e alone exceeds u_max */
        u = bk_fopid_step(&s, &p, BK_ONE_SIG, 0, 0, 0, g);
    CHECK_EQ_INT(u, p.u_max);
    CHECK_EQ_INT(s.sat, 1);
    /* Clamped: the integral stayed at its first-sample value (Ts/2 * e). */
    CHECK(s.integral.acc <= ((int64_t)1 << 40) / 1000);
    /* Error reverses: the output leaves the limit at once (no wound-up integral). */
    u = bk_fopid_step(&s, &p, -BK_ONE_SIG / 4, 0, 0, 0, g);
    CHECK(u < 0);
}

static void test_gain_changes_leave_states(void)
{
    bk_fopid_params_t p = pid_params();
    p.u_min = -BK_DUTY_FULL;
    p.u_max = BK_DUTY_FULL;
    bk_fopid_state_t a, b;
    bk_fopid_reset(&a);
    bk_fopid_reset(&b);
    const int32_t g_fixed[3] = {BK_ONE_SIG / 64, BK_ONE_SIG / 64, BK_ONE_SIG / 4096};
    for (int k = 0; k < 2000; k++) {
        int32_t g_sched[3] = {(int32_t)(rnd() % 1024u), (int32_t)(rnd() % 1024u),
                              (int32_t)(rnd() % 8u)};
        /* |e| <= 0.25 rad, |de/dt| <= 250 rad/s: Kd D stays far from the output limit. */
        int32_t target = (int32_t)(rnd() % 16384u) - 8192,
                measured = (int32_t)(rnd() % 16384u) - 8192;
        (void)bk_fopid_step(&a, &p, target, measured, 0, 0, g_fixed);
        (void)bk_fopid_step(&b, &p, target, measured, 0, 0, g_sched);
        CHECK_EQ_INT(a.sat, 0);
        CHECK_EQ_INT(b.sat, 0);
    }
    CHECK(memcmp(&a.integral, &b.integral, sizeof a.integral) == 0);
    CHECK(memcmp(&a.derivative, &b.derivative, sizeof a.derivative) == 0);
    CHECK(a.d_filt == b.d_filt);
}

static void test_validation(void)
{
    bk_fopid_params_t p = pid_params(), q;
    CHECK_EQ_INT(bk_fopid_validate(&p), BK_FOPID_OK);
    q = p;
    q.integral.kind = BK_FRACOP_DERIVATIVE;
    CHECK_EQ_INT(bk_fopid_validate(&q), BK_FOPID_E_KIND);
    q = p;
    q.integral.order = 3 * BK_ONE_SIG;
    CHECK_EQ_INT(bk_fopid_validate(&q), BK_FOPID_E_ORDER);
    q = p;
    q.integral.order = BK_ONE_SIG / 2; /* fractional order with zero sections */
    CHECK_EQ_INT(bk_fopid_validate(&q), BK_FOPID_E_ORDER);
    q = p;
    q.derivative.n_sections = BK_FRAC_MAX_SECTIONS + 1;
    CHECK_EQ_INT(bk_fopid_validate(&q), BK_FOPID_E_SECTIONS);
    q = p;
    q.derivative.b0[3] = 1; /* unused slot not zero */
    CHECK_EQ_INT(bk_fopid_validate(&q), BK_FOPID_E_COEF);
    q = p;
    q.derivative.order = BK_ONE_SIG / 2;
    q.derivative.n_sections = 1;
    q.derivative.b0[0] = BK_ONE_COEF;
    q.derivative.a1[0] = -BK_ONE_COEF; /* pole at z = 1 */
    CHECK_EQ_INT(bk_fopid_validate(&q), BK_FOPID_E_UNSTABLE);
    q.derivative.a1[0] = -BK_ONE_COEF + 1;
    CHECK_EQ_INT(bk_fopid_validate(&q), BK_FOPID_OK);
    q.derivative.b1[0] = BK_ONE_COEF + 1;
    CHECK_EQ_INT(bk_fopid_validate(&q), BK_FOPID_E_COEF);
    q = p;
    q.integral.gain_shift = 63;
    CHECK_EQ_INT(bk_fopid_validate(&q), BK_FOPID_E_GAIN);
    q = p;
    q.integral.gain_m = 0;
    CHECK_EQ_INT(bk_fopid_validate(&q), BK_FOPID_E_GAIN);
    q = p;
    q.ki = -1;
    CHECK_EQ_INT(bk_fopid_validate(&q), BK_FOPID_E_FIXED_GAIN);
    q = p;
    q.d_alpha = 0;
    CHECK_EQ_INT(bk_fopid_validate(&q), BK_FOPID_E_ALPHA);
    q = p;
    q.d_source = 3;
    CHECK_EQ_INT(bk_fopid_validate(&q), BK_FOPID_E_FLAG);
    q = p;
    q.u_min = q.u_max;
    CHECK_EQ_INT(bk_fopid_validate(&q), BK_FOPID_E_LIMITS);
    q = p;
    q.u_max = BK_DUTY_FULL + 1;
    CHECK_EQ_INT(bk_fopid_validate(&q), BK_FOPID_E_LIMITS);
    q = p;
    q.i_band = -1;
    CHECK_EQ_INT(bk_fopid_validate(&q), BK_FOPID_E_I_BAND);
    q.i_band = BK_I_BAND_MAX + 1;
    CHECK_EQ_INT(bk_fopid_validate(&q), BK_FOPID_E_I_BAND);
    q.i_band = BK_I_BAND_MAX;
    CHECK_EQ_INT(bk_fopid_validate(&q), BK_FOPID_OK);
}

/* Integral separation: outside |e| <= i_band the integrator holds (lambda = 1), inside
 * (the boundary included) it integrates; i_band = 0 integrates always. */
static void test_integral_separation(void)
{
    bk_fopid_params_t p = pid_params();
    p.kp = 0;
    p.kd = 0;
    p.i_band = BK_ONE_SIG / 50; /* 0.02 rad */
    const int32_t g[3] = {0, BK_ONE_SIG, 0};
    bk_fopid_state_t s, s0;
    bk_fopid_reset(&s);
    bk_fopid_reset(&s0);
    bk_fopid_params_t p0 = p;
    p0.i_band = 0;
    for (int k = 0; k < 100; k++) { /* e = 0.1 rad: outside the band */
        CHECK_EQ_INT(bk_fopid_step(&s, &p, BK_ONE_SIG / 10, 0, 0, 0, g), 0);
        (void)bk_fopid_step(&s0, &p0, BK_ONE_SIG / 10, 0, 0, 0, g);
    }
    CHECK(s.integral.acc == 0);
    CHECK(s0.integral.acc > 0);
    int32_t u = 0;
    for (int k = 0; k < 100; k++) /* |e| = i_band exactly: inside */
        u = bk_fopid_step(&s, &p, -p.i_band, 0, 0, 0, g);
    CHECK(u < 0);
    /* one LSB outside: the Tustin integrator adds its half step of the previous input,
     * then holds */
    (void)bk_fopid_step(&s, &p, -p.i_band - 1, 0, 0, 0, g);
    const int64_t held = s.integral.acc;
    (void)bk_fopid_step(&s, &p, -p.i_band - 1, 0, 0, 0, g);
    CHECK(s.integral.acc == held);
}

/* Extreme-but-valid coefficients and gains, full-range inputs: any UB aborts under UBSan. */
static void test_full_range_sweep(void)
{
    bk_fopid_params_t p = pid_params();
    for (int variant = 0; variant < 4; variant++) {
        bk_fracop_coef_t *ops[2] = {&p.integral, &p.derivative};
        for (int o = 0; o < 2; o++) {
            bk_fracop_coef_t *c = ops[o];
            c->order = BK_ONE_SIG / 2;
            c->n_sections = BK_FRAC_MAX_SECTIONS;
            c->gain_m = INT32_MAX;
            c->gain_shift = variant & 1 ? BK_FRAC_SHIFT_MIN : BK_FRAC_SHIFT_MAX;
            for (int i = 0; i < BK_FRAC_MAX_SECTIONS; i++) {
                int32_t sgn = (rnd() & 1u) ? 1 : -1;
                c->b0[i] = sgn * BK_ONE_COEF;
                c->b1[i] = -sgn * BK_ONE_COEF;
                c->a1[i] = (variant & 2 ? -1 : 1) * (BK_ONE_COEF - 1);
            }
        }
        p.d_alpha = variant & 1 ? 1 : BK_ONE_COEF;
        p.d_source = variant % 3;
        p.i_band = variant & 2 ? BK_I_BAND_MAX : 0;
        CHECK_EQ_INT(bk_fopid_validate(&p), BK_FOPID_OK);
        bk_fopid_state_t s;
        bk_fopid_reset(&s);
        int32_t lo = INT32_MAX, hi = INT32_MIN;
        for (int k = 0; k < 20000; k++) {
            int32_t g[3] = {rnd_i32(), rnd_i32(), rnd_i32()};
            int32_t u = bk_fopid_step(&s, &p, rnd_i32(), rnd_i32(), rnd_i32(), rnd_i32(), g);
            lo = u < lo ? u : lo;
            hi = u > hi ? u : hi;
        }
        CHECK(lo >= p.u_min && hi <= p.u_max);
    }
}

int main(void)
{
    test_integer_orders();
    test_anti_windup();
    test_gain_changes_leave_states();
    test_validation();
    test_integral_separation();
    test_full_range_sweep();
    return check_summary();
}
