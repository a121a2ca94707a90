/* Host entry points of the feedforward (see beearm/feedforward.h) on a parsed, opaque
 * bk_table_t — for the ctypes bindings (host/beearm/native/feedforward.py) and the tests.
 * Host-only glue (fw/Makefile HOST_SRC), never in a board image. */
#include <stddef.h>

#include "beearm/feedforward.h"
#include "beearm/tables.h"

int32_t bk_table_ff_on(const bk_table_t *t);
void bk_table_ff_run(const bk_table_t *t, size_t n, const int32_t *q, const int32_t *qd,
                     const int32_t *qdd, int32_t *u);
void bk_table_ff_duty_run(const bk_table_t *t, size_t n, const double *q, const double *qd,
                          const double *qdd, double *u);
void bk_ff_regressor_run(size_t n, const double *q, double *Y);
void bk_ff_gravity_run(size_t n, const double *theta, const double *q, double *g);
void bk_ff_quantise_run(size_t n, const double *u, int32_t *out);

int32_t bk_table_ff_on(const bk_table_t *t)
{
    return t->ff_on;
}

/* n set-points (n × 6 each, Q16.16) → n × 6 feedforward duties (Q16.16), as the runtime
 * computes them for a table with feedforward (zeros when it has none). */
void bk_table_ff_run(const bk_table_t *t, size_t n, const int32_t *q, const int32_t *qd,
                     const int32_t *qdd, int32_t *u)
{
    for (size_t k = 0; k < n; k++) {
        const size_t o = k * BK_FF_JOINTS;
        if (t->ff_on) {
            bk_ff_step(t->ff, t->gravity, &q[o], &qd[o], &qdd[o], &u[o]);
        } else {
            for (int j = 0; j < BK_FF_JOINTS; j++)
                u[o + (size_t)j] = 0;
        }
    }
}

/* n evaluations of the double part: u (n × 6) from doubles, for the twin tests. */
void bk_table_ff_duty_run(const bk_table_t *t, size_t n, const double *q, const double *qd,
                          const double *qdd, double *u)
{
    for (size_t k = 0; k < n; k++) {
        const size_t o = k * BK_FF_JOINTS;
        bk_ff_duty(t->ff, t->gravity, &q[o], &qd[o], &qdd[o], &u[o]);
    }
}

void bk_ff_regressor_run(size_t n, const double *q, double *Y)
{
    for (size_t k = 0; k < n; k++)
        bk_ff_regressor(&q[k * BK_FF_JOINTS], &Y[k * BK_FF_JOINTS * BK_FF_THETA]);
}

void bk_ff_gravity_run(size_t n, const double *theta, const double *q, double *g)
{
    for (size_t k = 0; k < n; k++)
        bk_ff_gravity(theta, &q[k * BK_FF_JOINTS], &g[k * BK_FF_JOINTS]);
}

void bk_ff_quantise_run(size_t n, const double *u, int32_t *out)
{
    for (size_t k = 0; k < n; k++)
        out[k] = bk_ff_quantise(u[k]);
}
