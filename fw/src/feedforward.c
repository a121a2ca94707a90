/* Feedforward (see beearm/feedforward.h; twins host/beearm/arm/gravity.py and
 * host/beearm/control/feedforward.py, same formulas in the same order, held to ≤ 1e-12
 * relative by tests/control/test_feedforward.py; the quantised duties are equal).
 *
 * Split.  The trajectory and kinematics layers already run in double (VFP on the A9) and
 * the control tick is integer.  The feedforward belongs to the former: it needs sin/cos of
 * the set-point, and its inputs (the profile) are known before the tick.  So u_ff is
 * computed in double from the tick's set-point — the Q16.16 q_target, q̇_target,
 * q̈_target the runtime hands the controller, converted exactly (x·2^-16) — and the
 * table's Q8.24 parameters (exact: x·2^-24), then quantised ONCE per joint to Q16.16
 * duty by round half away from zero, sign(u)·floor(|u|·2^16 + 0.5) after clamping |u| to
 * 2.0 (NaN → 0).  The integer tick adds those six integers before its clamp (so the
 * anti-windup sees the total) and stays bit-exact with beearm.control.ctrl.  Because the
 * feedforward's inputs are integers, any caller that hands the same Q16.16 set-point gets
 * the same duties: the tuning episode (sim/cplant/episode.c) reproduces fw-host exactly.
 *
 * Gravity model (docs/control.md "Feedforward"): D-H frames i,
 * metres.  R_0 = I, o_0 = 0; for i = 1..6, θ = q_i + offset_i, (c, s) = (cos θ, sin θ):
 *   x_i = c·x_{i−1} + s·y_{i−1};   y' = c·y_{i−1} − s·x_{i−1}
 *   y_i = cα_i·y' + sα_i·z_{i−1};  z_i = cα_i·z_{i−1} − sα_i·y'
 *   o_i = (o_{i−1} + d_i·z_{i−1}) + a_i·x_i   (terms with d_i = 0 or a_i = 0 not formed)
 * (R_i = R_{i−1}·Rz(θ)·Rx(α), columns x, y, z).  With g0 = (0, 0, −G), the triple product
 * (z × r)·g0 = −G·(z_x r_y − z_y r_x) needs only x and y: accumulating from the tip
 *   S = Σ_{i≥j} (m_i·o_i + R_i h_i)_{x,y},  M = Σ_{i≥j} m_i,
 *   g_j = G·(z_{j−1,x}·(S_y − M·o_{j−1,y}) − z_{j−1,y}·(S_x − M·o_{j−1,x})).
 * The regressor writes the same sums per parameter: Y[j][4i] = G·(z_x·Δo_y − z_y·Δo_x),
 * Δo = o_i − o_{j−1}; Y[j][4i+1+k] = G·(z_x·R_i[1][k] − z_y·R_i[0][k]) for i ≥ j, else 0.
 * Cost: six sin/cos pairs (sincos_ff below) and ~200 flops; skipped entirely by the runtime when the
 * table's feedforward is all zero (bk_table_t.ff_on).  Bench: docs/benchmarks.md.
 */
#include "beearm/feedforward.h"

#include <math.h>

#include "beearm/gen/dh.h"

static const double OFFSET[BK_FF_JOINTS] = BK_DH_OFFSET_INIT;
static const double COS_A[BK_FF_JOINTS] = BK_DH_COS_ALPHA_INIT;
static const double SIN_A[BK_FF_JOINTS] = BK_DH_SIN_ALPHA_INIT;
static const double D_MM[BK_FF_JOINTS] = BK_DH_D_INIT;
static const double A_MM[BK_FF_JOINTS] = BK_DH_A_INIT;

#define Q16_TO (1.0 / 65536.0)
#define Q24_TO (1.0 / 16777216.0)

/* sin and cos of one angle (the cost of the feedforward is mostly these six pairs: libm's
 * sin + cos are ~150 Cortex-A9 instructions a pair, this ~60).  Cody-Waite reduction by
 * π/2 (fdlibm's two-part constant: exact k·PIO2_1 for |k| < 2^20), then fdlibm's kernel
 * polynomials on |r| ≤ π/4 (k_sin.c S1..S6, k_cos.c C1..C6) in their plain Horner form;
 * |error| ≤ 2.3·10⁻¹⁶ (tests/control/test_feedforward.py).  |x| ≥ 2^20 rad or NaN: libm.
 * Twin: beearm.arm.gravity.sincos, the same operations. */
