/* Fractional operators s^q and the FOPID / PID joint controller (paper eq. 12),
 * fixed point, no allocation, no floating point.  Bit-exact twin: host/beearm/control/fracop.py and
 * host/beearm/control/fopid.py; the design (coefficients) is host/beearm/control/fracop.py:design(); docs/control.md
 * has the math.
 *
 * Fractional operator, q in [0.05, 1.95] (lambda for D^-lambda, mu for D^mu):
 *   D^mu      = K * BDF2 o H_f,   f = mu - 1          BDF2 = (3 - 4 z^-1 + z^-2) / (2 Ts)
 *   D^-lambda = K * TUSTIN o H_f, f = 1 - lambda      TUSTIN = (Ts/2) (1 + z^-1)/(1 - z^-1)
 * H_f is a refined-band Oustaloup approximation of s^f (|f| <= 0.95) as n_sections
 * first-order sections (bilinear), each with peak gain 1, run in Q8.24 with Q2.30
 * coefficients, 64-bit accumulators and first-order error feedback.  The integer part
 * keeps the operator's DC behaviour exact (a true integrator under D^-lambda, a true
 * zero under D^mu).  n_sections = 0 is the integer order (lambda = mu = 1): the PID's
 * exact Tustin integrator and BDF2 derivative - same code path.
 * The constant K (with 1/(2Ts) or Ts/2) is one mantissa/shift pair (gain_m, gain_shift).
 * Units: x in Q16.16 joint units; D^q x in Q16.16 joint units * s^-q.
 * Limits: section states saturate at ±128 (Q8.24) -- |x| <= 128 rad is the operator's
 * input range; outputs saturate at the Q16.16 range.
 *
 * Controller (per joint, per tick):
 *   e = target - measured;  P = Kp e;  I = Ki D^-lambda e;  D = Kd LP(D^mu v),
 *   v = e (derivative on error) or -measured (derivative on measurement);
 *   LP: y += alpha (x - y), alpha in (0, 1] Q2.30 (1.0 = no filter);
 *   u = clamp(P + I + D, u_min, u_max), Q16.16 with ±1.0 = full PWM duty (the HAL maps
 *   it onto the DUTY register's -PERIOD..+PERIOD, hw/regmap.py).
 * Gains are applied to the operator OUTPUTS, so gains may change every sample (fuzzy
 * scheduling) and no operator state is touched by a gain change.
 * Anti-windup: conditional integration (clamping).  When the previous output saturated
 * high (low), an integrator increment that would push Ki*I further up (down) is dropped;
 * the fractional sections before the integrator keep running (they are bounded).
 *
 * NOTE to the table/fuzzy engineer: the structs below are the table's per-joint payload;
 * every field is an int32 with its range documented; unused section slots must be 0.
 * CHANGES since first published (bfab2d7): bk_fopid_state_t.spare is now d_prev (same
 * layout; state only, not table payload).  Nothing in the table payload has changed.
 */
#ifndef BEEARM_FOPID_H
#define BEEARM_FOPID_H

#include <stddef.h>
#include <stdint.h>

#include "beearm/fixed.h"

#define BK_FRAC_MAX_SECTIONS 8
#define BK_FRAC_SHIFT_MIN 1
#define BK_FRAC_SHIFT_MAX 62
#define BK_ORDER_MIN 3277 /* 0.05 in Q16.16 (rounded up) */
#define BK_ORDER_MAX 127795 /* 1.95 in Q16.16 (rounded down) */

/* Operator kinds (bk_fracop_coef_t.kind). */
#define BK_FRACOP_INTEGRAL (-1) /* D^-lambda */
#define BK_FRACOP_DERIVATIVE 1 /* D^mu */

/* Derivative source (bk_fopid_params_t.d_source, table version 2):
 *   ERROR        D = LP(D^mu e), e = target - measured
 *   MEASUREMENT  D = LP(D^mu (-measured))               (no derivative kick on set-point steps)
 *   VELOCITY     D = LP(sat(D^mu (-measured) + dq_ref)) (q̇_ref - q̇ for mu = 1, with the
 *                profile's exact q̇_ref instead of a differenced q_ref; for a fractional mu
 *                the reference enters at first order: D^mu of -q plus q̇_ref) */
#define BK_D_SOURCE_ERROR 0
#define BK_D_SOURCE_MEASUREMENT 1
#define BK_D_SOURCE_VELOCITY 2

/* Integral separation band limit (bk_fopid_params_t.i_band, table version 3): 2 rad. */
#define BK_I_BAND_MAX (2 * 65536)

/* Gain vector index (matches the fuzzy scheduler's out[3]). */
#define BK_GAIN_KP 0
#define BK_GAIN_KI 1
#define BK_GAIN_KD 2

