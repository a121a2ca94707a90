/* Motion profiles: synchronised trapezoidal joint moves, Cartesian line/circle paths.
 *
 * Math, units and limits: beearm/trajectory.h and docs/trajectory.md.  This file follows
 * host/beearm/arm/trajectory.py operation by operation (same formulas, same evaluation order, IEEE
 * double, no fused multiply-add on either target) so the two agree to rounding, which
 * tests/arm/test_trajectory.py holds to <= 1e-12 on random vectors.  The key formulas:
 *   minimum time  T = D/v + v/a  (D/v >= v/a, i.e. D >= v^2/a without overflow)
 *                 T = 2 sqrt(D/a) otherwise (triangular);
 *   refit to T    v_c = 2D / (T + sqrt(T^2 - 4D/a)), t_a = min(v_c/a, T/2), with
 *                 T^2 - 4D/a = (T - T_i)(T + T_i) + (T_i^2 - 4D/a) (no cancellation);
 *   phase sync    1/V = max D_i/v_i, Q = 1/A = max D_i/a_i; s in [0, 1] planned as one
 *                 axis, axis i scaled by D_i (v_c,i = D_i v_s, a_i = D_i / Q).
 * Portable core: no OS, no I/O, no malloc. */
#include "beearm/trajectory.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "beearm/kinematics.h"

static int finite_pos(double x)
{
    return isfinite(x) && x > 0.0;
}

static int check_ts(double ts)
{
    if (ts == 0.0)
        return BK_TRAJ_OK;
    if (!(ts >= BK_TRAJ_TS_MIN && ts <= BK_TRAJ_TS_MAX))
        return BK_TRAJ_ETS; /* NaN too */
    return BK_TRAJ_OK;
}

/* Round T up to whole sample periods; the 1e-9 keeps an exact multiple exact. */
static int quantise(double *T, double ts, int64_t *n)
{
    if (*T > BK_TRAJ_T_MAX)
        return BK_TRAJ_ERANGE;
    if (ts == 0.0) {
        *n = 0;
        return BK_TRAJ_OK;
    }
    double nd = ceil(*T / ts - 1e-9);
    if (nd < 1.0)
        nd = *T > 0.0 ? 1.0 : 0.0; /* a move takes at least one period */
    *T = nd * ts;
    *n = (int64_t)nd;
    return BK_TRAJ_OK;
}

/* Minimum time of one axis; *ex = T_i^2 - 4D/a, which is (D/v - v/a)^2 or 0. */
static double min_time(double D, double v, double a, double *ex)
{
    double r = D / v, s = v / a;
    if (r >= s) { /* D >= v^2/a without overflow: reaches v_max */
        *ex = (r - s) * (r - s);
        return r + s;
    }
    *ex = 0.0;
    return 2.0 * sqrt(D / a);
}

/* Cruise velocity of distance D stretched from T_i to T >= T_i; the discriminant
 * T^2 - 4D/a is summed as (T - T_i)(T + T_i) + ex, two non-negative terms. */
static double cruise(double D, double T, double Ti, double ex)
{
    if (D == 0.0 || T == 0.0)
        return 0.0;
    return 2.0 * D / (T + sqrt((T - Ti) * (T + Ti) + ex));
}