static void sincos_ff(double x, double *s_out, double *c_out)
{
    if (!(fabs(x) < 1048576.0)) {
        *s_out = sin(x);
        *c_out = cos(x);
        return;
    }
    const double kf = x * 6.36619772367581382433e-01; /* 2/π */
    const int32_t k = (int32_t)(kf >= 0.0 ? kf + 0.5 : kf - 0.5);
    const double r =
        (x - (double)k * 1.57079632673412561417e+00) - (double)k * 6.07710050650619224932e-11;
    const double z = r * r;
    const double s =
        r +
        r * z *
            (-1.66666666666666324348e-01 +
             z * (8.33333333332248946124e-03 +
                  z * (-1.98412698298579493134e-04 +
                       z * (2.75573137070700676789e-06 +
                            z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)))));
    const double c =
        (1.0 - 0.5 * z) +
        z * z *
            (4.16666666666666019037e-02 +
             z * (-1.38888888888741095749e-03 +
                  z * (2.48015872894767294178e-05 +
                       z * (-2.75573143513906633035e-07 +
                            z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11)))));
    switch ((uint32_t)k & 3u) {
        case 0:
            *s_out = s;
            *c_out = c;
            break;
        case 1:
            *s_out = c;
            *c_out = -s;
            break;
        case 2:
            *s_out = -s;
            *c_out = -c;
            break;
        default:
            *s_out = -c;
            *c_out = s;
            break;
    }
}

/* Frames 0..6: o[i][3] (m), R[i] as columns x, y, z (R[i][c][r]: component r of column c). */
typedef struct {
    double o[BK_FF_JOINTS + 1][3];
    double R[BK_FF_JOINTS + 1][3][3];
} frames_t;

static void frames(const double q[BK_FF_JOINTS], frames_t *f)
{
    for (int r = 0; r < 3; r++) {
        f->o[0][r] = 0.0;
        for (int c = 0; c < 3; c++)
            f->R[0][c][r] = c == r ? 1.0 : 0.0;
    }
    /* Unrolled, so each joint's twist is a constant: where cos α or sin α is exactly 0
     * (every twist of this arm is a multiple of 90°) its product is not formed — the same
     * value as the general formula but for the sign of a zero.  o's z component is not
     * needed by the gravity model (g0 is along z) and is left 0. */
#pragma GCC unroll 8
    for (int i = 0; i < BK_FF_JOINTS; i++) {
        const double th = q[i] + OFFSET[i];
        double c, s;
        sincos_ff(th, &s, &c);
        const double ca = COS_A[i], sa = SIN_A[i];
        const double d = D_MM[i] / 1000.0, a = A_MM[i] / 1000.0;
        const double *x0 = f->R[i][0], *y0 = f->R[i][1], *z0 = f->R[i][2];
        double *x = f->R[i + 1][0], *y = f->R[i + 1][1], *z = f->R[i + 1][2];
        for (int r = 0; r < 3; r++) {
            const double yp = c * y0[r] - s * x0[r];
            x[r] = c * x0[r] + s * y0[r];
            if (ca == 0.0) {
                y[r] = sa * z0[r];
                z[r] = -(sa * yp);
            } else if (sa == 0.0) {
                y[r] = ca * yp;
                z[r] = ca * z0[r];
            } else {
                y[r] = ca * yp + sa * z0[r];
                z[r] = ca * z0[r] - sa * yp;
            }
        }
        for (int r = 0; r < 2; r++) {
            double o = f->o[i][r];
            if (d != 0.0)
                o += d * z0[r];
            if (a != 0.0)
                o += a * x[r];
            f->o[i + 1][r] = o;
        }
        f->o[i + 1][2] = 0.0;
    }
}

void bk_ff_regressor(const double q[BK_FF_JOINTS], double Y[BK_FF_JOINTS * BK_FF_THETA])
{
    frames_t f;
    frames(q, &f);
    for (int j = 0; j < BK_FF_JOINTS; j++) {
        const double zx = f.R[j][2][0], zy = f.R[j][2][1];
        const double *o = f.o[j];
        double *row = &Y[j * BK_FF_THETA];
        for (int i = 0; i < BK_FF_JOINTS; i++) {
            double *y = &row[4 * i];
            if (i < j) { /* link i+1 (index i) is not moved by joint j+1 */
                y[0] = y[1] = y[2] = y[3] = 0.0;
                continue;
            }
            const double *oi = f.o[i + 1];
            y[0] = BK_FF_G * (zx * (oi[1] - o[1]) - zy * (oi[0] - o[0]));
            for (int k = 0; k < 3; k++)
                y[1 + k] = BK_FF_G * (zx * f.R[i + 1][k][1] - zy * f.R[i + 1][k][0]);
        }
    }
}

