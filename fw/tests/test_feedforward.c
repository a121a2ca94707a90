/* Unit tests of the feedforward (fw/src/feedforward.c): the gravity torque is the gradient
 * of the potential energy (virtual work, against bk_fk's independent forward kinematics),
 * the regressor times θ is the gravity torque, the Coulomb ramp, the quantisation rule and
 * the zero table. */
#include <math.h>
#include <string.h>

#include "beearm/feedforward.h"
#include "beearm/kinematics.h"
#include "check.h"

static uint32_t lcg = 1u;
static double rnd(double lo, double hi)
{
    lcg = lcg * 1664525u + 1013904223u;
    return lo + (hi - lo) * (double)(lcg >> 8) / 16777216.0;
}

/* Potential energy of a point mass m at the tool point (origin of D-H frame 6), J. */
static double potential(const double q[6], double m)
{
    double T[16];
    bk_fk(q, T);
    return m * BK_FF_G * T[11] / 1000.0;
}

static void test_gravity_is_the_potential_gradient(void)
{
    double th[BK_FF_THETA];
    memset(th, 0, sizeof th);
    th[4 * 5] = 1.7; /* link 6: 1.7 kg at the origin of frame 6 */
    for (int n = 0; n < 50; n++) {
        double q[6], g[6];
        for (int j = 0; j < 6; j++)
            q[j] = rnd(-2.0, 2.0);
        bk_ff_gravity(th, q, g);
        for (int j = 0; j < 6; j++) {
            const double h = 1e-6;
            double qp[6], qm[6];
            memcpy(qp, q, sizeof qp);
            memcpy(qm, q, sizeof qm);
            qp[j] += h;
            qm[j] -= h;
            const double dv = (potential(qp, 1.7) - potential(qm, 1.7)) / (2 * h);
            CHECK_NEAR(g[j], dv, 1e-6);
        }
        CHECK(g[0] == 0.0); /* the base axis is vertical */
    }
}

static void test_regressor_times_theta(void)
{
    for (int n = 0; n < 50; n++) {
        double q[6], th[BK_FF_THETA], g[6], Y[6 * BK_FF_THETA];
        for (int j = 0; j < 6; j++)
            q[j] = rnd(-3.0, 3.0);
        for (int k = 0; k < BK_FF_THETA; k++)
            th[k] = rnd(-2.0, 2.0);
        bk_ff_gravity(th, q, g);
        bk_ff_regressor(q, Y);
        for (int j = 0; j < 6; j++) {
            double s = 0.0;
            for (int k = 0; k < BK_FF_THETA; k++)
                s += Y[j * BK_FF_THETA + k] * th[k];
            CHECK_NEAR(s, g[j], 1e-12);
            for (int k = 0; k < 4 * j; k++)
                CHECK(Y[j * BK_FF_THETA + k] == 0.0); /* links before j */
        }
    }
}

static void test_quantise(void)
{
    CHECK_EQ_INT(bk_ff_quantise(0.5 / 65536.0), 1);
    CHECK_EQ_INT(bk_ff_quantise(-0.5 / 65536.0), -1);
    CHECK_EQ_INT(bk_ff_quantise(1.4999 / 65536.0), 1);
    CHECK_EQ_INT(bk_ff_quantise(2.5 / 65536.0), 3);
    CHECK_EQ_INT(bk_ff_quantise(0.25), 16384);
    CHECK_EQ_INT(bk_ff_quantise(5.0), BK_FF_U_MAX);
    CHECK_EQ_INT(bk_ff_quantise(-5.0), -BK_FF_U_MAX);
    CHECK_EQ_INT(bk_ff_quantise(INFINITY), BK_FF_U_MAX);
    CHECK_EQ_INT(bk_ff_quantise(NAN), 0);
}

static void test_terms(void)
{
    bk_ff_joint_t ff[6];
    int32_t grav[BK_FF_THETA];
    memset(ff, 0, sizeof ff);
    memset(grav, 0, sizeof grav);
    const double one = 16777216.0; /* Q8.24 */
    for (int j = 0; j < 6; j++) {
        ff[j].ff_v = (int32_t)(0.125 * one);
        ff[j].ff_c = (int32_t)(0.01 * one);
        ff[j].ff_c_vel = (int32_t)(0.02 * one);
        ff[j].ff_a = (int32_t)(0.001 * one);
    }
    int32_t q[6] = {0}, qd[6] = {65536, -65536, 655, -655, 0, 65536 / 4},
            qdd[6] = {0, 0, 0, 0, 65536 * 10, 0};
    int32_t u[6];
    bk_ff_step(ff, grav, q, qd, qdd, u);
    /* no gravity parameters: u = ff_v q̇ + ff_c sat(q̇/ff_c_vel) + ff_a q̈, in Q16.16 */
    CHECK_EQ_INT(u[0], (int32_t)lround((0.125 + 0.01) * 65536));
    CHECK_EQ_INT(u[1], -(int32_t)lround((0.125 + 0.01) * 65536));
    const double v2 = 655.0 / 65536.0; /* inside the ramp: 0.01·(v/0.02) */
    CHECK_EQ_INT(
        u[2],
        (int32_t)lround((0.125 * v2 + 0.01 * v2 / ((double)(int32_t)(0.02 * one) / one)) * 65536));
    CHECK_EQ_INT(u[3], -u[2]);
    CHECK_EQ_INT(u[4], (int32_t)lround(0.001 * 10.0 * 65536.0 *
                                       ((double)(int32_t)(0.001 * one) / one) / 0.001));
    /* all zero: no feedforward at any set-point */
    memset(ff, 0, sizeof ff);
    for (int j = 0; j < 6; j++)
        ff[j].ff_c_vel = 1 << 14;
    grav[3] = 0;
    for (int n = 0; n < 20; n++) {
        for (int j = 0; j < 6; j++) {
            q[j] = (int32_t)rnd(-200000, 200000);
            qd[j] = (int32_t)rnd(-200000, 200000);
        }
        bk_ff_step(ff, grav, q, qd, qdd, u);
        for (int j = 0; j < 6; j++)
            CHECK_EQ_INT(u[j], 0);
    }
    /* a zeroed block (ff_c_vel = 0, never in a parsed table) gives no Coulomb NaN */
    memset(ff, 0, sizeof ff);
    ff[0].ff_c = 1 << 20;
    bk_ff_step(ff, grav, q, qd, qdd, u);
    CHECK_EQ_INT(u[0], 0);
}

int main(void)
{
    test_gravity_is_the_potential_gradient();
    test_regressor_times_theta();
    test_quantise();
    test_terms();
    return check_summary();
}
