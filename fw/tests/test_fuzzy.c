/* Unit tests of the TS fuzzy gain scheduler (fw/src/fuzzy.c): exact outputs at set
 * centres, fallback, saturation, convexity and monotonicity on pseudo-random inputs, and
 * one rejection per validation reason.  Bit-exactness against the Python reference on
 * 10^5+ random vectors is tests/test_fuzzy.py (ctypes). */
#include <string.h>

#include "beearm/fuzzy.h"
#include "check.h"

#define ONE BK_FUZZY_ONE
#define N BK_FUZZY_SETS

/* xorshift32: deterministic vectors, the same on every target */
static uint32_t rng_state = 0x12345678u;
static uint32_t rnd(void)
{
    uint32_t x = rng_state;
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    return rng_state = x;
}

static int32_t rnd_i32(void)
{
    uint32_t u = rnd();
    return u <= (uint32_t)INT32_MAX ? (int32_t)u : -(int32_t)(~u) - 1;
}

/* Uniform partition: centres (i-3)/3, half-width = spacing (a Ruspini partition, sum 1).
 * scale = 4 (raw) makes the normalised input equal the raw signal: x = round(e·4/4). */
static void uniform(bk_fuzzy_params_t *p)
{
    memset(p, 0, sizeof *p);
    p->scale_e = 4;
    p->scale_de = 4;
    const int32_t sp = ONE / 3;
    for (int i = 0; i < N; i++) {
        int32_t c = (i - 3) * sp;
        p->c_e[i] = p->c_de[i] = c;
        p->w_e[i] = p->w_de[i] = sp;
    }
    p->c_e[0] = p->c_de[0] = -ONE;
    p->c_e[N - 1] = p->c_de[N - 1] = ONE;
    p->fallback[0] = 111;
    p->fallback[1] = 222;
    p->fallback[2] = 333;
}

static void set_rule(bk_fuzzy_params_t *p, int ie, int id, int32_t kp, int32_t ki, int32_t kd)
{
    int k = ie * N + id;
    p->rule_mask |= UINT64_C(1) << k;
    p->rule_k[k][0] = kp;
    p->rule_k[k][1] = ki;
    p->rule_k[k][2] = kd;
}

static void test_exact_at_centres(void)
{
    bk_fuzzy_params_t p;
    bk_fuzzy_t f;
    uniform(&p);
    for (int i = 0; i < N; i++)
        for (int j = 0; j < N; j++)
            set_rule(&p, i, j, 1000 * (i + 1), 100 * (j + 1), 7 * (i + j));
    CHECK_EQ_INT(bk_fuzzy_init(&f, &p), BK_TABLE_OK);
    int32_t out[3];
    for (int i = 0; i < N; i++) {
        for (int j = 0; j < N; j++) {
            bk_fuzzy_schedule(&f, p.c_e[i], p.c_de[j], out);
            CHECK_EQ_INT(out[0], 1000 * (i + 1));
            CHECK_EQ_INT(out[1], 100 * (j + 1));
            CHECK_EQ_INT(out[2], 7 * (i + j));
        }
    }
    /* halfway between AZ and PS on e, at AZ on ė: the mean of the two rules */
    bk_fuzzy_schedule(&f, (p.c_e[3] + p.c_e[4]) / 2, 0, out);
    CHECK_NEAR(out[0], (4000 + 5000) / 2.0, 1.0);
    /* saturation: any huge input is the outermost set */
    bk_fuzzy_schedule(&f, INT32_MAX, INT32_MIN, out);
    CHECK_EQ_INT(out[0], 7000);
    CHECK_EQ_INT(out[1], 100);
    CHECK_EQ_INT(bk_fuzzy_normalise(INT32_MAX, INT32_MAX), ONE);
    CHECK_EQ_INT(bk_fuzzy_normalise(INT32_MIN, INT32_MAX), -ONE);
}

static void test_fallback(void)
{
    bk_fuzzy_params_t p;
    bk_fuzzy_t f;
    uniform(&p);
    set_rule(&p, 3, 3, 5000, 600, 70); /* only AZ×AZ */
    CHECK_EQ_INT(bk_fuzzy_init(&f, &p), BK_TABLE_OK);
    int32_t out[3];
    bk_fuzzy_schedule(&f, 0, 0, out);
    CHECK_EQ_INT(out[0], 5000);
    bk_fuzzy_schedule(&f, ONE / 6, -ONE / 5, out); /* AZ still fires: the single rule */
    CHECK_EQ_INT(out[0], 5000);
    CHECK_EQ_INT(out[2], 70);
    bk_fuzzy_schedule(&f, ONE / 2, 0, out); /* NS/PS..PM only: no rule fires */
    CHECK_EQ_INT(out[0], 111);
    CHECK_EQ_INT(out[1], 222);
    CHECK_EQ_INT(out[2], 333);
}

static void test_convex_and_monotone(void)
{
    bk_fuzzy_params_t p;
    bk_fuzzy_t f;
    uniform(&p);
    /* Kp grows with the e row, Kd with the ė column: scheduled Kp is non-decreasing in e */
    for (int i = 0; i < N; i++)
        for (int j = 0; j < N; j++)
            set_rule(&p, i, j, 65536 + 9000 * i, 3000 + 11 * (i * j), 500 + 77 * j);
    CHECK_EQ_INT(bk_fuzzy_init(&f, &p), BK_TABLE_OK);
    int bad_range = 0, bad_mono = 0;
    for (int n = 0; n < 20000; n++) {
        int32_t e = rnd_i32() >> 1, de = rnd_i32() >> 1, out[3], out2[3];
        bk_fuzzy_schedule(&f, e, de, out);
        if (out[0] < 65536 || out[0] > 65536 + 9000 * 6 || out[2] < 500 || out[2] > 500 + 77 * 6)
            bad_range++;
        int32_t e2 = e + (int32_t)(rnd() >> 4);
        bk_fuzzy_schedule(&f, e2 < e ? e : e2, de, out2);
        if (out2[0] < out[0])
            bad_mono++;
    }
    CHECK_EQ_INT(bad_range, 0);
    CHECK_EQ_INT(bad_mono, 0);
}

