/* Batch entry points (see beearm/ctrl_batch.h): loops around the real control core, so
 * host tools and the bit-exactness tests exercise exactly the firmware's arithmetic. */
#include "beearm/ctrl_batch.h"

int bk_batch_prim(int32_t op, const int64_t *a, const int64_t *b, int64_t *out, size_t n)
{
    if (op < 0 || op >= BK_PRIM_COUNT)
        return -1;
    for (size_t i = 0; i < n; i++) {
        const int64_t x = a[i], y = b[i];
        switch (op) {
            case BK_PRIM_ROUND_SHR64: out[i] = bk_round_shr64(x, (unsigned)y); break;
            case BK_PRIM_SHR_FLOOR64: out[i] = bk_shr_floor64(x, (unsigned)y); break;
            case BK_PRIM_SAT32: out[i] = bk_sat32(x); break;
            case BK_PRIM_MUL_Q16: out[i] = bk_mul_q16((int32_t)x, (int32_t)y); break;
            case BK_PRIM_MUL_Q30: out[i] = bk_mul_q30((int32_t)x, (int32_t)y); break;
            case BK_PRIM_ADD_SAT32: out[i] = bk_add_sat32((int32_t)x, (int32_t)y); break;
            case BK_PRIM_SUB_SAT32: out[i] = bk_sub_sat32((int32_t)x, (int32_t)y); break;
            case BK_PRIM_NEG_SAT32: out[i] = bk_neg_sat32((int32_t)x); break;
            case BK_PRIM_SHL_SAT32: out[i] = bk_shl_sat32((int32_t)x, (unsigned)y); break;
            default: out[i] = bk_div_round_s64(x, y); break;
        }
    }
    return 0;
}

void bk_batch_fracop(const bk_fracop_coef_t *coef, bk_fracop_state_t *state, size_t n_ops,
                     size_t n_steps, const int32_t *x, const int32_t *block, int32_t *y)
{
    for (size_t u = 0; u < n_ops; u++)
        for (size_t t = 0; t < n_steps; t++) {
            const size_t k = u * n_steps + t;
            y[k] = bk_fracop_step(&state[u], &coef[u], x[k], block ? block[k] : 0);
        }
}

void bk_batch_fopid(const bk_fopid_params_t *params, bk_fopid_state_t *state, size_t n_ctrl,
                    size_t n_steps, const int32_t *target, const int32_t *measured,
                    const int32_t *gains, int32_t *u)
{
    for (size_t c = 0; c < n_ctrl; c++)
        for (size_t t = 0; t < n_steps; t++) {
            const size_t k = c * n_steps + t;
            u[k] =
                bk_fopid_step(&state[c], &params[c], target[k], measured[k], 0, 0, &gains[3 * k]);
        }
}

size_t bk_sizeof_fracop_coef(void)
{
    return sizeof(bk_fracop_coef_t);
}
size_t bk_sizeof_fracop_state(void)
{
    return sizeof(bk_fracop_state_t);
}
size_t bk_sizeof_fopid_params(void)
{
    return sizeof(bk_fopid_params_t);
}
size_t bk_sizeof_fopid_state(void)
{
    return sizeof(bk_fopid_state_t);
}