/* Inputs already validated except the size of the move; fills p (n axes). */
static int fit_axes(bk_traj_joint *p, int n, const double *q0, const double *q1, const double *vmax,
                    const double *amax, double ts, int sync)
{
    int rc;
    p->n = n;
    p->sync = sync;
    p->ts = ts;
    for (int i = 0; i < n; i++) {
        double dq = q1[i] - q0[i];
        p->q0[i] = q0[i];
        p->q1[i] = q1[i];
        p->dist[i] = fabs(dq);
        if (!isfinite(p->dist[i]))
            return BK_TRAJ_EPOS;
        p->sgn[i] = dq < 0.0 ? -1.0 : 1.0;
    }
    if (sync == BK_TRAJ_SYNC_TIME) {
        double T = 0.0, Ti[BK_TRAJ_AXES], ex[BK_TRAJ_AXES];
        for (int i = 0; i < n; i++) {
            Ti[i] = min_time(p->dist[i], vmax[i], amax[i], &ex[i]);
            T = fmax(T, Ti[i]);
        }
        if ((rc = quantise(&T, ts, &p->n_periods)) != BK_TRAJ_OK)
            return rc;
        p->T = T;
        for (int i = 0; i < n; i++) {
            p->acc[i] = amax[i];
            p->vc[i] = cruise(p->dist[i], T, Ti[i], ex[i]);
            p->ta[i] = fmin(p->vc[i] / amax[i], 0.5 * T);
        }
    } else {
        double tv = 0.0, q = 0.0, T0, ex;
        for (int i = 0; i < n; i++) {
            tv = fmax(tv, p->dist[i] / vmax[i]);
            q = fmax(q, p->dist[i] / amax[i]);
        }
        if (tv * tv >= q && tv > 0.0) {
            T0 = tv + q / tv;
            ex = (tv - q / tv) * (tv - q / tv);
        } else {
            T0 = 2.0 * sqrt(q);
            ex = 0.0;
        }
        double T = T0;
        if ((rc = quantise(&T, ts, &p->n_periods)) != BK_TRAJ_OK)
            return rc;
        p->T = T;
        double vs = 0.0, ta = 0.0;
        int moving = T > 0.0 && q > 0.0;
        if (moving) {
            double root = T + sqrt((T - T0) * (T + T0) + ex); /* T^2 - 4Q, as in cruise() */
            vs = 2.0 / root;
            ta = fmin(2.0 * q / root, 0.5 * T);
        }
        for (int i = 0; i < n; i++) {
            p->vc[i] = moving ? p->dist[i] * vs : 0.0;
            p->acc[i] = moving ? p->dist[i] / q : 0.0;
            p->ta[i] = ta;
        }
    }
    return BK_TRAJ_OK;
}

/* A failed plan holds still: at q0 if it is finite, else at 0. */
static int fail_plan(bk_traj_joint *p, int n, const double *q0, int rc)
{
    memset(p, 0, sizeof *p);
    p->n = n;
    p->n_periods = -1;
    int ok = q0 != NULL;
    for (int i = 0; ok && i < n; i++)
        ok = isfinite(q0[i]);
    for (int i = 0; i < n; i++) {
        p->q0[i] = p->q1[i] = ok ? q0[i] : 0.0;
        p->sgn[i] = 1.0;
    }
    return rc;
}

int bk_traj_joint_plan(bk_traj_joint *plan, const double q0[BK_TRAJ_AXES],
                       const double q1[BK_TRAJ_AXES], const double vmax[BK_TRAJ_AXES],
                       const double amax[BK_TRAJ_AXES], double ts, int sync)
{
    const int n = BK_TRAJ_AXES;
    if (plan == NULL)
        return BK_TRAJ_ENULL;
    if (q0 == NULL || q1 == NULL || vmax == NULL || amax == NULL)
        return fail_plan(plan, n, q0, BK_TRAJ_ENULL);
    for (int i = 0; i < n; i++)
        if (!isfinite(q0[i]))
            return fail_plan(plan, n, q0, BK_TRAJ_EPOS);
    for (int i = 0; i < n; i++)
        if (!isfinite(q1[i]))
            return fail_plan(plan, n, q0, BK_TRAJ_EPOS);
    for (int i = 0; i < n; i++)
        if (!finite_pos(vmax[i]))
            return fail_plan(plan, n, q0, BK_TRAJ_ELIMIT);
    for (int i = 0; i < n; i++)
        if (!finite_pos(amax[i]))
            return fail_plan(plan, n, q0, BK_TRAJ_ELIMIT);
    if (check_ts(ts) != BK_TRAJ_OK)
        return fail_plan(plan, n, q0, BK_TRAJ_ETS);
    if (sync != BK_TRAJ_SYNC_TIME && sync != BK_TRAJ_SYNC_PHASE)
        return fail_plan(plan, n, q0, BK_TRAJ_EGEOM);
    int rc = fit_axes(plan, n, q0, q1, vmax, amax, ts, sync);
    return rc == BK_TRAJ_OK ? rc : fail_plan(plan, n, q0, rc);
}

