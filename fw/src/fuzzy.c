/* Takagi–Sugeno fuzzy gain scheduler: integer implementation of paper eqs. 6–8.
 *
 *   x   = sat(round(v·k / 4))               Q16.16 × Q16.16 → Q2.30, clamp [-1, 1]
 *   μ_i = 0 if |x − c_i| ≥ w_i, else 1 − ((|x − c_i|·R_i + 2^31) >> 32),  R_i = ⌊2^62/w_i⌋
 *   α_k = (μ_e·μ_ė + 2^29) >> 30              Q2.30, at most four non-zero
 *   r   = ⌊2^62 / Σα⌋,  β_k = (α_k·r) >> 32    Q2.30 normalised weights, Σβ ≤ 2^30
 *         (exact quotient without a divide: recip.h, see below)
 *   K   = round(Σ β_k·K_k / 2^30)             gain format; Σα = 0 → fallback gains
 * round() is fixed.h's round half up (bk_round_shr64); unsigned terms add 2^(s-1) and
 * shift, which is the same rule.
 *
 * Limits: centres in [-1, 1], widths in [1/64, 1], supports ordered, adjacent supports
 * overlapping, set i and i+2 disjoint (so only sets j, j+1 can be non-zero, where j is the
 * first set whose upper edge exceeds x), membership sum ≥ 1/256 on [-1, 1].  All products
 * are bounded inside 64 bits (d·R < 2^62, μ·μ ≤ 2^60, α·r ≤ 2^62, |Σβ·K| ≤ 2^61), and
 * 1 ≤ Σα ≤ 2^32 − 3 (at most one α reaches 2^30: see CANDIDATE), so Σα is a uint32.
 *
 * r per tick: the Cortex-A9 has no divide instruction, and `2^62 / Σα` in C is a libgcc
 * __aeabi_uldivmod call (a shift-subtract loop; replacing it saved ≈ 335 A9 instructions
 * per call, i.e. per joint and tick).
 * bk_recip62 (recip.h) returns the same ⌊2^62/Σα⌋ exactly from 32×32→64 multiplies in
 * ≈ 58 straight-line A9 instructions: normalise Σα to d ∈ [2^31, 2^32) (clz), the 32-bit
 * reciprocal v = ⌊(2^64−1)/d⌋ − 2^32 (Möller–Granlund: 512-entry seed table, a Newton
 * and a third-order step, one exact +1 adjustment), then two 2-by-1 divisions by d with v
 * (one multiply each, the quotient word corrected from the exact remainder, at most −1
 * then +1).  Exact by construction for every 1 ≤ Σα < 2^32, and checked against the
 * 64-bit division for all of them (fw/tests/test_recip.c --exhaustive; by default the
 * edges and 10^7 random), so the Python twin's integer division is reproduced bit for
 * bit.  64-bit targets (the x86-64 host build) keep the one-instruction hardware divide
 * and the int64 |x − c| in mu_of, fewer instructions there; BK_WORD64 (recip.h) selects,
 * and both paths give identical integers.  R_i = ⌊2^62/w_i⌋ is still divided, once per
 * set, at validation (check_sets), not per tick.
 * Cost: two 3-compare searches over the precomputed upper edges, ≤ 4 memberships (no
 * bounds test for the set after PL: bk_fuzzy_sets_t's zero-width sentinels), 4
 * products, one 64-bit shift for the four rule-mask bits, one division-free reciprocal
 * (9 multiplies, no calls), ≤ 12 multiply-accumulates.
 * Reference and rationale: host/beearm/control/fuzzy.py.
 */
#include "beearm/fuzzy.h"

#include <string.h>

#include "beearm/fixed.h"
#include "recip.h"

#define ONE BK_FUZZY_ONE
#define W_MIN (ONE >> 6)
#define W_MAX ONE
#define COVER_MIN (ONE >> 8)
#define MU_NUM ((UINT64_C(1) << 62) + (UINT64_C(1) << 31) - 1u)

