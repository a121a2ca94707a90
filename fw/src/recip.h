/* Exact ⌊2^62 / den⌋ without a 64-bit division (private to fw/src; fw/tests/test_recip.c).
 *
 * The Cortex-A9 has no divide instruction: `(UINT64_C(1) << 62) / den` is a libgcc
 * __aeabi_uldivmod call (a shift-and-subtract loop, several hundred instructions).  Here
 * the same quotient comes from 32×32→64 multiplies, exactly, for every 1 ≤ den < 2^32:
 *
 *   1. normalise: s = clz(den), d = den·2^s ∈ [2^31, 2^32)  (so 2^62/den = 2^(62+s)/d);
 *   2. v = ⌊(2^64 − 1)/d⌋ − 2^32, the 32-bit reciprocal of Möller & Granlund, "Improved
 *      division by invariant integers", IEEE Trans. Computers 60(2), 2011, Algorithm 3:
 *      a seed v0 from a 512-entry table on the top 10 bits of d, one Newton step in
 *      32-bit words (v1), a third-order step (v2, with v2 ≤ v ≤ v2 + 1) and the exact
 *      adjustment of v2 by the sign of 2^64 − (2^32 + v2 + 1)·d;
 *   3. 2^(62+s) = (u1·2^32 + u0)·2^32 is divided by d in two 2-by-1 steps (the same
 *      paper, Algorithm 4: one multiply by v, then at most one −1 and one +1 correction
 *      from the exact remainder): high quotient word with remainder r1, then (r1, 0).
 *      Each step needs u1 < d (first: u1 ≤ 2^29 < 2^31 ≤ d; second: r1 < d) and returns
 *      the exact quotient word and remainder; the result is their concatenation.
 *
 * Exactness: step 3 is exact given the exact v (the paper proves Algorithm 4).  Checked
 * in fw/tests/test_recip.c against the divisions: v(d) on the table edges, a stride and
 * random d; ⌊2^62/den⌋ on powers of two ± 2, the range ends and 10^7 random den; and with
 * --exhaustive, v(d) for all 2^31 normalised d and ⌊2^62/den⌋ for all 2^32 − 1 den.
 * Cost: clz, one table load, 9 multiplies, a few adds and conditional corrections (≈ 58
 * Cortex-A9 instructions inlined) — no calls, no loops, no data-dependent trip count.
 * Integer only: the fuzzy scheduler is floating-point free (tests/control/test_fuzzy.py). */
#ifndef BEEARM_SRC_RECIP_H
#define BEEARM_SRC_RECIP_H

#include <stdint.h>

