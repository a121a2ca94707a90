/* Global-timer cycles to nanoseconds without a 64-bit division (gtimer.h; the conversion
 * alone, free of MMIO and board.h, so fw/tests/test_gtimer.c runs it on the host).
 *
 *   ns(c) = ⌊c·10^9 / f⌋ mod 2^64,  f = PERIPHCLK in Hz (a compile-time constant)
 *
 * The Cortex-A9 has no divide instruction, and GCC lowers a 64-bit `/` or `%` even by a
 * constant to libgcc's __aeabi_uldivmod; the former `c/f·10^9 + (c%f)·10^9/f` made two
 * such calls per read, four reads per control tick.  Here:
 *
 *   1. reduce the ratio: 10^9 = 2^9·5^9, so gcd(10^9, f) = 2^a·5^b (a = min(9, v2(f)),
 *      b = min(9, v5(f))), N = 10^9/gcd, D = f/gcd; 10^9/f = N/D.  DE1-SoC: f =
 *      231.25 MHz = 2^4·5^8·37, N/D = 160/37; emulated board: f = 100 MHz, N/D = 10/1.
 *   2. c = q·D + r (0 ≤ r < D), so c·N/D = q·N + r·N/D with q·N an integer, hence
 *      ⌊c·N/D⌋ = q·N + ⌊r·N/D⌋ exactly (and mod 2^64 both sides agree, so the result is
 *      the former expression's for every 64-bit c, wrap-around included — which needs
 *      c·10^9/f ≥ 2^64, i.e. > 580 years of uptime at 1 GHz).
 *   3. q, r by schoolbook long division of c in digits of 32, 16 and 16 bits by D: every
 *      step divides a value < D·2^16 ≤ 2^32 (D ≤ 2^16, asserted) by the constant D, a
 *      32-bit division that the compiler turns into a multiply-high and a shift (exact
 *      for every 32-bit dividend by Granlund–Montgomery); the partial remainder of each
 *      step is < D, so the next digit's dividend r·2^16 + digit < D·2^16 again.
 *      ⌊r·N/D⌋: r·N < D·N < 2^32 (asserted), one more 32-bit constant division.
 *      D = 1 folds the whole thing to c·N.
 *
 * Checked against the 64-bit division formula in fw/tests/test_gtimer.c for both boards'
 * f and five other clocks (natively and as Cortex-A9 code under qemu): boundary vectors,
 * every c < 2^20, 2^19 low words under each of six high words, 10^6 random counts;
 * --exhaustive adds every low word under four high words at 231.25 MHz.
 * Cost on the A9 (231.25 MHz): 4 multiply-high constant divisions and a 64×32 multiply,
 * ≈ 48 straight-line instructions, no calls; 54 per conversion in a loop under
 * qemu-arm -singlestep against 511 for the two __aeabi_uldivmod calls it replaces. */
#ifndef BEEARM_HPS_GTIMER_NS_H
#define BEEARM_HPS_GTIMER_NS_H

#include <stdint.h>

#define BK_NS_P2_(f) (((f) & (0u - (f))) < 512u ? ((f) & (0u - (f))) : 512u)
#define BK_NS_P5_(f)                 \
    ((f) % 1953125u == 0  ? 1953125u \
     : (f) % 390625u == 0 ? 390625u  \
     : (f) % 78125u == 0  ? 78125u   \
     : (f) % 15625u == 0  ? 15625u   \
     : (f) % 3125u == 0   ? 3125u    \
     : (f) % 625u == 0    ? 625u     \
     : (f) % 125u == 0    ? 125u     \
     : (f) % 25u == 0     ? 25u      \
     : (f) % 5u == 0      ? 5u       \
                          : 1u)
/* gcd(10^9, f); the reduced ratio 10^9/f = BK_NS_NUM(f) / BK_NS_DEN(f) */
#define BK_NS_GCD(f) (BK_NS_P2_(f) * BK_NS_P5_(f))
#define BK_NS_NUM(f) (1000000000u / BK_NS_GCD(f))
#define BK_NS_DEN(f) ((uint32_t)(f) / BK_NS_GCD(f))

/* ⌊c·num/den⌋ mod 2^64 for 1 ≤ den ≤ 2^16, num·den < 2^32: inline with constant num and
 * den, so every `/` and `%` here is a 32-bit division by a constant (no library call). */
static inline uint64_t bk_cycles_scale(uint64_t c, uint32_t num, uint32_t den)
{
    uint32_t hi = (uint32_t)(c >> 32), lo = (uint32_t)c;
    uint32_t q1 = hi / den, t = ((hi % den) << 16) | (lo >> 16);
    uint32_t q2 = t / den, u = ((t % den) << 16) | (lo & 0xFFFFu);
    uint32_t q3 = u / den, r = u % den;
    uint64_t q = ((uint64_t)q1 << 32) | (q2 << 16) | q3; /* q2, q3 < 2^16 */
    return q * num + r * num / den;
}

#define BK_CYCLES_TO_NS(c, f) bk_cycles_scale((c), BK_NS_NUM(f), BK_NS_DEN(f))

#endif