void bk_traj_joint_eval(const bk_traj_joint *p, double t, double *q, double *qd, double *qdd)
{
    if (p == NULL || q == NULL)
        return;
    for (int i = 0; i < p->n; i++) {
        double x, v, ac;
        if (t >= p->T) {
            q[i] = p->q1[i];
            v = ac = 0.0;
        } else if (!(t > 0.0)) { /* t <= 0 or NaN: at the start */
            q[i] = p->q0[i];
            v = ac = 0.0;
        } else {
            double a = p->acc[i], ta = p->ta[i];
            if (t < ta) {
                x = 0.5 * (a * t) * t;
                v = a * t;
                ac = a;
            } else if (t <= p->T - ta) {
                x = p->vc[i] * (t - 0.5 * ta);
                v = p->vc[i];
                ac = 0.0;
            } else {
                double tau = p->T - t;
                x = p->dist[i] - 0.5 * (a * tau) * tau;
                v = a * tau;
                ac = -a;
            }
            q[i] = p->q0[i] + p->sgn[i] * x;
            v = p->sgn[i] * v;
            ac = p->sgn[i] * ac;
        }
        if (qd)
            qd[i] = v;
        if (qdd)
            qdd[i] = ac;
    }
}

/* ------------------------------------------------------------------------- paths */

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross3(const double a[3], const double b[3], double out[3])
{
    double r0 = a[1] * b[2] - a[2] * b[1];
    double r1 = a[2] * b[0] - a[0] * b[2];
    double r2 = a[0] * b[1] - a[1] * b[0];
    out[0] = r0;
    out[1] = r1;
    out[2] = r2;
}

static int finite3(const double v[3])
{
    return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]);
}

static int unit3(const double v[3], double out[3])
{
    if (!finite3(v))
        return BK_TRAJ_EGEOM;
    double n = sqrt(dot3(v, v));
    if (!(n > 1e-12))
        return BK_TRAJ_EGEOM;
    for (int i = 0; i < 3; i++)
        out[i] = v[i] / n;
    return BK_TRAJ_OK;
}

/* u from the world axis least aligned with n (first on ties), v = n x u. */
static int plane_from_normal(const double normal[3], double u[3], double v[3])
{
    double n[3], e[3];
    if (unit3(normal, n) != BK_TRAJ_OK)
        return BK_TRAJ_EGEOM;
    int k = 0;
    for (int i = 1; i < 3; i++)
        if (fabs(n[i]) < fabs(n[k]))
            k = i;
    for (int i = 0; i < 3; i++)
        e[i] = (i == k ? 1.0 : 0.0) - n[k] * n[i];
    if (unit3(e, u) != BK_TRAJ_OK)
        return BK_TRAJ_EGEOM;
    cross3(n, u, v);
    return BK_TRAJ_OK;
}

static int plane_from_axes(const double a1[3], const double a2[3], double u[3], double v[3])
{
    double perp[3];
    if (unit3(a1, u) != BK_TRAJ_OK || !finite3(a2))
        return BK_TRAJ_EGEOM;
    double wn = sqrt(dot3(a2, a2)), wu = dot3(a2, u);
    for (int i = 0; i < 3; i++)
        perp[i] = a2[i] - wu * u[i];
    if (!(sqrt(dot3(perp, perp)) > 1e-9 * wn))
        return BK_TRAJ_EGEOM;
    return unit3(perp, v);
}

