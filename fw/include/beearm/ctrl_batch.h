/* Batch entry points into the control core, for host tools and bit-exactness tests.
 *
 * One ctypes call runs many operators / controllers over many samples, so a test of
 * 10^5 random vectors or a tuning run costs one foreign call, not 10^5.  Arrays are
 * row-major: element (unit u, sample t) at [u * n_steps + t].  The states are updated in
 * place (pass zeroed states to start from rest).  Not used by the firmware itself.
 */
#ifndef BEEARM_CTRL_BATCH_H
#define BEEARM_CTRL_BATCH_H

#include <stddef.h>
#include <stdint.h>

#include "beearm/fopid.h"

/* Primitive selectors for bk_batch_prim (out[i] = op(a[i], b[i])). */
enum {
    BK_PRIM_ROUND_SHR64 = 0, /* bk_round_shr64(a, (unsigned)b) */
    BK_PRIM_SHR_FLOOR64, /* bk_shr_floor64(a, (unsigned)b) */
    BK_PRIM_SAT32, /* bk_sat32(a) */
    BK_PRIM_MUL_Q16, /* bk_mul_q16((int32)a, (int32)b) */
    BK_PRIM_MUL_Q30, /* bk_mul_q30((int32)a, (int32)b) */
    BK_PRIM_ADD_SAT32, /* bk_add_sat32 */
    BK_PRIM_SUB_SAT32, /* bk_sub_sat32 */
    BK_PRIM_NEG_SAT32, /* bk_neg_sat32(a) */
    BK_PRIM_SHL_SAT32, /* bk_shl_sat32((int32)a, (unsigned)b) */
    BK_PRIM_DIV_ROUND_S64, /* bk_div_round_s64(a, b) */
    BK_PRIM_COUNT
};

/* Returns 0, or -1 for an unknown op (out untouched). */
int bk_batch_prim(int32_t op, const int64_t *a, const int64_t *b, int64_t *out, size_t n);

void bk_batch_fracop(const bk_fracop_coef_t *coef, bk_fracop_state_t *state, size_t n_ops,
                     size_t n_steps, const int32_t *x, const int32_t *block, int32_t *y);

/* gains: 3 entries (Kp, Ki, Kd) per (controller, sample). */
void bk_batch_fopid(const bk_fopid_params_t *params, bk_fopid_state_t *state, size_t n_ctrl,
                    size_t n_steps, const int32_t *target, const int32_t *measured,
                    const int32_t *gains, int32_t *u);

size_t bk_sizeof_fracop_coef(void);
size_t bk_sizeof_fracop_state(void);
size_t bk_sizeof_fopid_params(void);
size_t bk_sizeof_fopid_state(void);

#endif