static inline int32_t mu_of(int32_t x, int32_t c, int32_t w, uint64_t r)
{
#if BK_WORD64
    int64_t diff = (int64_t)x - c;
    uint64_t d = (uint64_t)(diff < 0 ? -diff : diff);
#else
    /* 32-bit target: x, c ∈ [-1, 1] (normalise, check_sets), so |x − c| ≤ 2^31 is exact
     * as a uint32 difference — the same d without 64-bit subtract and abs (recip.h) */
    uint32_t d = x >= c ? (uint32_t)x - (uint32_t)c : (uint32_t)c - (uint32_t)x;
#endif
    if (d >= (uint32_t)w)
        return 0;
    /* d < w, so d·r < 2^62: 1 − ⌊(d·r + 2^31)/2^32⌋ in one subtraction, as
     * ⌊(2^62 + 2^31 − 1 − d·r)/2^32⌋ (write d·r + 2^31 = 2^32·q + s, 0 ≤ s < 2^32: the
     * numerator is 2^32·(2^30 − q) + (2^32 − 1 − s), its second term in [0, 2^32)) */
    return (int32_t)((MU_NUM - (uint64_t)d * r) >> 32);
}

static inline int32_t normalise(int32_t v, int32_t scale)
{
    /* round(v·k / 4) half up, bk_round_shr64(v·k, 2) = ⌊(v·k + 2)/4⌋: |v·k| ≤ 2^62 */
    int64_t x = bk_shr_floor64((int64_t)v * scale + 2, 2);
    if (x > ONE)
        return ONE;
    if (x < -ONE)
        return -ONE;
    return (int32_t)x;
}

int32_t bk_fuzzy_normalise(int32_t v, int32_t scale)
{
    return normalise(v, scale);
}

/* j = first set whose upper edge c + w exceeds x, by a 3-step binary search (hi strictly
 * increasing); memberships of j and j+1 (j + 1 = 7: a sentinel, 0; fuzzy.h).  hi[6] > x
 * holds for a validated scheduler (hi[6] > 1 ≥ x by the coverage rule) and check_sets
 * ensures it before it asks about untrusted sets, so j ≤ 6; only a zeroed scheduler gets
 * j = 7, where both memberships are the sentinels' 0 (no rule fires: zero gains). */
static inline int active(int32_t x, const bk_fuzzy_sets_t *s, int32_t mu[2])
{
    size_t j = s->hi[3] <= x ? 4u : 0u; /* unsigned index: no sign extension per step */
    j += s->hi[j + 1] <= x ? 2u : 0u;
    j += s->hi[j] <= x;
    mu[0] = mu_of(x, s->c[j], s->w[j], s->r[j]);
    mu[1] = mu_of(x, s->c[j + 1], s->w[j + 1], s->r[j + 1]);
    return (int)j;
}

