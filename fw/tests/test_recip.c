/* Unit test of fw/src/recip.h, the division-free ⌊2^62 / den⌋ of the fuzzy scheduler's
 * per-tick normalisation (fuzzy.c): it must equal the 64-bit division for every den the
 * scheduler can produce (1 ≤ den ≤ 2^32 − 3, fuzzy.c) — the Python twin divides exactly.
 *
 *   test_recip                default: the seed table against its formula; the 32-bit
 *                             reciprocal v(d) on the edges and every 2^31/2^20-th d plus
 *                             random d; ⌊2^62/den⌋ on every power of two ± 0, 1, 2, the
 *                             range ends and 10^7 random den (fixed seed: 5·10^6 uniform
 *                             in [1, 2^32), 5·10^6 log-uniform, so every magnitude is hit)
 *   test_recip --exhaustive [K N]  additionally every d ∈ [2^31, 2^32) for v(d) and every
 *                             den ∈ [1, 2^32) for the quotient (part K of N: den ≡ K mod N)
 *
 * A mismatch prints the first failing input; each group is one CHECK (the count of
 * inputs compared is printed). */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "../src/recip.h"
#include "check.h"


static uint32_t ref_word(uint32_t d)
{
    return (uint32_t)(UINT64_MAX / d - (UINT64_C(1) << 32));
}

static uint64_t ref62(uint32_t den)
{
    return (UINT64_C(1) << 62) / den;
}

static unsigned long long n_word, n_q, bad_word, bad_q;

static void one_word(uint32_t d)
{
    n_word++;
    uint32_t got = bk_recip_word(d), want = ref_word(d);
    if (got != want && bad_word++ == 0)
        printf("recip_word(0x%08x) = 0x%08x, want 0x%08x\n", d, got, want);
}

static void one_q(uint32_t den)
{
    n_q++;
    uint64_t got = bk_recip62(den), want = ref62(den);
    if (got != want && bad_q++ == 0)
        printf("recip62(%u) = %llu, want %llu\n", den, (unsigned long long)got,
               (unsigned long long)want);
}

static void test_table(void)
{
    const uint32_t num = (UINT32_C(1) << 24) - (UINT32_C(1) << 14) + (UINT32_C(1) << 9);
    int bad = 0;
    for (uint32_t i = 0; i < 512; i++)
        bad += bk_recip_tab[i] != num / (512u + i);
    CHECK_EQ_INT(bad, 0);
}

static void test_word(void)
{
    n_word = bad_word = 0;
    /* the ends, every table-interval boundary ± 1, and a stride over the whole range */
    for (uint32_t i = 0; i <= 512; i++) {
        uint64_t b = (UINT64_C(512) + i) << 22;
        for (int k = -2; k <= 2; k++) {
            uint64_t d = b + (uint64_t)(int64_t)k;
            if (d >= (UINT64_C(1) << 31) && d <= UINT32_MAX)
                one_word((uint32_t)d);
        }
    }
    for (uint64_t d = UINT64_C(1) << 31; d <= UINT32_MAX; d += 2047) /* ≈ 10^6 */
        one_word((uint32_t)d);
    for (int k = 0; k < 1000000; k++)
        one_word((uint32_t)check_rnd64() | 0x80000000u);
    printf("recip_word: %llu d compared, %llu mismatches\n", n_word, bad_word);
    CHECK_EQ_INT(bad_word, 0);
}

static void test_edges(void)
{
    n_q = bad_q = 0;
    for (int k = 0; k < 32; k++) {
        int64_t p = (int64_t)1 << k;
        for (int64_t dl = -2; dl <= 2; dl++) {
            int64_t den = p + dl;
            if (den >= 1 && den <= (int64_t)UINT32_MAX)
                one_q((uint32_t)den);
        }
    }
    /* the range ends: 1, the largest den the scheduler can reach (2^32 − 3), 4·2^30 − 4,
     * 2^32 − 1; and the normalised-d boundaries of the seed table at every shift */
    const uint32_t ends[] = {1u,          2u,
                             3u,          0xFFFFFFFDu,
                             0xFFFFFFFCu, 0xFFFFFFFEu,
                             0xFFFFFFFFu, (1u << 30) + 1u,
                             3u << 30,    (3u << 30) - 1u,
                             0xC0000001u};
    for (size_t i = 0; i < sizeof ends / sizeof ends[0]; i++)
        one_q(ends[i]);
    for (int s = 0; s < 32; s++)
        for (uint32_t i = 0; i < 512; i += 37) {
            uint32_t d = (512u + i) << 22;
            one_q(d >> s);
            if ((d - 1u) >> s)
                one_q((d - 1u) >> s);
        }
    printf("recip62 edges: %llu den compared, %llu mismatches\n", n_q, bad_q);
    CHECK_EQ_INT(bad_q, 0);
}

static void test_random(void)
{
    n_q = bad_q = 0;
    for (int k = 0; k < 5000000; k++) {
        uint32_t den = (uint32_t)check_rnd64();
        one_q(den ? den : 1u);
    }
    for (int k = 0; k < 5000000; k++) {
        uint64_t x = check_rnd64();
        uint32_t den = (uint32_t)x >> (unsigned)((x >> 32) & 31u);
        one_q(den ? den : 1u);
    }
    printf("recip62 random: %llu den compared, %llu mismatches\n", n_q, bad_q);
    CHECK(n_q >= 10000000u);
    CHECK_EQ_INT(bad_q, 0);
}

static void test_exhaustive(uint32_t part, uint32_t nparts)
{
    n_word = bad_word = 0;
    for (uint64_t d = (UINT64_C(1) << 31) + part; d <= UINT32_MAX; d += nparts)
        one_word((uint32_t)d);
    printf("recip_word exhaustive part %u/%u: %llu d compared, %llu mismatches\n", part, nparts,
           n_word, bad_word);
    CHECK_EQ_INT(bad_word, 0);
    n_q = bad_q = 0;
    for (uint64_t den = part ? part : nparts; den <= UINT32_MAX; den += nparts)
        one_q((uint32_t)den);
    printf("recip62 exhaustive part %u/%u: %llu den compared, %llu mismatches\n", part, nparts, n_q,
           bad_q);
    CHECK_EQ_INT(bad_q, 0);
}

int main(int argc, char **argv)
{
    test_table();
    test_word();
    test_edges();
    test_random();
    if (argc > 1 && strcmp(argv[1], "--exhaustive") == 0) {
        uint32_t part = argc > 3 ? (uint32_t)strtoul(argv[2], NULL, 10) : 0u;
        uint32_t nparts = argc > 3 ? (uint32_t)strtoul(argv[3], NULL, 10) : 1u;
        if (nparts == 0 || part >= nparts)
            return 2;
        test_exhaustive(part, nparts);
    }
    return check_summary();
}