static bk_table_status_t init_with(void (*mutate)(bk_fuzzy_params_t *))
{
    bk_fuzzy_params_t p;
    bk_fuzzy_t f;
    uniform(&p);
    set_rule(&p, 3, 3, 1, 2, 3);
    mutate(&p);
    bk_table_status_t st = bk_fuzzy_init(&f, &p);
    if (st != BK_TABLE_OK) {
        /* a rejected scheduler is all zero and schedules zero gains */
        int32_t out[3] = {9, 9, 9};
        bk_fuzzy_schedule(&f, 0, 0, out);
        CHECK(out[0] == 0 && out[1] == 0 && out[2] == 0);
    }
    return st;
}

static void m_none(bk_fuzzy_params_t *p)
{
    (void)p;
}
static void m_scale(bk_fuzzy_params_t *p)
{
    p->scale_de = 0;
}
static void m_centre(bk_fuzzy_params_t *p)
{
    p->c_e[6] = ONE + 1;
}
static void m_width_lo(bk_fuzzy_params_t *p)
{
    p->w_de[2] = (ONE >> 6) - 1;
}
static void m_width_hi(bk_fuzzy_params_t *p)
{
    p->w_e[3] = ONE + 1;
}
static void m_order(bk_fuzzy_params_t *p)
{
    p->c_e[3] = p->c_e[2];
}
static void m_edges(bk_fuzzy_params_t *p)
{
    p->w_e[3] = p->w_e[2] + ONE / 3;
} /* AZ swallows NS */
static void m_gap(bk_fuzzy_params_t *p)
{
    p->w_de[2] = ONE / 6;
    p->w_de[3] = ONE / 6; /* NS and AZ just touch */
}
static void m_overlap3(bk_fuzzy_params_t *p)
{
    p->w_e[1] = ONE / 3 + 2; /* NM reaches past AZ's left edge... */
    p->w_e[2] = ONE / 3 + 1; /* ...keeping the edges ordered */
}
static void m_coverage(bk_fuzzy_params_t *p)
{
    p->c_e[0] = -ONE + ONE / 8; /* NL no longer reaches -1 */
    p->w_e[0] = ONE / 8;
}
/* PL ends exactly at +1 (its upper edge is then not above x = +1): nothing covers the top.
 * The coverage check's search once ran past the seventh set here and read beyond the
 * arrays (ASan: stack-buffer-overflow in the sanitizer build). */
static void m_coverage_top(bk_fuzzy_params_t *p)
{
    p->c_e[6] = ONE - ONE / 8;
    p->w_e[6] = ONE / 8;
}
static void m_empty(bk_fuzzy_params_t *p)
{
    p->rule_mask = 0;
    p->rule_k[24][0] = 0;
    p->rule_k[24][1] = 0;
    p->rule_k[24][2] = 0;
}
static void m_mask(bk_fuzzy_params_t *p)
{
    p->rule_mask |= UINT64_C(1) << 49;
}
static void m_unused(bk_fuzzy_params_t *p)
{
    p->rule_k[0][1] = 5;
}
static void m_gain(bk_fuzzy_params_t *p)
{
    p->rule_k[24][2] = -1;
}
static void m_fallback(bk_fuzzy_params_t *p)
{
    p->fallback[1] = -7;
}

static void test_validation_reasons(void)
{
    CHECK_EQ_INT(init_with(m_none), BK_TABLE_OK);
    CHECK_EQ_INT(init_with(m_scale), BK_TABLE_E_SCALE_RANGE);
    CHECK_EQ_INT(init_with(m_centre), BK_TABLE_E_MF_CENTRE_RANGE);
    CHECK_EQ_INT(init_with(m_width_lo), BK_TABLE_E_MF_WIDTH_RANGE);
    CHECK_EQ_INT(init_with(m_width_hi), BK_TABLE_E_MF_WIDTH_RANGE);
    CHECK_EQ_INT(init_with(m_order), BK_TABLE_E_MF_ORDER);
    CHECK_EQ_INT(init_with(m_edges), BK_TABLE_E_MF_ORDER);
    CHECK_EQ_INT(init_with(m_gap), BK_TABLE_E_MF_NO_OVERLAP);
    CHECK_EQ_INT(init_with(m_overlap3), BK_TABLE_E_MF_OVERLAP3);
    CHECK_EQ_INT(init_with(m_coverage), BK_TABLE_E_MF_COVERAGE);
    CHECK_EQ_INT(init_with(m_coverage_top), BK_TABLE_E_MF_COVERAGE);
    CHECK_EQ_INT(init_with(m_empty), BK_TABLE_E_RULE_EMPTY);
    CHECK_EQ_INT(init_with(m_mask), BK_TABLE_E_RULE_MASK);
    CHECK_EQ_INT(init_with(m_unused), BK_TABLE_E_RULE_UNUSED_NONZERO);
    CHECK_EQ_INT(init_with(m_gain), BK_TABLE_E_GAIN_RANGE);
    CHECK_EQ_INT(init_with(m_fallback), BK_TABLE_E_GAIN_RANGE);
}

int main(void)
{
    test_exact_at_centres();
    test_fallback();
    test_convex_and_monotone();
    test_validation_reasons();
    return check_summary();
}