static int check_rotation(const double R[9])
{
    for (int i = 0; i < 9; i++)
        if (!isfinite(R[i]))
            return BK_TRAJ_EGEOM;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double s = R[0 * 3 + i] * R[0 * 3 + j] + R[1 * 3 + i] * R[1 * 3 + j] +
                       R[2 * 3 + i] * R[2 * 3 + j];
            if (fabs(s - (i == j ? 1.0 : 0.0)) > BK_TRAJ_ORTHO_TOL)
                return BK_TRAJ_EGEOM;
        }
    double det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
                 R[2] * (R[3] * R[7] - R[4] * R[6]);
    if (fabs(det - 1.0) > BK_TRAJ_ORTHO_TOL)
        return BK_TRAJ_EGEOM;
    return BK_TRAJ_OK;
}

static int path_fail(bk_path *path, int rc)
{
    memset(path, 0, sizeof *path);
    path->kind = BK_PATH_NONE;
    path->prof.n_periods = -1;
    return rc;
}

/* One-axis profile 0 -> dist under speed/accel (already validated). */
static int path_profile(bk_path *path, double dist, double speed, double accel, double ts)
{
    const double zero = 0.0;
    return fit_axes(&path->prof, 1, &zero, &dist, &speed, &accel, ts, BK_TRAJ_SYNC_TIME);
}