/* bk_recip_tab[i] = ⌊(2^24 − 2^14 + 2^9) / (512 + i)⌋: v0 for d10 = ⌊d/2^22⌋ = 512 + i */
static const uint16_t bk_recip_tab[512] = {
    32737, 32673, 32609, 32546, 32483, 32420, 32357, 32295, 32233, 32171, 32109, 32048, 31987,
    31926, 31865, 31805, 31744, 31684, 31625, 31565, 31506, 31447, 31388, 31329, 31271, 31212,
    31154, 31097, 31039, 30982, 30924, 30868, 30811, 30754, 30698, 30642, 30586, 30530, 30475,
    30419, 30364, 30309, 30255, 30200, 30146, 30092, 30038, 29984, 29930, 29877, 29824, 29771,
    29718, 29666, 29613, 29561, 29509, 29457, 29405, 29354, 29303, 29251, 29200, 29150, 29099,
    29049, 28998, 28948, 28898, 28849, 28799, 28750, 28700, 28651, 28602, 28554, 28505, 28457,
    28409, 28360, 28313, 28265, 28217, 28170, 28123, 28075, 28029, 27982, 27935, 27889, 27842,
    27796, 27750, 27704, 27658, 27613, 27568, 27522, 27477, 27432, 27387, 27343, 27298, 27254,
    27209, 27165, 27121, 27078, 27034, 26990, 26947, 26904, 26861, 26818, 26775, 26732, 26690,
    26647, 26605, 26563, 26521, 26479, 26437, 26395, 26354, 26312, 26271, 26230, 26189, 26148,
    26108, 26067, 26026, 25986, 25946, 25906, 25866, 25826, 25786, 25747, 25707, 25668, 25628,
    25589, 25550, 25511, 25473, 25434, 25395, 25357, 25319, 25281, 25242, 25205, 25167, 25129,
    25091, 25054, 25016, 24979, 24942, 24905, 24868, 24831, 24794, 24758, 24721, 24685, 24649,
    24612, 24576, 24540, 24504, 24469, 24433, 24397, 24362, 24327, 24291, 24256, 24221, 24186,
    24151, 24117, 24082, 24047, 24013, 23979, 23944, 23910, 23876, 23842, 23808, 23774, 23741,
    23707, 23674, 23640, 23607, 23574, 23541, 23508, 23475, 23442, 23409, 23377, 23344, 23312,
    23279, 23247, 23215, 23183, 23151, 23119, 23087, 23055, 23023, 22992, 22960, 22929, 22898,
    22866, 22835, 22804, 22773, 22742, 22711, 22681, 22650, 22619, 22589, 22559, 22528, 22498,
    22468, 22438, 22408, 22378, 22348, 22318, 22289, 22259, 22229, 22200, 22171, 22141, 22112,
    22083, 22054, 22025, 21996, 21967, 21938, 21910, 21881, 21853, 21824, 21796, 21767, 21739,
    21711, 21683, 21655, 21627, 21599, 21571, 21544, 21516, 21488, 21461, 21433, 21406, 21379,
    21352, 21324, 21297, 21270, 21243, 21216, 21190, 21163, 21136, 21110, 21083, 21056, 21030,
    21004, 20977, 20951, 20925, 20899, 20873, 20847, 20821, 20795, 20769, 20744, 20718, 20693,
    20667, 20642, 20616, 20591, 20566, 20540, 20515, 20490, 20465, 20440, 20415, 20390, 20366,
    20341, 20316, 20292, 20267, 20243, 20218, 20194, 20170, 20145, 20121, 20097, 20073, 20049,
    20025, 20001, 19977, 19953, 19930, 19906, 19882, 19859, 19835, 19812, 19789, 19765, 19742,
    19719, 19696, 19672, 19649, 19626, 19603, 19581, 19558, 19535, 19512, 19489, 19467, 19444,
    19422, 19399, 19377, 19354, 19332, 19310, 19288, 19265, 19243, 19221, 19199, 19177, 19155,
    19133, 19112, 19090, 19068, 19046, 19025, 19003, 18982, 18960, 18939, 18917, 18896, 18875,
    18854, 18832, 18811, 18790, 18769, 18748, 18727, 18706, 18686, 18665, 18644, 18623, 18603,
    18582, 18561, 18541, 18520, 18500, 18479, 18459, 18439, 18419, 18398, 18378, 18358, 18338,
    18318, 18298, 18278, 18258, 18238, 18218, 18199, 18179, 18159, 18139, 18120, 18100, 18081,
    18061, 18042, 18022, 18003, 17984, 17964, 17945, 17926, 17907, 17888, 17869, 17850, 17831,
    17812, 17793, 17774, 17755, 17736, 17718, 17699, 17680, 17662, 17643, 17624, 17606, 17587,
    17569, 17551, 17532, 17514, 17496, 17477, 17459, 17441, 17423, 17405, 17387, 17369, 17351,
    17333, 17315, 17297, 17279, 17261, 17244, 17226, 17208, 17191, 17173, 17155, 17138, 17120,
    17103, 17085, 17068, 17051, 17033, 17016, 16999, 16982, 16964, 16947, 16930, 16913, 16896,
    16879, 16862, 16845, 16828, 16811, 16794, 16778, 16761, 16744, 16727, 16711, 16694, 16677,
    16661, 16644, 16628, 16611, 16595, 16578, 16562, 16546, 16529, 16513, 16497, 16481, 16464,
    16448, 16432, 16416, 16400, 16384};

