/* Host entry points of the control core (see beearm/ctrl.h): n ticks in one call, a table
 * built from parameter structs without an image, and the state's size — for the ctypes
 * bindings (host/beearm/native/) and the tests.  Host-only glue: built into the host
 * variants' libraries (fw/Makefile HOST_SRC), never into a board image. */
#include <string.h>

#include "beearm/ctrl.h"

void bk_ctrl_run(bk_ctrl_state_t *s, const bk_table_t *t, size_t n, const int32_t *target,
                 const int32_t *measured, const bk_ctrl_ff_t *ff, int32_t *duty)
{
    for (size_t k = 0; k < n; k++)
        bk_ctrl_step(s, t, &target[k * BK_CTRL_JOINTS], &measured[k * BK_CTRL_JOINTS],
                     ff ? &ff[k] : NULL, &duty[k * BK_CTRL_JOINTS]);
}

bk_table_status_t bk_ctrl_table_build(bk_table_t *t, uint32_t kind, uint32_t ts_ns,
                                      const bk_fopid_params_t ctrl[BK_CTRL_JOINTS],
                                      const bk_fuzzy_params_t fuzzy[BK_CTRL_JOINTS])
{
    memset(t, 0, sizeof *t);
    t->kind = kind;
    t->ts_ns = ts_ns;
    t->rate_hz = bk_table_rate_hz(ts_ns); /* as bk_table_parse derives it */
    for (int j = 0; j < BK_CTRL_JOINTS; j++) {
        t->ctrl[j] = ctrl[j];
        if (fuzzy) {
            bk_table_status_t st = bk_fuzzy_init(&t->fuzzy[j], &fuzzy[j]);
            if (st != BK_TABLE_OK)
                return st;
        }
    }
    return BK_TABLE_OK;
}

size_t bk_ctrl_state_sizeof(void)
{
    return sizeof(bk_ctrl_state_t);
}