/* Validate one input's sets c, w and derive *s (its sentinel entries stay 0). */
static bk_table_status_t check_sets(const int32_t *c, const int32_t *w, bk_fuzzy_sets_t *s)
{
    memset(s, 0, sizeof *s);
    for (int i = 0; i < BK_FUZZY_SETS; i++) {
        if (c[i] < -ONE || c[i] > ONE)
            return BK_TABLE_E_MF_CENTRE_RANGE;
        if (w[i] < W_MIN || w[i] > W_MAX)
            return BK_TABLE_E_MF_WIDTH_RANGE;
    }
    for (int i = 0; i + 1 < BK_FUZZY_SETS; i++) {
        int64_t lo0 = (int64_t)c[i] - w[i], hi0 = (int64_t)c[i] + w[i];
        int64_t lo1 = (int64_t)c[i + 1] - w[i + 1], hi1 = (int64_t)c[i + 1] + w[i + 1];
        if (!(c[i] < c[i + 1] && lo0 < lo1 && hi0 < hi1))
            return BK_TABLE_E_MF_ORDER;
        if (!(hi0 > lo1))
            return BK_TABLE_E_MF_NO_OVERLAP;
    }
    for (int i = 0; i + 2 < BK_FUZZY_SETS; i++) {
        if ((int64_t)c[i] + w[i] > (int64_t)c[i + 2] - w[i + 2])
            return BK_TABLE_E_MF_OVERLAP3;
    }
    for (int i = 0; i < BK_FUZZY_SETS; i++) {
        s->c[i] = c[i];
        s->w[i] = w[i];
        s->r[i] = (UINT64_C(1) << 62) / (uint64_t)w[i];
        s->hi[i] = (int64_t)c[i] + w[i];
    }
    /* The membership sum is piecewise linear with breakpoints at the centres and
     * support edges: its minimum over [-1, 1] is at one of them or at ±1. */
    for (int k = -1; k < 3 * BK_FUZZY_SETS; k++) {
        int64_t x;
        if (k < 0)
            x = -ONE;
        else if (k == 0)
            x = ONE;
        else {
            int i = (k - 1) % BK_FUZZY_SETS, kind = (k - 1) / BK_FUZZY_SETS;
            x = kind == 0 ? c[i] : kind == 1 ? (int64_t)c[i] - w[i] : (int64_t)c[i] + w[i];
            if (x < -ONE || x > ONE)
                continue;
        }
        /* At or above the last upper edge every membership is 0 (and active() would
         * search past the last set): the sets do not cover x.  The C-vs-Python
         * validation property found such a table once passing (then j = 7, reading
         * beyond the arrays; the unit test's PL ending at +1 catches it under ASan). */
        if (x >= s->hi[BK_FUZZY_SETS - 1])
            return BK_TABLE_E_MF_COVERAGE;
        /* ordering and the i/i+2 rule hold here, so only sets j, j+1 can be non-zero:
         * the sum over all seven equals the sum of these two */
        int32_t mu[2];
        (void)active((int32_t)x, s, mu);
        if ((int64_t)mu[0] + mu[1] < COVER_MIN)
            return BK_TABLE_E_MF_COVERAGE;
    }
    return BK_TABLE_OK;
}

static int gain_ok(int32_t g)
{
    return g >= 0;
}

bk_table_status_t bk_fuzzy_init(bk_fuzzy_t *f, const bk_fuzzy_params_t *p)
{
    bk_fuzzy_sets_t se, sde;
    bk_table_status_t st;
    memset(f, 0, sizeof *f); /* a rejected scheduler is all zero (schedules zero gains) */
    if (p->scale_e <= 0 || p->scale_de <= 0)
        return BK_TABLE_E_SCALE_RANGE;
    if ((st = check_sets(p->c_e, p->w_e, &se)) != BK_TABLE_OK)
        return st;
    if ((st = check_sets(p->c_de, p->w_de, &sde)) != BK_TABLE_OK)
        return st;
    if (p->rule_mask == 0)
        return BK_TABLE_E_RULE_EMPTY;
    if (p->rule_mask >> BK_FUZZY_CELLS)
        return BK_TABLE_E_RULE_MASK;
    for (int k = 0; k < BK_FUZZY_CELLS; k++) {
        int present = (int)((p->rule_mask >> k) & 1u);
        for (int g = 0; g < 3; g++) {
            if (!present && p->rule_k[k][g] != 0)
                return BK_TABLE_E_RULE_UNUSED_NONZERO;
            if (!gain_ok(p->rule_k[k][g]))
                return BK_TABLE_E_GAIN_RANGE;
        }
    }
    for (int g = 0; g < 3; g++)
        if (!gain_ok(p->fallback[g]))
            return BK_TABLE_E_GAIN_RANGE;
    f->p = *p;
    f->e = se;
    f->de = sde;
    return BK_TABLE_OK;
}

/* One candidate cell k0 + off = (je + a, jd + b), off = 7a + b: its α, or 0 when the
 * window win = mask >> k0 has no rule there.  A zero membership (including the j + 1 = 7
 * "set" past PL) gives α = 0, and a cell with α = 0 is neither summed nor read, so the
 * cell is ≤ 48 whenever rule_k is read.
 * α ≤ 2^30, and α = 2^30 only if μ_e = μ_ė = 2^30, i.e. x is exactly a centre for both
 * inputs (μ = 2^30 needs d·R < 2^31, R ≥ 2^32: d = 0); the two active sets of an input
 * have distinct centres, so at most one of the four α is 2^30 and
 * den ≤ 2^30 + 3·(2^30 − 1) = 2^32 − 3: the sum fits uint32. */