/* ⌊(2^64 − 1)/d⌋ − 2^32 for 2^31 ≤ d < 2^32 (Algorithm 3; all values mod 2^32). */
static inline uint32_t bk_recip_word(uint32_t d)
{
    uint32_t d0 = d & 1u;
    uint32_t d21 = (d >> 11) + 1u; /* ⌊d/2^11⌋ + 1 ≤ 2^21 */
    uint32_t d31 = (d >> 1) + d0; /* ⌈d/2⌉ */
    uint32_t v0 = bk_recip_tab[(d >> 22) - 512u];
    uint32_t v1 = (v0 << 4) - (uint32_t)(((uint64_t)(v0 * v0) * d21) >> 32) - 1u;
    /* e = 2^48 − v1·d31 + ⌊v1/2⌋·d0, which lies in [0, 2^32): computed mod 2^32 */
    uint32_t e = ((v1 >> 1) & (0u - d0)) - v1 * d31;
    uint32_t v2 = (v1 << 15) + (uint32_t)(((uint64_t)v1 * e) >> 33);
    /* v2 ≤ v ≤ v2 + 1, and v = v2 + 1 iff (2^32 + v2 + 1)·d < 2^64: the high word of
     * (v2 + 1)·d + d·2^32 is then 2^32 − 1 (else 0, mod 2^32); (v2 + 1)·d < 2^64. */
    uint64_t p = (uint64_t)v2 * d + d;
    uint32_t h = (uint32_t)(p >> 32) + d;
    return v2 - h;
}

/* (u1·2^32 + u0) / d for 2^31 ≤ d, u1 < d, v = bk_recip_word(d): the quotient (< 2^32),
 * the remainder in *rem (Algorithm 4; the first estimate q1 is at most one too large and
 * rarely one too small, both found from the remainder computed mod 2^32). */
static inline uint32_t bk_div_2by1(uint32_t u1, uint32_t u0, uint32_t d, uint32_t v, uint32_t *rem)
{
    uint64_t q = (uint64_t)v * u1 + (((uint64_t)(u1 + 1u) << 32) | u0); /* mod 2^64 */
    uint32_t q1 = (uint32_t)(q >> 32), q0 = (uint32_t)q;
    uint32_t r = u0 - q1 * d;
    if (r > q0) {
        q1 -= 1u;
        r += d;
    }
    if (r >= d) {
        q1 += 1u;
        r -= d;
    }
    *rem = r;
    return q1;
}

/* ⌊2^62 / den⌋ for 1 ≤ den < 2^32, exactly (den = 0 is undefined: clz). */
static inline uint64_t bk_recip62(uint32_t den)
{
    unsigned s = (unsigned)__builtin_clz(den);
    uint32_t d = den << s;
    uint32_t v = bk_recip_word(d);
    /* 2^(62+s) = (u1·2^32 + u0)·2^32 with u1·2^32 + u0 = 2^(30+s), u1 = 2^(s−2) < d */
    uint32_t u1 = (1u << s) >> 2;
    uint32_t u0 = s < 2u ? 0x40000000u << s : 0u;
    uint32_t r1, r0;
    uint32_t qh = bk_div_2by1(u1, u0, d, v, &r1);
    uint32_t ql = bk_div_2by1(r1, 0u, d, v, &r0);
    (void)r0;
    return ((uint64_t)qh << 32) | ql;
}

/* ⌊2^62/den⌋ as the fuzzy scheduler takes it per tick.  BK_WORD64: a target with 64-bit
 * registers (the x86-64 host build, AArch64) subtracts and divides 64-bit words in one
 * instruction each — fewer than the sequence above (≈ 90 x86-64 instructions) — while a
 * 32-bit target (the Cortex-A9, no divide at all) gets bk_recip62.  Both give the same
 * integer for every 1 ≤ den < 2^32 (fw/tests/test_recip.c), so the choice is invisible
 * to results.  -DBK_WORD64=0 forces the 32-bit code on any target (e.g. to run the host's
 * bit-exactness tests through it). */
#ifndef BK_WORD64
#if UINTPTR_MAX > 0xFFFFFFFFu
#define BK_WORD64 1
#else
#define BK_WORD64 0
#endif
#endif

static inline uint64_t bk_q62(uint32_t den)
{
#if BK_WORD64
    return (UINT64_C(1) << 62) / den;
#else
    return bk_recip62(den);
#endif
}

#endif