int bk_path_line_init(bk_path *path, const double p0[3], const double p1[3], const double R[9],
                      double speed, double accel, double ts)
{
    int rc;
    if (path == NULL)
        return BK_TRAJ_ENULL;
    if (p0 == NULL || p1 == NULL || R == NULL)
        return path_fail(path, BK_TRAJ_ENULL);
    memset(path, 0, sizeof *path);
    if (!finite3(p0) || !finite3(p1))
        return path_fail(path, BK_TRAJ_EPOS);
    if (check_rotation(R) != BK_TRAJ_OK)
        return path_fail(path, BK_TRAJ_EGEOM);
    if (check_ts(ts) != BK_TRAJ_OK)
        return path_fail(path, BK_TRAJ_ETS);
    double d[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
    double length = sqrt(dot3(d, d));
    if (!isfinite(length))
        return path_fail(path, BK_TRAJ_EPOS);
    if (!finite_pos(speed) || !finite_pos(accel))
        return path_fail(path, BK_TRAJ_ELIMIT);
    if ((rc = path_profile(path, length, speed, accel, ts)) != BK_TRAJ_OK)
        return path_fail(path, rc);
    memcpy(path->p0, p0, sizeof path->p0);
    memcpy(path->p1, p1, sizeof path->p1);
    memcpy(path->R, R, sizeof path->R);
    path->length = length;
    path->kind = BK_PATH_LINE;
    return BK_TRAJ_OK;
}

int bk_path_circle_init(bk_path *path, const bk_circle_spec *c)
{
    int rc;
    if (path == NULL)
        return BK_TRAJ_ENULL;
    if (c == NULL)
        return path_fail(path, BK_TRAJ_ENULL);
    memset(path, 0, sizeof *path);
    if (!finite3(c->centre))
        return path_fail(path, BK_TRAJ_EPOS);
    if (!finite_pos(c->radius))
        return path_fail(path, BK_TRAJ_EGEOM);
    rc = c->by_axes ? plane_from_axes(c->axis_u, c->axis_v, path->u, path->v)
                    : plane_from_normal(c->normal, path->u, path->v);
    if (rc != BK_TRAJ_OK)
        return path_fail(path, rc);
    cross3(path->u, path->v, path->normal);
    if (check_rotation(c->R) != BK_TRAJ_OK)
        return path_fail(path, BK_TRAJ_EGEOM);
    /* exactly one of period / speed */
    if ((c->period != 0.0) == (c->speed != 0.0))
        return path_fail(path, BK_TRAJ_ELIMIT);
    double omega;
    if (c->period != 0.0) {
        if (!finite_pos(c->period))
            return path_fail(path, BK_TRAJ_ELIMIT);
        omega = BK_TRAJ_TWO_PI / c->period;
    } else {
        if (!finite_pos(c->speed))
            return path_fail(path, BK_TRAJ_ELIMIT);
        omega = c->speed / c->radius;
    }
    if (!finite_pos(c->accel))
        return path_fail(path, BK_TRAJ_ELIMIT);
    double alpha = c->accel / c->radius;
    if (!isfinite(c->turns) || !isfinite(c->phase))
        return path_fail(path, BK_TRAJ_EGEOM);
    if (check_ts(c->ts) != BK_TRAJ_OK)
        return path_fail(path, BK_TRAJ_ETS);
    if (!finite_pos(omega) || !finite_pos(alpha))
        return path_fail(path, BK_TRAJ_ELIMIT);
    const double zero = 0.0, sweep = BK_TRAJ_TWO_PI * c->turns;
    rc = fit_axes(&path->prof, 1, &zero, &sweep, &omega, &alpha, c->ts, BK_TRAJ_SYNC_TIME);
    if (rc != BK_TRAJ_OK)
        return path_fail(path, rc);
    memcpy(path->centre, c->centre, sizeof path->centre);
    memcpy(path->R, c->R, sizeof path->R);
    path->radius = c->radius;
    path->phase = c->phase;
    path->omega = omega;
    path->alpha = alpha;
    path->turns = c->turns;
    path->rotate = c->rotate != 0;
    path->kind = BK_PATH_CIRCLE;
    return BK_TRAJ_OK;
}

int bk_path_eval(const bk_path *path, double t, double T_out[16])
{
    double s = 0.0,
           Rm[9]; /* set by bk_traj_joint_eval; initialised for -O3 -Wmaybe-uninitialized */
    if (path == NULL || T_out == NULL)
        return BK_TRAJ_ENULL;
    if (path->kind != BK_PATH_LINE && path->kind != BK_PATH_CIRCLE)
        return BK_TRAJ_EGEOM;
    bk_traj_joint_eval(&path->prof, t, &s, NULL, NULL);
    const double *R = path->R;
    double p[3];
    if (path->kind == BK_PATH_LINE) {
        if (path->length > 0.0) {
            double f = s / path->length;
            for (int i = 0; i < 3; i++)
                p[i] =
                    s >= path->length ? path->p1[i] : path->p0[i] + f * (path->p1[i] - path->p0[i]);
        } else {
            memcpy(p, path->p0, sizeof p);
        }
    } else {
        double phi = path->phase + s, c = cos(phi), sn = sin(phi);
        for (int i = 0; i < 3; i++)
            p[i] = path->centre[i] + path->radius * (c * path->u[i] + sn * path->v[i]);
        if (path->rotate) {
            /* Rodrigues: Rot(n, s) = cos s I + sin s [n]x + (1 - cos s) n n^T, then x R */
            const double *n = path->normal;
            const double K[9] = {0.0, -n[2], n[1], n[2], 0.0, -n[0], -n[1], n[0], 0.0};
            double A[9], cs = cos(s), ss = sin(s);
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++)
                    A[i * 3 + j] =
                        cs * (i == j ? 1.0 : 0.0) + ss * K[i * 3 + j] + (1.0 - cs) * (n[i] * n[j]);
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++)
                    Rm[i * 3 + j] = A[i * 3 + 0] * path->R[0 * 3 + j] +
                                    A[i * 3 + 1] * path->R[1 * 3 + j] +
                                    A[i * 3 + 2] * path->R[2 * 3 + j];
            R = Rm;
        }
    }
    for (int i = 0; i < 3; i++) {
        T_out[i * 4 + 0] = R[i * 3 + 0];
        T_out[i * 4 + 1] = R[i * 3 + 1];
        T_out[i * 4 + 2] = R[i * 3 + 2];
        T_out[i * 4 + 3] = p[i];
    }
    T_out[12] = T_out[13] = T_out[14] = 0.0;
    T_out[15] = 1.0;
    return BK_TRAJ_OK;
}

