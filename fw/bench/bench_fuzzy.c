/* Benchmark driver for the fuzzy gain scheduler (tests/bench/bench_fuzzy.py).
 *
 *   bench_fuzzy KIND N     schedule N samples with the compiled-in default table of KIND
 *                          (2 fuzzy-PID, 3 FOPID), cycling over its six joints; inputs
 *                          from an LCG (e within ±2 rad, ė within ±8 rad/s, Q16.16)
 *   bench_fuzzy KIND N t   the same, then print ns per call (monotonic clock)
 * Instruction counts come from running it twice with different N under callgrind
 * (x86-64) or qemu -singlestep (ARMv7) and differencing, so set-up cancels. */
#define _POSIX_C_SOURCE 199309L /* clock_gettime under -std=c11 */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "beearm/tables.h"

static bk_table_t table;

int main(int argc, char **argv)
{
    if (argc < 3)
        return 2;
    size_t len;
    const uint8_t *img = bk_table_default_image((uint32_t)atoi(argv[1]), &len);
    if (!img || bk_table_parse(img, len, &table, NULL) != BK_TABLE_OK ||
        table.kind == BK_TABLE_KIND_PID)
        return 2;
    long n = atol(argv[2]);
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    uint32_t x = 1u;
    int32_t out[3];
    volatile int32_t sink = 0;
    for (long i = 0; i < n; i++) {
        x = x * 1664525u + 1013904223u;
        int32_t e = (int32_t)(x >> 14) - (1 << 17);
        int32_t de = (int32_t)(x & 0xFFFFFu) - (1 << 19);
        bk_fuzzy_schedule(&table.fuzzy[i % BK_TABLE_JOINTS], e, de, out);
        sink += out[0];
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    if (argc > 3)
        printf("%.1f\n",
               ((double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec)) /
                   (double)n);
    return 0;
}