static inline uint32_t alpha_of(int32_t me, int32_t md, uint32_t win, unsigned off)
{
    uint32_t al = (uint32_t)(((uint64_t)(uint32_t)me * (uint32_t)md + (UINT64_C(1) << 29)) >> 30);
    return al & (0u - ((win >> off) & 1u));
}

/* β·K of one candidate with α ≠ 0 added to the three sums (β = (α·r) >> 32 ≤ 2^30) */
#define ACCUMULATE(al, off)                                  \
    do {                                                     \
        if (al) {                                            \
            const uint64_t beta_ = ((uint64_t)(al)*r) >> 32; \
            acc0 += beta_ * (uint32_t)k[off][0];             \
            acc1 += beta_ * (uint32_t)k[off][1];             \
            acc2 += beta_ * (uint32_t)k[off][2];             \
        }                                                    \
    } while (0)

void bk_fuzzy_schedule(const bk_fuzzy_t *f, int32_t e, int32_t de, int32_t out[3])
{
    const bk_fuzzy_params_t *p = &f->p;
    int32_t me[2], md[2];
    int je = active(normalise(e, p->scale_e), &f->e, me);
    int jd = active(normalise(de, p->scale_de), &f->de, md);
    /* the four candidates' mask bits k0, k0 + 1, k0 + 7, k0 + 8 in one 64-bit shift
     * (k0 ≤ 48; bits past 48 are 0 in a validated mask) */
    const int k0 = je * BK_FUZZY_SETS + jd;
    const uint32_t win = (uint32_t)(p->rule_mask >> k0);
    const uint32_t a00 = alpha_of(me[0], md[0], win, 0);
    const uint32_t a01 = alpha_of(me[0], md[1], win, 1);
    const uint32_t a10 = alpha_of(me[1], md[0], win, BK_FUZZY_SETS);
    const uint32_t a11 = alpha_of(me[1], md[1], win, BK_FUZZY_SETS + 1);
    const uint32_t den = a00 + a01 + a10 + a11; /* ≤ 2^32 − 3 */
    if (den == 0) {
        out[0] = p->fallback[0];
        out[1] = p->fallback[1];
        out[2] = p->fallback[2];
        return;
    }
    /* Consequents are ≥ 0 (validated), so the sums are unsigned and rounding half up is
     * an add and a shift: Σβ·K ≤ 2^30·(2^31 − 1), the result ≤ max K_k fits int32. */
    const uint64_t r = bk_q62(den); /* ⌊2^62/den⌋ exactly; on the A9 without a divide (recip.h) */
    const int32_t(*k)[3] = p->rule_k + k0; /* rows k0 + off, read only where α ≠ 0 */
    uint64_t acc0 = 0, acc1 = 0, acc2 = 0;
    ACCUMULATE(a00, 0);
    ACCUMULATE(a01, 1);
    ACCUMULATE(a10, BK_FUZZY_SETS);
    ACCUMULATE(a11, BK_FUZZY_SETS + 1);
    out[0] = (int32_t)((acc0 + (UINT64_C(1) << 29)) >> 30);
    out[1] = (int32_t)((acc1 + (UINT64_C(1) << 29)) >> 30);
    out[2] = (int32_t)((acc2 + (UINT64_C(1) << 29)) >> 30);
}

void bk_fuzzy_schedule_batch(const bk_fuzzy_t *f, const int32_t *e, const int32_t *de, int32_t *out,
                             size_t n)
{
    for (size_t i = 0; i < n; i++)
        bk_fuzzy_schedule(f, e[i], de[i], out + 3 * i);
}

size_t bk_fuzzy_params_sizeof(void)
{
    return sizeof(bk_fuzzy_params_t);
}

size_t bk_fuzzy_sizeof(void)
{
    return sizeof(bk_fuzzy_t);
}
