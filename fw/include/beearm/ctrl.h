/* The six-joint control tick: one call per tick, target/measured for every joint in,
 * duty commands out (bit-exact twin: host/beearm/control/ctrl.py).
 *
 * The configuration is the validated controller table (beearm/tables.h: kind, Ts, per-
 * joint FOPID parameters and fuzzy schedulers), used read-only, so a new table swaps in
 * atomically between two calls.  Per joint j:
 *   PID        gains = the table's fixed (Kp, Ki, Kd); orders 1 (validated by the table)
 *   FUZZY_PID  gains = fuzzy(e, ė) every tick (Takagi-Sugeno, beearm/fuzzy.h); orders 1
 *   FOPID      gains = fuzzy(e, ė) every tick; fractional orders lambda, mu (ABC-tuned):
 *              the paper's ABC-fuzzy FOPID
 *   e = sat(target - measured) (Q16.16 rad);  ė = sat((e - e_prev) * rate), rate =
 *   round(1e9 / ts_ns) Hz (bk_table_t.rate_hz, derived once when the table is parsed or
 *   built: no division per tick); ė = 0 on the first tick after bk_ctrl_reset (no
 *   start-up spike into the scheduler);
 *   duty[j] = bk_fopid_step(..., ff->dq_ref[j], ff->u[j], ...) in Q16.16, ±1.0 = full duty
 *   (HAL: -PERIOD..+PERIOD); ff (NULL = none) is the feedforward duty, added before the
 *   clamp and the anti-windup, and the set-point velocity for d_source VELOCITY.
 *   d_source MEASUREMENT and VELOCITY joints (the derivative sees the measurement) see
 *   target and measured relative to the first measurement after reset (origin): e is the
 *   same, but the derivative's history starts at rest, so arming does not kick (D on
 *   -measured from a zeroed BDF2 history did: J2 at full duty for 6 ticks, 8 mrad,
 *   docs/feedforward_study.md).  ERROR needs no shift: e is 0 at arming.
 * No allocation, no floating point, no I/O; state is caller-owned.  Reset the state when
 * a table with a different kind or Ts is swapped in.
 */
#ifndef BEEARM_CTRL_H
#define BEEARM_CTRL_H

#include <stdint.h>

#include "beearm/fopid.h"
#include "beearm/tables.h"

#define BK_CTRL_JOINTS BK_TABLE_JOINTS

/* The tick's feedforward input (Q16.16): u = u_ff per joint (duty; bk_ff_step), dq_ref the
 * set-point's velocity (rad/s; used by d_source VELOCITY).  NULL = all zero. */
typedef struct {
    int32_t u[BK_CTRL_JOINTS];
    int32_t dq_ref[BK_CTRL_JOINTS];
} bk_ctrl_ff_t;

typedef struct {
    bk_fopid_state_t joint[BK_CTRL_JOINTS];
    int32_t e_prev[BK_CTRL_JOINTS];
    int32_t gains[BK_CTRL_JOINTS][3]; /* gains applied at the last tick (telemetry) */
    int32_t origin[BK_CTRL_JOINTS]; /* d_source MEASUREMENT/VELOCITY: measured at the first tick */
    int32_t primed; /* 0 until the first tick after reset */
    int32_t spare;
} bk_ctrl_state_t;

void bk_ctrl_reset(bk_ctrl_state_t *s);

/* One tick.  t must have passed bk_table_parse (or be a compiled-in default); a table
 * whose kind is not PID / FUZZY_PID / FOPID (e.g. zeroed) yields zero duty on every joint. */
void bk_ctrl_step(bk_ctrl_state_t *s, const bk_table_t *t, const int32_t target[BK_CTRL_JOINTS],
                  const int32_t measured[BK_CTRL_JOINTS], const bk_ctrl_ff_t *ff,
                  int32_t duty[BK_CTRL_JOINTS]);

/* Host/test entry points: n ticks (arrays n x BK_CTRL_JOINTS, row-major); and building a
 * bk_table_t from parameter structs without an image (returns bk_fuzzy_init's status of
 * the first failing joint, or BK_TABLE_OK). */
void bk_ctrl_run(bk_ctrl_state_t *s, const bk_table_t *t, size_t n, const int32_t *target,
                 const int32_t *measured, const bk_ctrl_ff_t *ff, int32_t *duty);
bk_table_status_t bk_ctrl_table_build(bk_table_t *t, uint32_t kind, uint32_t ts_ns,
                                      const bk_fopid_params_t ctrl[BK_CTRL_JOINTS],
                                      const bk_fuzzy_params_t fuzzy[BK_CTRL_JOINTS]);
size_t bk_ctrl_state_sizeof(void);

#endif