/* ------------------------------------------------- Cartesian -> joint streaming */

static int stream_fail(bk_path_ik *s, int rc, int64_t index, int joint)
{
    s->status = rc;
    s->err_index = index;
    s->err_joint = joint;
    return rc;
}

/* IK of sample m (seeded with the previous solution) into q_out. */
static int stream_solve(bk_path_ik *s, int64_t m, const double seed[BK_TRAJ_AXES],
                        double q_out[BK_TRAJ_AXES])
{
    double T[16];
    int rc = bk_path_eval(s->path, (double)m * s->ts, T);
    if (rc != BK_TRAJ_OK)
        return stream_fail(s, rc, m, -1);
    rc = bk_ik_nearest(T, seed, q_out);
    if (rc < 0) {
        s->ik_status = rc;
        return stream_fail(s, BK_TRAJ_EIK, m, -1);
    }
    return BK_TRAJ_OK;
}

/* Sample m against m-1: jump first (a branch switch), then the velocity limit.  A jump
 * is a step beyond jump_max and beyond v_max * ts (a slow loop's legitimately large steps
 * are never one); the largest is named. */
static int stream_step(bk_path_ik *s, int64_t m, const double qa[BK_TRAJ_AXES],
                       const double qb[BK_TRAJ_AXES])
{
    int j = -1;
    double dmax = 0.0;
    for (int i = 0; i < BK_TRAJ_AXES; i++) {
        double d = fabs(qb[i] - qa[i]);
        double vstep = s->vmax[i] * s->ts * (1.0 + BK_TRAJ_LIMIT_RTOL);
        if (d > s->jump_max && d > vstep && d > dmax) {
            dmax = d;
            j = i;
        }
    }
    if (j >= 0)
        return stream_fail(s, BK_TRAJ_EJUMP, m, j);
    for (int i = 0; i < BK_TRAJ_AXES; i++)
        if (fabs(qb[i] - qa[i]) / s->ts > s->vmax[i] * (1.0 + BK_TRAJ_LIMIT_RTOL))
            return stream_fail(s, BK_TRAJ_EVEL, m, i);
    return BK_TRAJ_OK;
}

/* Acceleration of sample k from its neighbours (second difference). */
static int stream_acc(bk_path_ik *s, int64_t k, const double qa[BK_TRAJ_AXES],
                      const double qb[BK_TRAJ_AXES], const double qc[BK_TRAJ_AXES])
{
    for (int i = 0; i < BK_TRAJ_AXES; i++) {
        double acc = fabs((qc[i] - 2.0 * qb[i] + qa[i]) / (s->ts * s->ts));
        if (acc > s->amax[i] * (1.0 + BK_TRAJ_LIMIT_RTOL) + BK_TRAJ_ACC_ATOL)
            return stream_fail(s, BK_TRAJ_EACC, k, i);
    }
    return BK_TRAJ_OK;
}