void bk_ff_gravity(const double theta[BK_FF_THETA], const double q[BK_FF_JOINTS],
                   double g[BK_FF_JOINTS])
{
    frames_t f;
    frames(q, &f);
    double sx = 0.0, sy = 0.0, m = 0.0;
    for (int j = BK_FF_JOINTS - 1; j >= 0; j--) {
        const double *th = &theta[4 * j];
        const double *oi = f.o[j + 1];
        const double(*Ri)[3] = f.R[j + 1];
        /* link j+1's first moment about the base origin, x and y: m·o + R·h */
        sx += ((th[0] * oi[0] + th[1] * Ri[0][0]) + th[2] * Ri[1][0]) + th[3] * Ri[2][0];
        sy += ((th[0] * oi[1] + th[1] * Ri[0][1]) + th[2] * Ri[1][1]) + th[3] * Ri[2][1];
        m += th[0];
        const double zx = f.R[j][2][0], zy = f.R[j][2][1];
        const double *o = f.o[j];
        g[j] = BK_FF_G * (zx * (sy - m * o[1]) - zy * (sx - m * o[0]));
    }
}

void bk_ff_duty(const bk_ff_joint_t ff[BK_FF_JOINTS], const int32_t gravity[BK_FF_THETA],
                const double q[BK_FF_JOINTS], const double qd[BK_FF_JOINTS],
                const double qdd[BK_FF_JOINTS], double u[BK_FF_JOINTS])
{
    double theta[BK_FF_THETA], g[BK_FF_JOINTS];
    for (int k = 0; k < BK_FF_THETA; k++)
        theta[k] = (double)gravity[k] * Q24_TO;
    bk_ff_gravity(theta, q, g);
    for (int j = 0; j < BK_FF_JOINTS; j++) {
        const bk_ff_joint_t *p = &ff[j];
        /* ff_c_vel > 0 in a parsed table; a zeroed one gets no Coulomb term, not a NaN */
        double r = p->ff_c_vel > 0 ? qd[j] / ((double)p->ff_c_vel * Q24_TO) : 0.0;
        r = r > 1.0 ? 1.0 : r < -1.0 ? -1.0 : r;
        u[j] = (((double)p->ff_tau * Q24_TO) * g[j] + ((double)p->ff_v * Q24_TO) * qd[j]) +
               ((double)p->ff_c * Q24_TO) * r + ((double)p->ff_a * Q24_TO) * qdd[j];
    }
}

int32_t bk_ff_quantise(double u)
{
    const double y = u * 65536.0;
    if (!(y == y))
        return 0;
    const double a = fabs(y) > (double)BK_FF_U_MAX ? (double)BK_FF_U_MAX : fabs(y);
    const int32_t r = (int32_t)(a + 0.5); /* a + 0.5 ≥ 0: truncation is floor */
    return y < 0.0 ? -r : r;
}

void bk_ff_step(const bk_ff_joint_t ff[BK_FF_JOINTS], const int32_t gravity[BK_FF_THETA],
                const int32_t q[BK_FF_JOINTS], const int32_t qd[BK_FF_JOINTS],
                const int32_t qdd[BK_FF_JOINTS], int32_t u_out[BK_FF_JOINTS])
{
    double qf[BK_FF_JOINTS], qdf[BK_FF_JOINTS], qddf[BK_FF_JOINTS], u[BK_FF_JOINTS];
    for (int j = 0; j < BK_FF_JOINTS; j++) {
        qf[j] = (double)q[j] * Q16_TO;
        qdf[j] = (double)qd[j] * Q16_TO;
        qddf[j] = (double)qdd[j] * Q16_TO;
    }
    bk_ff_duty(ff, gravity, qf, qdf, qddf, u);
    for (int j = 0; j < BK_FF_JOINTS; j++)
        u_out[j] = bk_ff_quantise(u[j]);
}
