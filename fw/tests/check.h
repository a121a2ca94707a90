/* Minimal unit-test harness for the firmware's C tests.
 *
 * Each test program includes this once, calls CHECK* in test functions, and returns
 * check_summary() from main().  The closing line is "N passed, N failed", which both
 * pytest (tests/test_fw_units.py) and CI read; a non-zero exit means a failure.
 * Header-only on purpose: the same file builds natively, under sanitizers, for the HPS
 * (qemu-arm) without a test framework dependency. */
#ifndef BEEARM_CHECK_H
#define BEEARM_CHECK_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>

static unsigned check_passed_, check_failed_;

#define CHECK(cond)                                                \
    do {                                                           \
        if (cond) {                                                \
            check_passed_++;                                       \
        } else {                                                   \
            check_failed_++;                                       \
            printf("FAIL %s:%d: %s\n", __FILE__, __LINE__, #cond); \
        }                                                          \
    } while (0)

#define CHECK_EQ_INT(a, b)                                                                       \
    do {                                                                                         \
        long long a_ = (long long)(a), b_ = (long long)(b);                                      \
        if (a_ == b_) {                                                                          \
            check_passed_++;                                                                     \
        } else {                                                                                 \
            check_failed_++;                                                                     \
            printf("FAIL %s:%d: %s == %s (%lld != %lld)\n", __FILE__, __LINE__, #a, #b, a_, b_); \
        }                                                                                        \
    } while (0)

#define CHECK_NEAR(a, b, tol)                                                           \
    do {                                                                                \
        double a_ = (double)(a), b_ = (double)(b);                                      \
        if (fabs(a_ - b_) <= (double)(tol)) {                                           \
            check_passed_++;                                                            \
        } else {                                                                        \
            check_failed_++;                                                            \
            printf("FAIL %s:%d: |%s - %s| = %.3g > %.3g\n", __FILE__, __LINE__, #a, #b, \
                   fabs(a_ - b_), (double)(tol));                                       \
        }                                                                               \
    } while (0)

/* xorshift64 (Marsaglia), fixed seed: the same random vectors on every target; one
 * stream per test program */
static uint64_t check_rng_state_ = 0x9E3779B97F4A7C15u;
static inline uint64_t check_rnd64(void)
{
    uint64_t x = check_rng_state_;
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    return check_rng_state_ = x;
}

static inline int check_summary(void)
{
    printf("%u passed, %u failed\n", check_passed_, check_failed_);
    return check_failed_ ? 1 : 0;
}

#endif