/* Validation result (0 = valid); the table parser maps these to its reason codes. */
typedef enum {
    BK_FOPID_OK = 0,
    BK_FOPID_E_KIND, /* fracop kind not INTEGRAL/DERIVATIVE, or in the wrong slot */
    BK_FOPID_E_ORDER, /* order outside [BK_ORDER_MIN, BK_ORDER_MAX], or n_sections == 0
                              with order != 1.0 / n_sections > 0 with order == 1.0 */
    BK_FOPID_E_SECTIONS, /* n_sections outside 0..BK_FRAC_MAX_SECTIONS */
    BK_FOPID_E_COEF, /* |b0| or |b1| > 1.0, or an unused slot not zero */
    BK_FOPID_E_UNSTABLE, /* |a1| >= 1.0: a section pole on/outside the unit circle */
    BK_FOPID_E_GAIN, /* gain_m <= 0, or gain_shift outside [SHIFT_MIN, SHIFT_MAX] */
    BK_FOPID_E_ALPHA, /* d_alpha outside (0, 1.0] */
    BK_FOPID_E_FLAG, /* d_source not 0/1/2 */
    BK_FOPID_E_LIMITS, /* not -1.0 <= u_min < u_max <= 1.0 */
    BK_FOPID_E_FIXED_GAIN, /* a fixed gain kp/ki/kd negative */
    BK_FOPID_E_I_BAND /* i_band outside [0, BK_I_BAND_MAX] */
} bk_fopid_status_t;

/* Coefficients of one operator (computed and quantised on the host). */
typedef struct {
    int32_t kind; /* BK_FRACOP_INTEGRAL or BK_FRACOP_DERIVATIVE */
    int32_t order; /* lambda or mu, Q16.16 in [BK_ORDER_MIN, BK_ORDER_MAX] */
    int32_t n_sections; /* 0..BK_FRAC_MAX_SECTIONS (0 <=> order == 1.0) */
    int32_t gain_m; /* output gain mantissa, 1..INT32_MAX */
    int32_t gain_shift; /* output gain = gain_m * 2^-gain_shift (see fracop.c) */
    int32_t b0[BK_FRAC_MAX_SECTIONS]; /* Q2.30, |b0| <= 1.0 */
    int32_t b1[BK_FRAC_MAX_SECTIONS]; /* Q2.30, |b1| <= 1.0 */
    int32_t a1[BK_FRAC_MAX_SECTIONS]; /* Q2.30, |a1| < 1.0: y = b0 x + b1 x1 - a1 y1 */
} bk_fracop_coef_t;

/* State of one operator (zero = at rest). */
typedef struct {
    int32_t z[BK_FRAC_MAX_SECTIONS + 1]; /* z[0] input, z[i] section i output, at k-1 (Q8.24) */
    int32_t r[BK_FRAC_MAX_SECTIONS]; /* error-feedback residues, |r| <= 2^29 */
    int32_t v2; /* last section output at k-2 (derivative) */
    int32_t spare;
    int64_t acc; /* integral: Q23.40 running integral */
} bk_fracop_state_t;

/* One joint's controller parameters (the table's per-joint payload). */
typedef struct {
    bk_fracop_coef_t integral; /* kind BK_FRACOP_INTEGRAL */
    bk_fracop_coef_t derivative; /* kind BK_FRACOP_DERIVATIVE */
    int32_t kp, ki, kd; /* fixed gains, Q16.16, >= 0 (PID; fuzzy fallback) */
    int32_t d_alpha; /* derivative low-pass, Q2.30 in (0, 2^30] */
    int32_t d_source; /* BK_D_SOURCE_*: what D^mu acts on (see below) */
    int32_t i_band; /* integral separation, Q16.16 rad in [0, BK_I_BAND_MAX]: the integrator's
                       input is e while |e| <= i_band, 0 outside; 0 = integrate always */
    int32_t u_min, u_max; /* Q16.16, -65536 <= u_min < u_max <= 65536 */
} bk_fopid_params_t;

typedef struct {
    bk_fracop_state_t integral, derivative;
    int64_t d_filt; /* derivative low-pass state, Q16.46 */
    int32_t sat; /* -1 / 0 / +1: did the last output clamp low / no / high */
    int32_t d_prev; /* last low-pass output = round(d_filt / 2^30), Q16.16 */
} bk_fopid_state_t;

bk_fopid_status_t bk_fracop_validate(const bk_fracop_coef_t *c, int32_t kind);
void bk_fracop_reset(bk_fracop_state_t *s);
/* One sample of D^q: x Q16.16 -> Q16.16.  block (integral only): an integrator increment
 * whose sign equals block (+1 / -1) is dropped; 0 integrates freely. */
int32_t bk_fracop_step(bk_fracop_state_t *s, const bk_fracop_coef_t *c, int32_t x, int32_t block);

bk_fopid_status_t bk_fopid_validate(const bk_fopid_params_t *p);
void bk_fopid_reset(bk_fopid_state_t *s);
/* One sample of one joint: returns u (Q16.16, within [u_min, u_max]).  gains[BK_GAIN_*]
 * are this sample's Kp, Ki, Kd (Q16.16, any sign; scheduled or p->kp/ki/kd).  dq_ref
 * (Q16.16 rad/s) is used by d_source VELOCITY only; u_ff (Q16.16 duty) is added to the
 * feedback sum before the clamp, so the clamp and the anti-windup see the total. */
int32_t bk_fopid_step(bk_fopid_state_t *s, const bk_fopid_params_t *p, int32_t target,
                      int32_t measured, int32_t dq_ref, int32_t u_ff, const int32_t gains[3]);

#endif
