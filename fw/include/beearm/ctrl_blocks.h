/* Host entry points: controller parameters in, as table-image blocks (host glue).
 *
 * Host tools hand the firmware's control core its parameters as the bytes of the table
 * image's blocks (layout generated from host/beearm/tables.py into beearm/gen/table_layout.h:
 * BK_TABLE_CONTROLLER_FIELDS, BK_TABLE_FUZZY_FIELDS), never as a hand-written mirror of
 * a C struct: these functions decode the blocks into the firmware's own structs, which
 * the caller holds as opaque memory (sizes: bk_sizeof_* in beearm/ctrl_batch.h,
 * bk_fuzzy_params_sizeof, bk_table_sizeof).  Decoding only: validation is the
 * firmware's (bk_fracop_validate, bk_fopid_validate, bk_fuzzy_init, bk_table_parse).
 * Blocks of n units lie back to back; little-endian, read byte-wise.  Not used by the
 * firmware itself.
 */
#ifndef BEEARM_CTRL_BLOCKS_H
#define BEEARM_CTRL_BLOCKS_H

#include <stddef.h>
#include <stdint.h>

#include "beearm/fopid.h"
#include "beearm/fuzzy.h"
#include "beearm/tables.h"

/* n controller blocks (BK_TABLE_CONTROLLER_SIZE bytes each) → n bk_fopid_params_t. */
void bk_blocks_controller(const uint8_t *blocks, size_t n, bk_fopid_params_t *out);

/* One fractional operator travels as the `integral` fields of a controller block
 * (BK_TABLE_CONTROLLER_SIZE bytes, the rest ignored): n blocks → n bk_fracop_coef_t. */
void bk_blocks_fracop(const uint8_t *blocks, size_t n, bk_fracop_coef_t *out);

/* n fuzzy blocks (BK_TABLE_FUZZY_SIZE bytes each) and n fallback gain triples (Kp, Ki,
 * Kd: in an image, the controller block's base gains) → n bk_fuzzy_params_t. */
void bk_blocks_fuzzy(const uint8_t *blocks, const int32_t *fallback, size_t n,
                     bk_fuzzy_params_t *out);

/* bk_ctrl_table_build from blocks: six controller blocks, and for scheduled kinds six
 * fuzzy blocks with their fallbacks (fuzzy may be NULL for PID). */
bk_table_status_t bk_blocks_ctrl_table(bk_table_t *t, uint32_t kind, uint32_t ts_ns,
                                       const uint8_t *ctrl, const uint8_t *fuzzy,
                                       const int32_t *fallback);

#endif