int bk_path_ik_init(bk_path_ik *s, const bk_path *path, const double seed[BK_TRAJ_AXES],
                    const double vmax[BK_TRAJ_AXES], const double amax[BK_TRAJ_AXES],
                    double jump_max)
{
    if (s == NULL)
        return BK_TRAJ_ENULL;
    memset(s, 0, sizeof *s);
    s->err_index = -1;
    s->err_joint = -1;
    if (path == NULL || seed == NULL || vmax == NULL || amax == NULL)
        return stream_fail(s, BK_TRAJ_ENULL, -1, -1);
    if (path->kind != BK_PATH_LINE && path->kind != BK_PATH_CIRCLE)
        return stream_fail(s, BK_TRAJ_EGEOM, -1, -1);
    if (path->prof.ts == 0.0)
        return stream_fail(s, BK_TRAJ_ETS, -1, -1);
    for (int i = 0; i < BK_TRAJ_AXES; i++)
        if (!isfinite(seed[i]))
            return stream_fail(s, BK_TRAJ_EPOS, -1, -1);
    for (int i = 0; i < BK_TRAJ_AXES; i++)
        if (!finite_pos(vmax[i]) || !finite_pos(amax[i]))
            return stream_fail(s, BK_TRAJ_ELIMIT, -1, -1);
    if (jump_max == 0.0)
        jump_max = BK_TRAJ_JUMP_MAX;
    if (!finite_pos(jump_max))
        return stream_fail(s, BK_TRAJ_ELIMIT, -1, -1);
    s->path = path;
    memcpy(s->vmax, vmax, sizeof s->vmax);
    memcpy(s->amax, amax, sizeof s->amax);
    s->jump_max = jump_max;
    s->ts = path->prof.ts;
    s->n_samples = path->prof.n_periods + 1;
    int rc = stream_solve(s, 0, seed, s->q[1]);
    if (rc != BK_TRAJ_OK)
        return rc;
    memcpy(s->q[0], s->q[1], sizeof s->q[0]); /* at rest before t = 0 */
    s->solved = 1;
    return BK_TRAJ_OK;
}

int bk_path_ik_next(bk_path_ik *s, double *t, double q[BK_TRAJ_AXES], double qd[BK_TRAJ_AXES],
                    double qdd[BK_TRAJ_AXES])
{
    int rc;
    if (s == NULL)
        return BK_TRAJ_ENULL;
    if (s->status != BK_TRAJ_OK)
        return s->status;
    if (s->path == NULL)
        return stream_fail(s, BK_TRAJ_ENULL, -1, -1);
    if (s->next >= s->n_samples)
        return 0;
    const int64_t k = s->next;
    /* look one sample ahead: solve and check k + 1 (at rest after T) */
    if (k + 1 < s->n_samples) {
        if ((rc = stream_solve(s, k + 1, s->q[1], s->q[2])) != BK_TRAJ_OK)
            return rc;
        if ((rc = stream_step(s, k + 1, s->q[1], s->q[2])) != BK_TRAJ_OK)
            return rc;
        s->solved = k + 2;
    } else {
        memcpy(s->q[2], s->q[1], sizeof s->q[2]);
    }
    if ((rc = stream_acc(s, k, s->q[0], s->q[1], s->q[2])) != BK_TRAJ_OK)
        return rc;
    if (t)
        *t = (double)k * s->ts;
    if (q == NULL)
        return stream_fail(s, BK_TRAJ_ENULL, k, -1);
    for (int i = 0; i < BK_TRAJ_AXES; i++) {
        q[i] = s->q[1][i];
        if (qd)
            qd[i] = (s->q[2][i] - s->q[0][i]) / (2.0 * s->ts);
        if (qdd)
            qdd[i] = (s->q[2][i] - 2.0 * s->q[1][i] + s->q[0][i]) / (s->ts * s->ts);
    }
    memcpy(s->q[0], s->q[1], sizeof s->q[0]);
    memcpy(s->q[1], s->q[2], sizeof s->q[1]);
    s->next = k + 1;
    return 1;
}

int bk_path_ik_check(const bk_path *path, const double seed[BK_TRAJ_AXES],
                     const double vmax[BK_TRAJ_AXES], const double amax[BK_TRAJ_AXES],
                     double jump_max, int64_t *err_index, int *err_joint)
{
    bk_path_ik s;
    double q[BK_TRAJ_AXES];
    int rc = bk_path_ik_init(&s, path, seed, vmax, amax, jump_max);
    if (rc == BK_TRAJ_OK) {
        do {
            rc = bk_path_ik_next(&s, NULL, q, NULL, NULL);
        } while (rc == 1);
    }
    if (err_index)
        *err_index = s.err_index;
    if (err_joint)
        *err_joint = s.err_joint;
    return rc;
}
