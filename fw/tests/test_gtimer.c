/* Unit test of fw/port/hps/gtimer_ns.h, the division-free global-timer cycles → ns of the
 * HPS images (bk_gtimer_ns: bk_osal_now_ns, the tick's execution time): it must equal the
 * former 64-bit division formula c/f·10^9 + (c%f)·10^9/f for every count.
 *
 *   test_gtimer               default, for the DE1-SoC's 231.25 MHz, the emulated board's
 *                             100 MHz (and, fewer, for other clocks: other reduced ratios
 *                             N/D): every c < 2^20 and c = 2^k + j (|j| ≤ 3), the long
 *                             division's digit boundaries m·D·2^16 + j and m·D·2^32 + j,
 *                             multiples of f ± 1, the top of the range, the first and last
 *                             2^18 low words under six high words, and 10^6 random counts
 *                             (fixed seed, uniform and log-uniform)
 *   test_gtimer --exhaustive  additionally every low word (2^32) under four high words
 *                             (0, 1, 0x12345, 2^32 − 1) at 231.25 MHz
 *
 * The cross-compiled build runs under qemu (tests/fw/test_fw_units.py), i.e. with the
 * Cortex-A9 code the compiler emits for the constant divisions. */
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "../port/hps/gtimer_ns.h"
#include "check.h"


typedef struct {
    const char *name;
    uint32_t f, num, den;
    uint64_t (*conv)(uint64_t);
} clk_t;

#define CLOCK(id, F)                                                              \
    static uint64_t conv_##id(uint64_t c)                                         \
    {                                                                             \
        return BK_CYCLES_TO_NS(c, F);                                             \
    }                                                                             \
    static const clk_t clk_##id = {#F, F, BK_NS_NUM(F), BK_NS_DEN(F), conv_##id}; \
    _Static_assert(BK_NS_DEN(F) <= 65536u, "den range");                          \
    _Static_assert((uint64_t)BK_NS_NUM(F) * BK_NS_DEN(F) < (UINT64_C(1) << 32), "nd")

CLOCK(de1soc, 231250000u); /* N/D = 160/37 */
CLOCK(emu, 100000000u); /* 10/1 */
CLOCK(c200, 200000000u); /* 5/1 */
CLOCK(c12288, 12288000u); /* 15625/192 */
CLOCK(c33, 33000000u); /* 1000/33 */
CLOCK(c1000, 1000000000u); /* 1/1 */
CLOCK(c6553, 65536000u); /* 15625/1024 */

static uint64_t ref_ns(uint64_t c, uint32_t f)
{
    return c / f * 1000000000u + (c % f) * 1000000000u / f;
}

static unsigned long long n_cmp, n_bad;

static void one(const clk_t *k, uint64_t c)
{
    n_cmp++;
    uint64_t got = k->conv(c), want = ref_ns(c, k->f);
    if (got != want && n_bad++ < 5)
        printf("%s: ns(%llu) = %llu, want %llu\n", k->name, (unsigned long long)c,
               (unsigned long long)got, (unsigned long long)want);
}

static void test_ratio(void)
{
    /* N/D is the reduced 10^9/f: N·f == 10^9·D and gcd(N, D) = 1 (no common 2 or 5) */
    const clk_t *all[] = {&clk_de1soc, &clk_emu,   &clk_c200, &clk_c12288,
                          &clk_c33,    &clk_c1000, &clk_c6553};
    for (size_t i = 0; i < sizeof all / sizeof all[0]; i++) {
        const clk_t *k = all[i];
        CHECK((uint64_t)k->num * k->f == UINT64_C(1000000000) * k->den);
        CHECK(!((k->num % 2 == 0 && k->den % 2 == 0) || (k->num % 5 == 0 && k->den % 5 == 0)));
    }
    CHECK_EQ_INT(clk_de1soc.num, 160);
    CHECK_EQ_INT(clk_de1soc.den, 37);
    CHECK_EQ_INT(clk_emu.num, 10);
    CHECK_EQ_INT(clk_emu.den, 1);
    CHECK_EQ_INT(clk_c12288.den, 192);
    CHECK_EQ_INT(clk_c6553.den, 1024);
}

static void test_clock(const clk_t *k, unsigned bits, unsigned n_random)
{
    n_cmp = n_bad = 0;
    for (uint64_t c = 0; c < (UINT64_C(1) << (bits + 2)); c++)
        one(k, c);
    for (int e = 0; e < 64; e++)
        for (int j = -3; j <= 3; j++)
            one(k, (UINT64_C(1) << e) + (uint64_t)(int64_t)j);
    for (int j = 0; j < 64; j++)
        one(k, UINT64_MAX - (uint64_t)j);
    /* digit boundaries of the long division: multiples of D·2^16 and D·2^32 ± 2 */
    for (uint64_t m = 1; m < 4096; m++)
        for (int j = -2; j <= 2; j++) {
            one(k, m * k->den * 65536u + (uint64_t)(int64_t)j);
            one(k, (m * k->den << 32) + (uint64_t)(int64_t)j);
            one(k, m * check_rnd64() % (UINT64_MAX / k->den) * k->den + (uint64_t)(int64_t)j);
        }
    /* multiples of f (whole seconds) ± 1, up to ~2^62 cycles */
    for (uint64_t s = 1; s < (UINT64_C(1) << 62) / k->f; s = s * 3 + 1)
        for (int j = -1; j <= 1; j++)
            one(k, s * k->f + (uint64_t)(int64_t)j);
    /* 2^bits low words at each end under several high words */
    const uint32_t his[] = {1u, 36u, 37u, 0x12345u, 0x7FFFFFFFu, 0xFFFFFFFFu};
    for (size_t h = 0; h < sizeof his / sizeof his[0]; h++)
        for (uint32_t lo = 0; lo < (1u << bits); lo++) {
            one(k, ((uint64_t)his[h] << 32) | lo);
            one(k, ((uint64_t)his[h] << 32) | (0xFFFFFFFFu - lo));
        }
    for (unsigned i = 0; i < n_random; i++) {
        uint64_t r = check_rnd64();
        one(k, i & 1u ? r : r >> (check_rnd64() & 63u));
    }
    printf("%s: %llu counts compared\n", k->name, n_cmp);
    CHECK_EQ_INT(n_bad, 0);
}

static void test_exhaustive(void)
{
    const uint32_t his[] = {0u, 1u, 0x12345u, 0xFFFFFFFFu};
    for (size_t h = 0; h < sizeof his / sizeof his[0]; h++) {
        n_cmp = n_bad = 0;
        uint32_t lo = 0;
        do
            one(&clk_de1soc, ((uint64_t)his[h] << 32) | lo);
        while (++lo != 0);
        printf("exhaustive hi=0x%x: %llu counts compared\n", his[h], n_cmp);
        CHECK_EQ_INT(n_bad, 0);
    }
}

int main(int argc, char **argv)
{
    test_ratio();
    test_clock(&clk_de1soc, 18, 1000000u);
    test_clock(&clk_emu, 18, 1000000u);
    test_clock(&clk_c200, 14, 100000u);
    test_clock(&clk_c12288, 14, 100000u);
    test_clock(&clk_c33, 14, 100000u);
    test_clock(&clk_c1000, 14, 100000u);
    test_clock(&clk_c6553, 14, 100000u);
    if (argc > 1 && strcmp(argv[1], "--exhaustive") == 0)
        test_exhaustive();
    return check_summary();
}
