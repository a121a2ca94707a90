/* Cost of one six-joint control tick (bk_ctrl_step) for each controller kind, on the
 * compiled-in default tables (PID, fuzzy-PID, ABC-fuzzy FOPID).  Built and run by
 * tests/bench/bench_control.py (natively for ns/tick, under valgrind --tool=callgrind
 * --toggle-collect=bk_ctrl_step --toggle-collect=bk_ff_step for instructions/tick).
 * A table with feedforward (IMAGE) adds the runtime's bk_ff_step of the set-point to
 * every tick, as fw/runtime/runtime.c does; the set-point's velocity and acceleration are
 * the triangle's slope (±1.5..3.5 rad/s) and a pseudo-random ±0.5 rad/s².
 *
 *   bench_ctrl KIND TICKS [REPEATS [IMAGE]]  ->  "kind=K ticks=N ns_per_tick=<median> min=<min>"
 *   IMAGE: a table image file (beearm export) instead of the compiled-in default of KIND.
 *
 * Inputs: targets on slow sinusoids, measurements lagging them with a deterministic
 * pseudo-random error of a few milliradians, so the scheduler visits changing cells and
 * the operators see realistic, non-zero data (every tick the same work as in service). */
#define _POSIX_C_SOURCE 199309L
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "beearm/ctrl.h"
#include "beearm/tables.h"

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    if (argc < 3) {
        fprintf(stderr, "usage: %s KIND TICKS [REPEATS]\n", argv[0]);
        return 2;
    }
    const uint32_t kind = (uint32_t)strtoul(argv[1], NULL, 10);
    const long ticks = strtol(argv[2], NULL, 10);
    const int repeats = argc > 3 ? atoi(argv[3]) : 1;
    size_t len = 0;
    const uint8_t *img = bk_table_default_image(kind, &len);
    static uint8_t file_img[65536];
    if (argc > 4) {
        FILE *f = fopen(argv[4], "rb");
        if (!f) {
            perror(argv[4]);
            return 2;
        }
        len = fread(file_img, 1, sizeof file_img, f);
        fclose(f);
        img = file_img;
    }
    static bk_table_t table;
    if (!img || bk_table_parse(img, len, &table, NULL) != BK_TABLE_OK || ticks <= 0 ||
        repeats <= 0 || repeats > 64) {
        fprintf(stderr, "bad kind %u / ticks / repeats\n", kind);
        return 2;
    }
    /* Precomputed inputs (the generator is not part of the measured cost). */
    enum {
        NIN = 4096
    };
    static int32_t tgt[NIN][BK_CTRL_JOINTS], meas[NIN][BK_CTRL_JOINTS];
    static int32_t vel[NIN][BK_CTRL_JOINTS], acc[NIN][BK_CTRL_JOINTS];
    uint32_t lcg = 12345u;
    for (int k = 0; k < NIN; k++)
        for (int j = 0; j < BK_CTRL_JOINTS; j++) {
            lcg = lcg * 1664525u + 1013904223u;
            int32_t phase = (int32_t)((k * (j + 3)) % 2048) - 1024; /* triangle, ±1024 */
            int32_t t = (phase < 0 ? -phase : phase) * 32; /* 0..0.5 rad */
            tgt[k][j] = t;
            meas[k][j] = t - 300 + (int32_t)(lcg >> 22); /* error -5..+11 mrad */
            vel[k][j] = (phase < 0 ? -1 : 1) * 32 * (j + 3) * 1000; /* the slope, Q16.16 rad/s */
            acc[k][j] = (int32_t)(lcg >> 16) - 32768; /* ±0.5 rad/s² */
        }
    double per[64];
    int32_t duty[BK_CTRL_JOINTS];
    int64_t sink = 0;
    static bk_ctrl_state_t st;
    static bk_ctrl_ff_t ff;
    for (int r = 0; r < repeats; r++) {
        bk_ctrl_reset(&st);
        double t0 = now_ns();
        for (long k = 0; k < ticks; k++) {
            const long i = k % NIN;
            for (int j = 0; j < BK_CTRL_JOINTS; j++)
                ff.dq_ref[j] = vel[i][j];
            if (table.ff_on)
                bk_ff_step(table.ff, table.gravity, tgt[i], vel[i], acc[i], ff.u);
            bk_ctrl_step(&st, &table, tgt[i], meas[i], &ff, duty);
            sink += duty[k % BK_CTRL_JOINTS];
        }
        per[r] = (now_ns() - t0) / (double)ticks;
    }
    qsort(per, (size_t)repeats, sizeof per[0], cmp_double);
    printf("kind=%u ticks=%ld ns_per_tick=%.1f min=%.1f sink=%lld\n", kind, ticks, per[repeats / 2],
           per[0], (long long)sink);
    return 0;
}
