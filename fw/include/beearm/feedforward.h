/* Feedforward from the motion profile: gravity, back-EMF/viscous, Coulomb, inertia
 * (issue 13).  Twins: host/beearm/arm/gravity.py (frames, Y_g, g), host/beearm/control/
 * feedforward.py (u_ff and its quantisation).  Math and choices: fw/src/feedforward.c.
 *
 * Per joint j, from the tick's set-point (q_ref, q̇_ref, q̈_ref) and the table's parameters:
 *   u_ff,j = ff_tau_j·g_j(q_ref) + ff_v_j·q̇_ref,j + ff_c_j·sat(q̇_ref,j/ff_c_vel_j, ±1)
 *          + ff_a_j·q̈_ref,j                                           (duty, double)
 *   g(q) = Y_g(q)·θ_g, the torque that holds the arm against g0 = (0, 0, −9.81) m/s²,
 *   θ_g = per link i [m_i, h_i] (kg, kg·m; h_i = m_i·c_i in D-H frame i, metres).
 * The double part is evaluated once per tick; the result is quantised ONCE to Q16.16 duty
 * (round half away from zero, clamped to ±2.0) and handed to the integer tick
 * (bk_ctrl_step's ff argument), which adds it before the output clamp and the anti-windup.
 * No allocation, no I/O; double precision (VFP on the Cortex-A9), sin/cos by fdlibm's kernel
 * polynomials (fw/src/feedforward.c; libm only beyond 2^20 rad). */
#ifndef BEEARM_FEEDFORWARD_H
#define BEEARM_FEEDFORWARD_H

#include <stdint.h>

#define BK_FF_JOINTS 6
#define BK_FF_THETA (4 * BK_FF_JOINTS) /* θ_g: [m, hx, hy, hz] per link */
#define BK_FF_G 9.81 /* m/s², |g0| */
#define BK_FF_U_MAX 131072 /* |u_ff| ≤ 2.0 duty (Q16.16) after quantisation */

/* One joint's feedforward parameters: the table's feedforward block, Q8.24 (x·2^-24). */
typedef struct {
    int32_t ff_tau; /* duty per N·m at the joint */
    int32_t ff_v; /* duty·s/rad */
    int32_t ff_c; /* duty */
    int32_t ff_c_vel; /* rad/s, > 0 */
    int32_t ff_a; /* duty·s²/rad */
} bk_ff_joint_t;

/* Gravity regressor at q (rad): Y row-major 6 × 24, g = Y·θ_g (N·m). */
void bk_ff_regressor(const double q[BK_FF_JOINTS], double Y[BK_FF_JOINTS * BK_FF_THETA]);

/* Gravity torque g(q) (N·m) for θ_g (doubles, SI). */
void bk_ff_gravity(const double theta[BK_FF_THETA], const double q[BK_FF_JOINTS],
                   double g[BK_FF_JOINTS]);

/* u_ff in double (duty) from the table's raw parameters (Q8.24). */
void bk_ff_duty(const bk_ff_joint_t ff[BK_FF_JOINTS], const int32_t gravity[BK_FF_THETA],
                const double q[BK_FF_JOINTS], const double qd[BK_FF_JOINTS],
                const double qdd[BK_FF_JOINTS], double u[BK_FF_JOINTS]);

/* The quantisation: Q16.16 duty = sign(u)·floor(|u|·2^16 + 0.5), |.| ≤ BK_FF_U_MAX; NaN → 0. */
int32_t bk_ff_quantise(double u);

/* The tick's entry: set-point in Q16.16 (rad, rad/s, rad/s²) → u_ff in Q16.16 duty. */
void bk_ff_step(const bk_ff_joint_t ff[BK_FF_JOINTS], const int32_t gravity[BK_FF_THETA],
                const int32_t q[BK_FF_JOINTS], const int32_t qd[BK_FF_JOINTS],
                const int32_t qdd[BK_FF_JOINTS], int32_t u_out[BK_FF_JOINTS]);

#endif
