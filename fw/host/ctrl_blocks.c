/* Table-image blocks → the control core's structs (see beearm/ctrl_blocks.h).  The
 * X-macros of beearm/gen/table_layout.h name every member and its offset, so this
 * decoder follows the Python schema as the image parser does (fw/src/tables.c). */
#include "beearm/ctrl_blocks.h"

#include <string.h>

#include "beearm/ctrl.h"

static int32_t le_i32(const uint8_t *p)
{
    uint32_t u = (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
    return u <= (uint32_t)INT32_MAX ? (int32_t)u : -(int32_t)(~u) - 1;
}

static void dec_I32(const uint8_t *src, int32_t *dst, size_t count)
{
    for (size_t i = 0; i < count; i++)
        dst[i] = le_i32(src + 4 * i);
}

static void dec_U64(const uint8_t *src, uint64_t *dst, size_t count)
{
    for (size_t i = 0; i < count; i++)
        dst[i] = (uint64_t)(uint32_t)le_i32(src + 8 * i) |
                 (uint64_t)(uint32_t)le_i32(src + 8 * i + 4) << 32;
}

/* &dst->member decays to the element type for arrays (rule_k: its first row) */
#define DEC(m, o, c, T) dec_##T(blk + (o), (void *)&dst->m, (c));

static void controller(const uint8_t *blk, bk_fopid_params_t *dst)
{
    BK_TABLE_CONTROLLER_FIELDS(DEC)
}
static void fuzzy(const uint8_t *blk, bk_fuzzy_params_t *dst)
{
    BK_TABLE_FUZZY_FIELDS(DEC)
}

void bk_blocks_controller(const uint8_t *blocks, size_t n, bk_fopid_params_t *out)
{
    for (size_t i = 0; i < n; i++) {
        memset(&out[i], 0, sizeof out[i]);
        controller(blocks + i * BK_TABLE_CONTROLLER_SIZE, &out[i]);
    }
}

void bk_blocks_fracop(const uint8_t *blocks, size_t n, bk_fracop_coef_t *out)
{
    for (size_t i = 0; i < n; i++) {
        bk_fopid_params_t p;
        memset(&p, 0, sizeof p);
        controller(blocks + i * BK_TABLE_CONTROLLER_SIZE, &p);
        out[i] = p.integral;
    }
}

void bk_blocks_fuzzy(const uint8_t *blocks, const int32_t *fallback, size_t n,
                     bk_fuzzy_params_t *out)
{
    for (size_t i = 0; i < n; i++) {
        memset(&out[i], 0, sizeof out[i]);
        fuzzy(blocks + i * BK_TABLE_FUZZY_SIZE, &out[i]);
        for (int g = 0; g < 3; g++)
            out[i].fallback[g] = fallback[3 * i + (size_t)g];
    }
}

bk_table_status_t bk_blocks_ctrl_table(bk_table_t *t, uint32_t kind, uint32_t ts_ns,
                                       const uint8_t *ctrl, const uint8_t *fuzzy_blocks,
                                       const int32_t *fallback)
{
    bk_fopid_params_t c[BK_CTRL_JOINTS];
    bk_fuzzy_params_t f[BK_CTRL_JOINTS];
    bk_blocks_controller(ctrl, BK_CTRL_JOINTS, c);
    if (fuzzy_blocks)
        bk_blocks_fuzzy(fuzzy_blocks, fallback, BK_CTRL_JOINTS, f);
    return bk_ctrl_table_build(t, kind, ts_ns, c, fuzzy_blocks ? f : NULL);
}
