/* Takagi–Sugeno fuzzy gain scheduler (paper eqs. 6–8), fixed point, no allocation.
 *
 * Inputs e, ė (Q16.16 rad, rad/s) are scaled by k_e, k_ė (Q16.16) to the normalised range
 * and saturated to [-1, 1] (Q2.30).  Seven triangular sets NL..PL per input (centre c_i,
 * half-width w_i, Q2.30), a rule base of L ≤ 49 cells of the 7×7 grid with zero-order
 * consequents (Kp, Ki, Kd) in the gain format, product firing strength (eq. 7) and
 * weighted average (eq. 8).  At most two sets per input are non-zero (validated), so at
 * most four rules are evaluated per call.  No rule firing → the fallback gains.
 * The exact integer recipe, bounds and rounding are documented at the top of
 * host/beearm/control/fuzzy.py, the bit-exact reference (tests/control/test_fuzzy.py proves agreement).
 */
#ifndef BEEARM_FUZZY_H
#define BEEARM_FUZZY_H

#include <stddef.h>
#include <stdint.h>

#include "beearm/gen/table_layout.h" /* bk_table_status_t reason codes */

#define BK_FUZZY_SETS 7
#define BK_FUZZY_CELLS (BK_FUZZY_SETS * BK_FUZZY_SETS)
#define BK_FUZZY_ONE ((int32_t)1 << 30) /* 1.0 normalised, Q2.30 */

enum {
    BK_FUZZY_KP = 0,
    BK_FUZZY_KI = 1,
    BK_FUZZY_KD = 2
};

/* The parameters as carried by the table image (see docs/tables.md). */
typedef struct {
    int32_t scale_e, scale_de; /* Q16.16, 1/rad and s/rad, > 0 */
    int32_t c_e[BK_FUZZY_SETS]; /* Q2.30 centres of e's sets NL..PL */
    int32_t w_e[BK_FUZZY_SETS]; /* Q2.30 half-widths */
    int32_t c_de[BK_FUZZY_SETS];
    int32_t w_de[BK_FUZZY_SETS];
    uint64_t rule_mask; /* bit 7*i_e + i_de set: that cell holds a rule */
    int32_t rule_k[BK_FUZZY_CELLS][3]; /* consequents (gain format), zero when absent */
    int32_t fallback[3]; /* gains when no rule fires */
} bk_fuzzy_params_t;

/* One input's sets as the scheduler reads them, derived from p by bk_fuzzy_init.  Entries
 * BK_FUZZY_SETS and BK_FUZZY_SETS + 1 are sentinel sets of width 0, whose membership is 0
 * everywhere: the set after PL needs no bounds test in every call, and the search in a
 * zeroed (rejected) scheduler, which ends at j = BK_FUZZY_SETS, still reads in bounds. */
#define BK_FUZZY_SLOTS (BK_FUZZY_SETS + 2)
typedef struct {
    int32_t c[BK_FUZZY_SLOTS]; /* Q2.30 centres c_i (sentinels 0) */
    int32_t w[BK_FUZZY_SLOTS]; /* Q2.30 half-widths w_i (sentinels 0) */
    uint64_t r[BK_FUZZY_SLOTS]; /* reciprocal widths 2^62 / w_i (sentinels 0) */
    int64_t hi[BK_FUZZY_SETS]; /* upper support edges c_i + w_i */
} bk_fuzzy_sets_t;

/* Validated scheduler: parameters plus derived constants. */
typedef struct {
    bk_fuzzy_params_t p;
    bk_fuzzy_sets_t e, de;
} bk_fuzzy_t;

/* Validate p and build f.  Returns BK_TABLE_OK, or the reason p is rejected (f is then
 * left zeroed, and bk_fuzzy_schedule on it yields zero gains). */
bk_table_status_t bk_fuzzy_init(bk_fuzzy_t *f, const bk_fuzzy_params_t *p);

/* Scheduled gains for one sample: out[BK_FUZZY_KP..KD]. */
void bk_fuzzy_schedule(const bk_fuzzy_t *f, int32_t e, int32_t de, int32_t out[3]);

/* Batch form for host tools and tests: out has 3*n entries. */
void bk_fuzzy_schedule_batch(const bk_fuzzy_t *f, const int32_t *e, const int32_t *de, int32_t *out,
                             size_t n);

/* Normalised input sat(v·k) in Q2.30 (exposed for tests). */
int32_t bk_fuzzy_normalise(int32_t v, int32_t scale);

size_t bk_fuzzy_params_sizeof(void);
size_t bk_fuzzy_sizeof(void);

#endif
