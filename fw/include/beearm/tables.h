/* Controller table image: parse, validate, encode (the schema: host/beearm/tables.py;
 * byte layout: beearm/gen/table_layout.h; fields, ranges, reasons: docs/tables.md).
 *
 * bk_table_parse never reads outside buf[0..len): it first proves len ≥ 36 and that the
 * header's total_length equals len, then checks the CRC-32 over buf[0..len-4), then
 * that the kind's fixed record size matches len exactly; only then are payload fields
 * read, at compile-time offsets below that size.  A rejected image leaves *out zeroed
 * (never half-filled), so the caller parses into a staging table and swaps it in only on
 * BK_TABLE_OK: a bad image changes nothing that runs.
 * No allocation, no floating point; ~8.3 KiB for a bk_table_t (bk_table_sizeof).
 */
#ifndef BEEARM_TABLES_H
#define BEEARM_TABLES_H

#include <stddef.h>
#include <stdint.h>

#include "beearm/feedforward.h"
#include "beearm/fopid.h"
#include "beearm/fuzzy.h"
#include "beearm/gen/table_layout.h"

/* Per-joint supervisor limits (Q16.16 rad, rad/s). */
typedef struct {
    int32_t pos_min, pos_max; /* soft position limits, pos_min < pos_max */
    int32_t vel_max; /* > 0 */
    int32_t err_max; /* following-error limit, > 0 */
} bk_joint_limits_t;

typedef struct {
    uint32_t kind; /* BK_TABLE_KIND_* */
    uint32_t ts_ns; /* sample period the operators were designed for */
    bk_fopid_params_t ctrl[BK_TABLE_JOINTS];
    bk_joint_limits_t limits[BK_TABLE_JOINTS];
    bk_ff_joint_t ff[BK_TABLE_JOINTS]; /* feedforward blocks (Q8.24) */
    int32_t gravity[BK_TABLE_GRAVITY_COUNT]; /* θ_g (Q8.24), the table-level gravity block */
    int32_t ff_on; /* set by the parser: some ff_tau/ff_v/ff_c/ff_a or θ_g is non-zero */
    uint32_t rate_hz; /* set by the parser: bk_table_rate_hz(ts_ns), so the tick divides nothing
                       * (derived, not in the image: layout, version and CRC unchanged) */
    bk_fuzzy_t fuzzy[BK_TABLE_JOINTS]; /* validated schedulers; all zero for PID tables */
} bk_table_t;

/* Parse and validate buf[0..len) into *out (must not be NULL; buf may be NULL only with
 * len 0).  *bad_joint (may be NULL) receives the offending joint index, or -1 for an
 * image/header-level reason. */
bk_table_status_t bk_table_parse(const uint8_t *buf, size_t len, bk_table_t *out,
                                 int32_t *bad_joint);

/* Image bytes of a table (as parsed): returns the length written, 0 when the kind is
 * unknown or cap is too small.  Readback: parse(encode(t)) == t, byte-identical image. */
size_t bk_table_encode(const bk_table_t *t, uint8_t *buf, size_t cap);

/* Image size of a kind (0 if unknown). */
size_t bk_table_image_size(uint32_t kind);

/* Compiled-in default image of a kind (generated from host/beearm/data/default_<kind>.toml);
 * NULL for an unknown kind. */
const uint8_t *bk_table_default_image(uint32_t kind, size_t *len);

/* Test entries.  Flip each bit of img in turn (scratch: len bytes) and parse:
 * status[i] = reason for bit i (8·len entries).  Truncations: status[n] = reason for
 * img[0..n), n = 0..len-1.  work is a caller-provided staging table. */
void bk_table_sweep_flips(const uint8_t *img, size_t len, uint8_t *scratch, bk_table_t *work,
                          uint8_t *status);
void bk_table_sweep_truncations(const uint8_t *img, size_t len, bk_table_t *work, uint8_t *status);

/* Joint j's validated scheduler in a parsed table (NULL if j is out of range or the
 * table's kind has none). */
const bk_fuzzy_t *bk_table_fuzzy(const bk_table_t *t, int32_t j);

/* round(1e9 / ts_ns) Hz, the derivative's scale in bk_ctrl_step (0 for ts_ns 0).  The
 * uint32 sum 1e9 + ts_ns/2 < 2^32 for every uint32 ts_ns; <= 10^5 for a valid ts_ns. */
uint32_t bk_table_rate_hz(uint32_t ts_ns);

size_t bk_table_sizeof(void);

#endif
