/* Unit tests of the motion profiles (fw/src/trajectory.c), on every build variant.
 *
 * Properties on random moves (a fixed-seed xorshift, so native, sanitizer and qemu runs
 * check the same vectors): synchronised arrival, limits respected between samples,
 * continuity, triangular short moves, zero and tiny moves, closed-form durations, bad
 * input -> error code and a plan that holds still; paths: on the circle / line, at rest
 * at both ends, orientation a rotation.  Agreement with the Python reference is tested
 * from tests/test_trajectory.py through ctypes. */
#include <math.h>
#include <string.h>

#include "beearm/kinematics.h"
#include "beearm/trajectory.h"
#include "check.h"
#include "trajectory_vectors.h"

static unsigned long long rng_state = 0x9E3779B97F4A7C15ull;

static double urand(double lo, double hi)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return lo + (hi - lo) * (double)(rng_state >> 11) * (1.0 / 9007199254740992.0);
}

static void random_move(double q0[6], double q1[6], double v[6], double a[6])
{
    for (int i = 0; i < 6; i++) {
        q0[i] = urand(-3.0, 3.0);
        /* a third of the joints move little, so triangular and zero moves occur */
        double r = urand(0.0, 1.0);
        q1[i] = r < 0.1 ? q0[i] : (r < 0.33 ? q0[i] + urand(-0.05, 0.05) : urand(-3.0, 3.0));
        v[i] = urand(0.2, 6.0);
        a[i] = urand(0.5, 40.0);
    }
}

static void test_known_durations(void)
{
    double q0[6] = {0}, q1[6] = {2.0, 0.25, 0, 0, 0, 0};
    double v[6] = {1, 1, 1, 1, 1, 1}, a[6] = {2, 2, 2, 2, 2, 2};
    bk_traj_joint p;
    CHECK_EQ_INT(bk_traj_joint_plan(&p, q0, q1, v, a, 0.0, BK_TRAJ_SYNC_TIME), BK_TRAJ_OK);
    CHECK_NEAR(p.T, 2.0 / 1.0 + 1.0 / 2.0, 1e-15); /* trapezoid: D/v + v/a */
    CHECK_NEAR(p.vc[0], 1.0, 1e-15);
    /* joint 2 alone would be triangular (0.25 < v^2/a = 0.5); stretched it cruises */
    CHECK(p.vc[1] < 1.0 && p.ta[1] < 0.5 * p.T);
    double q1b[6] = {0.18, 0, 0, 0, 0, 0};
    CHECK_EQ_INT(bk_traj_joint_plan(&p, q0, q1b, v, a, 0.0, BK_TRAJ_SYNC_TIME), BK_TRAJ_OK);
    CHECK_NEAR(p.T, 2.0 * sqrt(0.18 / 2.0), 1e-15); /* triangular: 2 sqrt(D/a) */
    CHECK_NEAR(p.ta[0], 0.5 * p.T, 1e-15);
    CHECK(p.vc[0] < v[0]);
    /* quantised: 2.5 s is a whole number of 1 ms periods and stays so */
    CHECK_EQ_INT(bk_traj_joint_plan(&p, q0, q1, v, a, 1e-3, BK_TRAJ_SYNC_TIME), BK_TRAJ_OK);
    CHECK_EQ_INT(p.n_periods, 2500);
    CHECK_NEAR(p.T, 2.5, 1e-12);
}

/* Sample a plan densely and check arrival, limits and continuity. */
static void check_plan(const bk_traj_joint *p, const double q0[6], const double q1[6],
                       const double v[6], const double a[6])
{
    const int M = 400;
    double q[6], qd[6], qdd[6], qprev[6], qdprev[6];
    bk_traj_joint_eval(p, 0.0, qprev, qdprev, qdd);
    for (int i = 0; i < 6; i++) {
        CHECK(qprev[i] == q0[i]);
        CHECK(qdprev[i] == 0.0);
    }
    int bad_v = 0, bad_a = 0, bad_cont = 0, bad_range = 0;
    double dt = p->T / M;
    for (int k = 1; k <= M + 2; k++) {
        double t = k * dt;
        bk_traj_joint_eval(p, t, q, qd, qdd);
        for (int i = 0; i < 6; i++) {
            if (fabs(qd[i]) > v[i] * (1 + 1e-12))
                bad_v++;
            if (fabs(qdd[i]) > a[i] * (1 + 1e-12))
                bad_a++;
            /* position moves at most v*dt, velocity changes at most a*dt per step */
            if (fabs(q[i] - qprev[i]) > v[i] * dt * (1 + 1e-9) + 1e-12)
                bad_cont++;
            if (fabs(qd[i] - qdprev[i]) > a[i] * dt * (1 + 1e-9) + 1e-12)
                bad_cont++;
            double lo = fmin(q0[i], q1[i]) - 1e-12, hi = fmax(q0[i], q1[i]) + 1e-12;
            if (q[i] < lo || q[i] > hi)
                bad_range++; /* monotone: never overshoots */
            qprev[i] = q[i];
            qdprev[i] = qd[i];
        }
    }
    CHECK_EQ_INT(bad_v, 0);
    CHECK_EQ_INT(bad_a, 0);
    CHECK_EQ_INT(bad_cont, 0);
    CHECK_EQ_INT(bad_range, 0);
    bk_traj_joint_eval(p, p->T, q, qd, qdd);
    for (int i = 0; i < 6; i++) {
        CHECK(q[i] == q1[i]); /* every joint arrives, exactly, at T */
        CHECK(qd[i] == 0.0 && qdd[i] == 0.0);
    }
}

static void test_random_moves(void)
{
    double q0[6], q1[6], v[6], a[6];
    bk_traj_joint p;
    for (int n = 0; n < 200; n++) {
        random_move(q0, q1, v, a);
        double ts = (n % 3 == 0) ? 0.0 : (n % 3 == 1 ? 1e-3 : 1e-4);
        int sync = n % 2 ? BK_TRAJ_SYNC_PHASE : BK_TRAJ_SYNC_TIME;
        CHECK_EQ_INT(bk_traj_joint_plan(&p, q0, q1, v, a, ts, sync), BK_TRAJ_OK);
        check_plan(&p, q0, q1, v, a);
        /* the duration is the slowest axis's minimum time (rounded up to ts) */
        double Tmin = 0.0;
        for (int i = 0; i < 6; i++) {
            double D = fabs(q1[i] - q0[i]);
            double Ti = D >= v[i] * v[i] / a[i] ? D / v[i] + v[i] / a[i] : 2 * sqrt(D / a[i]);
            Tmin = fmax(Tmin, Ti);
        }
        CHECK(p.T >= Tmin * (1 - 1e-12));
        if (sync == BK_TRAJ_SYNC_TIME)
            CHECK(p.T <= Tmin + ts + 1e-12);
        if (ts > 0.0)
            CHECK_NEAR(p.T, (double)p.n_periods * ts, 1e-9);
        if (sync == BK_TRAJ_SYNC_PHASE) {
            /* straight line in joint space: every axis at the same fraction of its move */
            double q[6];
            bk_traj_joint_eval(&p, 0.37 * p.T, q, NULL, NULL);
            int i0 = -1;
            for (int i = 0; i < 6; i++)
                if (fabs(q1[i] - q0[i]) > 1e-3)
                    i0 = i;
            if (i0 >= 0) {
                double f = (q[i0] - q0[i0]) / (q1[i0] - q0[i0]);
                for (int i = 0; i < 6; i++)
                    CHECK_NEAR(q[i], q0[i] + f * (q1[i] - q0[i]), 1e-12);
            }
        }
    }
}

static void test_zero_and_tiny(void)
{
    double q0[6] = {0.5, -1, 2, 0, 0, 0.1}, v[6] = {1, 1, 1, 1, 1, 1}, a[6] = {1, 1, 1, 1, 1, 1};
    double q[6], qd[6], qdd[6];
    bk_traj_joint p;
    CHECK_EQ_INT(bk_traj_joint_plan(&p, q0, q0, v, a, 1e-3, BK_TRAJ_SYNC_TIME), BK_TRAJ_OK);
    CHECK(p.T == 0.0);
    CHECK_EQ_INT(p.n_periods, 0);
    bk_traj_joint_eval(&p, 0.0, q, qd, qdd);
    for (int i = 0; i < 6; i++)
        CHECK(q[i] == q0[i] && qd[i] == 0.0 && qdd[i] == 0.0);
    CHECK_EQ_INT(bk_traj_joint_plan(&p, q0, q0, v, a, 0.0, BK_TRAJ_SYNC_PHASE), BK_TRAJ_OK);
    bk_traj_joint_eval(&p, 0.5, q, qd, qdd);
    for (int i = 0; i < 6; i++)
        CHECK(q[i] == q0[i] && !isnan(qd[i]) && !isnan(qdd[i]));
    /* tiny moves, down to subnormal distances */
    const double tiny[] = {1e-9, 1e-15, 1e-300, 4.9e-324};
    for (unsigned k = 0; k < sizeof tiny / sizeof tiny[0]; k++)
        for (int sync = 0; sync < 2; sync++)
            for (int qi = 0; qi < 2; qi++) {
                double q1[6] = {0};
                memcpy(q1, q0, sizeof q1);
                q1[3] = q0[3] + tiny[k];
                double ts = qi ? 1e-3 : 0.0;
                CHECK_EQ_INT(bk_traj_joint_plan(&p, q0, q1, v, a, ts, sync), BK_TRAJ_OK);
                CHECK(isfinite(p.T) && p.T >= 0.0);
                int finite = 1;
                for (int m = 0; m <= 10; m++) {
                    bk_traj_joint_eval(&p, p.T * m / 10.0, q, qd, qdd);
                    for (int i = 0; i < 6; i++)
                        finite &= isfinite(q[i]) && isfinite(qd[i]) && isfinite(qdd[i]);
                }
                CHECK(finite);
                bk_traj_joint_eval(&p, p.T, q, qd, qdd);
                CHECK(q[3] == q1[3]);
            }
}

static void test_bad_input(void)
{
    double q0[6] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6}, q1[6] = {1, 1, 1, 1, 1, 1};
    double v[6] = {1, 1, 1, 1, 1, 1}, a[6] = {1, 1, 1, 1, 1, 1}, q[6], qd[6];
    bk_traj_joint p;
    const double bad[] = {0.0, -1.0, NAN, INFINITY, -INFINITY};
    for (unsigned k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        for (int which = 0; which < 2; which++) {
            double vb[6], ab[6];
            memcpy(vb, v, sizeof vb);
            memcpy(ab, a, sizeof ab);
            (which ? ab : vb)[k % 6] = bad[k];
            CHECK_EQ_INT(bk_traj_joint_plan(&p, q0, q1, vb, ab, 1e-3, 0), BK_TRAJ_ELIMIT);
            CHECK_EQ_INT(p.n_periods, -1);
            bk_traj_joint_eval(&p, 0.5, q, qd, NULL); /* the failed plan holds q0 */
            for (int i = 0; i < 6; i++)
                CHECK(q[i] == q0[i] && qd[i] == 0.0);
        }
    }
    double qn[6];
    memcpy(qn, q1, sizeof qn);
    qn[2] = NAN;
    CHECK_EQ_INT(bk_traj_joint_plan(&p, q0, qn, v, a, 1e-3, 0), BK_TRAJ_EPOS);
    CHECK_EQ_INT(bk_traj_joint_plan(&p, qn, q1, v, a, 1e-3, 0), BK_TRAJ_EPOS);
    bk_traj_joint_eval(&p, 0.5, q, NULL, NULL);
    for (int i = 0; i < 6; i++)
        CHECK(q[i] == 0.0); /* no finite q0: holds at 0 */
    double big0[6] = {-1e308, 0, 0, 0, 0, 0}, big1[6] = {1e308, 0, 0, 0, 0, 0};
    CHECK_EQ_INT(bk_traj_joint_plan(&p, big0, big1, v, a, 1e-3, 0), BK_TRAJ_EPOS);
    double far1[6] = {1e7, 0, 0, 0, 0, 0};
    CHECK_EQ_INT(bk_traj_joint_plan(&p, q0, far1, v, a, 1e-3, 0), BK_TRAJ_ERANGE);
    const double bad_ts[] = {-1e-3, 5e-5, 0.2, NAN, INFINITY};
    for (unsigned k = 0; k < sizeof bad_ts / sizeof bad_ts[0]; k++)
        CHECK_EQ_INT(bk_traj_joint_plan(&p, q0, q1, v, a, bad_ts[k], 0), BK_TRAJ_ETS);
    CHECK_EQ_INT(bk_traj_joint_plan(&p, q0, q1, v, a, 1e-3, 7), BK_TRAJ_EGEOM);
    CHECK_EQ_INT(bk_traj_joint_plan(&p, NULL, q1, v, a, 1e-3, 0), BK_TRAJ_ENULL);
    CHECK_EQ_INT(bk_traj_joint_plan(NULL, q0, q1, v, a, 1e-3, 0), BK_TRAJ_ENULL);
    bk_traj_joint_eval(NULL, 0.0, q, NULL, NULL); /* must not crash */
    /* NaN time: at the start */
    CHECK_EQ_INT(bk_traj_joint_plan(&p, q0, q1, v, a, 1e-3, 0), BK_TRAJ_OK);
    bk_traj_joint_eval(&p, NAN, q, qd, NULL);
    for (int i = 0; i < 6; i++)
        CHECK(q[i] == q0[i] && qd[i] == 0.0);
}

static const double I3[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};

static double norm3(const double x[3])
{
    return sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
}

static void check_rot(const double T[16], double tol, int *bad)
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double s = 0;
            for (int k = 0; k < 3; k++)
                s += T[k * 4 + i] * T[k * 4 + j];
            if (fabs(s - (i == j)) > tol)
                (*bad)++;
        }
    if (T[12] != 0.0 || T[13] != 0.0 || T[14] != 0.0 || T[15] != 1.0)
        (*bad)++;
}

static void test_circle(void)
{
    for (int n = 0; n < 40; n++) {
        bk_circle_spec c;
        memset(&c, 0, sizeof c);
        for (int i = 0; i < 3; i++) {
            c.centre[i] = urand(-300, 300);
            c.normal[i] = urand(-1, 1);
            c.axis_u[i] = urand(-1, 1);
            c.axis_v[i] = urand(-1, 1);
        }
        c.by_axes = n % 2;
        c.radius = urand(5, 150);
        if (n % 3)
            c.period = urand(0.5, 5);
        else
            c.speed = urand(10, 300);
        c.accel = urand(50, 2000);
        c.turns = urand(-2, 2);
        c.phase = urand(-3.2, 3.2);
        c.rotate = n % 4 == 1;
        memcpy(c.R, I3, sizeof c.R);
        c.ts = n % 5 ? 1e-3 : 0.0;
        bk_path path;
        CHECK_EQ_INT(bk_path_circle_init(&path, &c), BK_TRAJ_OK);
        double T[16], T0[16], d[3], bad = 0;
        int badrot = 0;
        double dur = bk_path_duration(&path);
        CHECK(dur > 0 && isfinite(dur));
        for (int m = 0; m <= 200; m++) {
            CHECK_EQ_INT(bk_path_eval(&path, dur * m / 200.0, T), BK_TRAJ_OK);
            for (int i = 0; i < 3; i++)
                d[i] = T[i * 4 + 3] - c.centre[i];
            bad = fmax(bad, fabs(norm3(d) - c.radius)); /* on the sphere */
            bad = fmax(bad, fabs(d[0] * path.normal[0] + d[1] * path.normal[1] +
                                 d[2] * path.normal[2])); /* in the plane */
            check_rot(T, 1e-12, &badrot);
        }
        CHECK(bad < 1e-9);
        CHECK_EQ_INT(badrot, 0);
        /* the plane: u, v orthonormal, and for by_axes u is along axis_u */
        CHECK_NEAR(norm3(path.u), 1, 1e-15);
        CHECK_NEAR(norm3(path.v), 1, 1e-15);
        CHECK_NEAR(path.u[0] * path.v[0] + path.u[1] * path.v[1] + path.u[2] * path.v[2], 0, 1e-14);
        /* starts at phase, ends at phase + 2 pi turns; at rest at both ends */
        bk_path_eval(&path, 0.0, T0);
        double ph = c.phase;
        for (int i = 0; i < 3; i++)
            CHECK_NEAR(T0[i * 4 + 3],
                       c.centre[i] + c.radius * (cos(ph) * path.u[i] + sin(ph) * path.v[i]), 1e-9);
        bk_path_eval(&path, dur, T);
        ph = c.phase + BK_TRAJ_TWO_PI * c.turns;
        for (int i = 0; i < 3; i++)
            CHECK_NEAR(T[i * 4 + 3],
                       c.centre[i] + c.radius * (cos(ph) * path.u[i] + sin(ph) * path.v[i]), 1e-9);
        double Te[16], h = 1e-4;
        bk_path_eval(&path, h, Te);
        for (int i = 0; i < 3; i++) /* from rest: displacement ~ a h^2 / 2 */
            CHECK(fabs(Te[i * 4 + 3] - T0[i * 4 + 3]) <= 0.5 * c.accel * h * h * (1 + 1e-6));
        /* cruise angular speed never exceeded: peak of s' is <= omega */
        CHECK(path.prof.vc[0] <= path.omega * (1 + 1e-12));
        if (!c.rotate)
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++)
                    CHECK(T[i * 4 + j] == I3[i * 3 + j]);
    }
}

static void test_line(void)
{
    double p0[3] = {300, -50, 120}, p1[3] = {150, 80, 300}, T[16];
    bk_path path;
    CHECK_EQ_INT(bk_path_line_init(&path, p0, p1, I3, 200.0, 800.0, 1e-3), BK_TRAJ_OK);
    double L = sqrt(150.0 * 150 + 130.0 * 130 + 180.0 * 180);
    CHECK_NEAR(path.length, L, 1e-12);
    double dur = bk_path_duration(&path);
    CHECK(dur >= L / 200.0 + 200.0 / 800.0 - 1e-12 && dur < L / 200.0 + 0.25 + 1e-3 + 1e-12);
    bk_path_eval(&path, dur, T);
    for (int i = 0; i < 3; i++)
        CHECK(T[i * 4 + 3] == p1[i]);
    bk_path_eval(&path, 0.0, T);
    for (int i = 0; i < 3; i++)
        CHECK(T[i * 4 + 3] == p0[i]);
    double worst = 0, dir[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
    for (int m = 0; m <= 100; m++) {
        bk_path_eval(&path, dur * m / 100, T);
        double w[3] = {T[3] - p0[0], T[7] - p0[1], T[11] - p0[2]}, cx[3];
        cx[0] = w[1] * dir[2] - w[2] * dir[1];
        cx[1] = w[2] * dir[0] - w[0] * dir[2];
        cx[2] = w[0] * dir[1] - w[1] * dir[0];
        worst = fmax(worst, norm3(cx) / L); /* distance from the line */
    }
    CHECK(worst < 1e-10);
    /* zero-length line: a valid, zero-duration path at p0 */
    CHECK_EQ_INT(bk_path_line_init(&path, p0, p0, I3, 200.0, 800.0, 1e-3), BK_TRAJ_OK);
    CHECK(bk_path_duration(&path) == 0.0);
    CHECK_EQ_INT(bk_path_eval(&path, 0.3, T), BK_TRAJ_OK);
    for (int i = 0; i < 3; i++)
        CHECK(T[i * 4 + 3] == p0[i]);
}

static void test_path_errors(void)
{
    bk_path path;
    double T[16], p0[3] = {0, 0, 0}, p1[3] = {1, 2, 3};
    double Rbad[9] = {1, 0, 0, 0, 1, 0, 0, 0, -1}; /* a reflection, det = -1 */
    CHECK_EQ_INT(bk_path_line_init(&path, p0, p1, Rbad, 1, 1, 1e-3), BK_TRAJ_EGEOM);
    CHECK_EQ_INT(path.kind, BK_PATH_NONE);
    CHECK_EQ_INT(bk_path_eval(&path, 0.0, T), BK_TRAJ_EGEOM); /* failed path gives no pose */
    CHECK_EQ_INT(bk_path_line_init(&path, p0, p1, I3, 0.0, 1, 1e-3), BK_TRAJ_ELIMIT);
    CHECK_EQ_INT(bk_path_line_init(&path, p0, p1, I3, 1, NAN, 1e-3), BK_TRAJ_ELIMIT);
    CHECK_EQ_INT(bk_path_line_init(&path, p0, p1, I3, 1, 1, 1.0), BK_TRAJ_ETS);
    p1[1] = INFINITY;
    CHECK_EQ_INT(bk_path_line_init(&path, p0, p1, I3, 1, 1, 1e-3), BK_TRAJ_EPOS);
    CHECK_EQ_INT(bk_path_line_init(&path, NULL, p1, I3, 1, 1, 1e-3), BK_TRAJ_ENULL);
    CHECK_EQ_INT(bk_path_eval(NULL, 0.0, T), BK_TRAJ_ENULL);

    bk_circle_spec good, c;
    memset(&good, 0, sizeof good);
    good.radius = 50;
    good.normal[2] = 1;
    good.period = 2;
    good.accel = 100;
    good.turns = 1;
    memcpy(good.R, I3, sizeof good.R);
    good.ts = 1e-3;
    CHECK_EQ_INT(bk_path_circle_init(&path, &good), BK_TRAJ_OK);
    c = good;
    c.radius = 0;
    CHECK_EQ_INT(bk_path_circle_init(&path, &c), BK_TRAJ_EGEOM);
    c = good;
    c.radius = NAN;
    CHECK_EQ_INT(bk_path_circle_init(&path, &c), BK_TRAJ_EGEOM);
    c = good;
    c.normal[2] = 0;
    CHECK_EQ_INT(bk_path_circle_init(&path, &c), BK_TRAJ_EGEOM);
    c = good;
    c.by_axes = 1;
    c.axis_u[0] = 1;
    c.axis_v[0] = -2; /* parallel */
    CHECK_EQ_INT(bk_path_circle_init(&path, &c), BK_TRAJ_EGEOM);
    c = good;
    c.speed = 10;
    CHECK_EQ_INT(bk_path_circle_init(&path, &c), BK_TRAJ_ELIMIT);
    c = good;
    c.period = 0;
    CHECK_EQ_INT(bk_path_circle_init(&path, &c), BK_TRAJ_ELIMIT);
    c = good;
    c.period = -1;
    CHECK_EQ_INT(bk_path_circle_init(&path, &c), BK_TRAJ_ELIMIT);
    c = good;
    c.accel = 0;
    CHECK_EQ_INT(bk_path_circle_init(&path, &c), BK_TRAJ_ELIMIT);
    c = good;
    c.turns = INFINITY;
    CHECK_EQ_INT(bk_path_circle_init(&path, &c), BK_TRAJ_EGEOM);
    c = good;
    c.R[1] = 0.1;
    CHECK_EQ_INT(bk_path_circle_init(&path, &c), BK_TRAJ_EGEOM);
    c = good;
    c.ts = 1e-5;
    CHECK_EQ_INT(bk_path_circle_init(&path, &c), BK_TRAJ_ETS);
    c = good;
    c.centre[0] = NAN;
    CHECK_EQ_INT(bk_path_circle_init(&path, &c), BK_TRAJ_EPOS);
    c = good;
    c.turns = 1e6;
    CHECK_EQ_INT(bk_path_circle_init(&path, &c), BK_TRAJ_ERANGE);
    CHECK_EQ_INT(bk_path_circle_init(&path, NULL), BK_TRAJ_ENULL);
    CHECK_EQ_INT(bk_path_eval(&path, 0.0, T), BK_TRAJ_EGEOM);
}

/* A circle through a regular pose (Table 3 pattern 7), starting at that pose. */
static void circle_at_pattern7(bk_path *path, double q_start[6], double radius, double period)
{
    static const double deg[6] = {15, 20, 25, 30, 35, 45};
    double T[16];
    for (int i = 0; i < 6; i++)
        q_start[i] = deg[i] * (BK_TRAJ_TWO_PI / 360.0);
    bk_fk(q_start, T);
    bk_circle_spec c;
    memset(&c, 0, sizeof c);
    c.centre[0] = T[3] - radius; /* phase 0 is +u = +x for normal z: start at the pose */
    c.centre[1] = T[7];
    c.centre[2] = T[11];
    c.radius = radius;
    c.normal[2] = 1.0;
    c.period = period;
    c.accel = 400.0;
    c.turns = 1.0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            c.R[i * 3 + j] = T[i * 4 + j];
    c.ts = 1e-3;
    CHECK_EQ_INT(bk_path_circle_init(path, &c), BK_TRAJ_OK);
}

static void test_stream_circle(void)
{
    bk_path path;
    bk_path_ik s;
    double seed[6], v[6], a[6], t, q[6], qd[6], qdd[6], qprev[6], Tq[16], Tp[16];
    for (int i = 0; i < 6; i++) {
        v[i] = 3.0;
        a[i] = 30.0;
    }
    circle_at_pattern7(&path, seed, 40.0, 2.0);
    CHECK_EQ_INT(bk_path_ik_init(&s, &path, seed, v, a, 0.0), BK_TRAJ_OK);
    int64_t k = 0;
    double pos_err = 0, rot_err = 0, jump = 0;
    int rc, bad_t = 0;
    while ((rc = bk_path_ik_next(&s, &t, q, qd, qdd)) == 1) {
        if (t != (double)k * 1e-3)
            bad_t++;
        bk_fk(q, Tq);
        bk_path_eval(&path, t, Tp);
        for (int r = 0; r < 3; r++) {
            pos_err = fmax(pos_err, fabs(Tq[r * 4 + 3] - Tp[r * 4 + 3]));
            for (int c = 0; c < 3; c++)
                rot_err = fmax(rot_err, fabs(Tq[r * 4 + c] - Tp[r * 4 + c]));
        }
        if (k == 0)
            for (int i = 0; i < 6; i++)
                CHECK_NEAR(q[i], seed[i], 1e-9); /* started at the pose */
        else
            for (int i = 0; i < 6; i++)
                jump = fmax(jump, fabs(q[i] - qprev[i]));
        memcpy(qprev, q, sizeof qprev);
        k++;
    }
    CHECK_EQ_INT(rc, 0);
    CHECK_EQ_INT(k, path.prof.n_periods + 1);
    CHECK_EQ_INT(bad_t, 0);
    CHECK(pos_err < 1e-9);
    CHECK(rot_err < 1e-9);
    CHECK(jump < 3.0 * 1e-3 * (1 + 1e-9)); /* within v_max * ts */
    CHECK_EQ_INT(bk_path_ik_next(&s, &t, q, qd, qdd), 0); /* stays done */
    int64_t idx;
    int joint;
    CHECK_EQ_INT(bk_path_ik_check(&path, seed, v, a, 0.0, &idx, &joint), BK_TRAJ_OK);
    CHECK_EQ_INT(idx, -1);

    /* limits too tight: the first offending sample is reported, the error is sticky */
    for (int i = 0; i < 6; i++)
        v[i] = 0.3;
    int rc2 = bk_path_ik_check(&path, seed, v, a, 0.0, &idx, &joint);
    CHECK_EQ_INT(rc2, BK_TRAJ_EVEL);
    CHECK(idx > 0 && joint >= 0 && joint < 6);
    CHECK_EQ_INT(bk_path_ik_init(&s, &path, seed, v, a, 0.0), BK_TRAJ_OK);
    int64_t emitted = 0;
    while ((rc = bk_path_ik_next(&s, &t, q, NULL, NULL)) == 1)
        emitted++;
    CHECK_EQ_INT(rc, BK_TRAJ_EVEL);
    CHECK_EQ_INT(s.err_index, idx);
    CHECK(emitted == idx - 1); /* sample idx-1 needs idx for its look-ahead: held back */
    CHECK_EQ_INT(bk_path_ik_next(&s, &t, q, NULL, NULL), BK_TRAJ_EVEL);
    for (int i = 0; i < 6; i++)
        v[i] = 3.0;
    for (int i = 0; i < 6; i++)
        a[i] = 1.0;
    CHECK_EQ_INT(bk_path_ik_check(&path, seed, v, a, 0.0, &idx, &joint), BK_TRAJ_EACC);
    CHECK(idx >= 0);
    for (int i = 0; i < 6; i++)
        a[i] = 30.0;
    /* a step within v_max * ts is never a jump, however small jump_max is */
    CHECK_EQ_INT(bk_path_ik_check(&path, seed, v, a, 1e-6, &idx, &joint), BK_TRAJ_OK);
    for (int i = 0; i < 6; i++)
        v[i] = 0.3; /* too fast and beyond jump_max: a jump */
    CHECK_EQ_INT(bk_path_ik_check(&path, seed, v, a, 1e-4, &idx, &joint), BK_TRAJ_EJUMP);
    CHECK(idx > 0);
    for (int i = 0; i < 6; i++)
        v[i] = 3.0;

    /* unreachable: a circle far outside the workspace fails at sample 0 */
    bk_circle_spec c;
    memset(&c, 0, sizeof c);
    c.centre[0] = 2000.0;
    c.radius = 10.0;
    c.normal[2] = 1.0;
    c.period = 1.0;
    c.accel = 100.0;
    c.turns = 1.0;
    memcpy(c.R, I3, sizeof c.R);
    c.ts = 1e-3;
    CHECK_EQ_INT(bk_path_circle_init(&path, &c), BK_TRAJ_OK);
    CHECK_EQ_INT(bk_path_ik_check(&path, seed, v, a, 0.0, &idx, &joint), BK_TRAJ_EIK);
    CHECK_EQ_INT(idx, 0);
    /* bad streamer input */
    CHECK_EQ_INT(bk_path_ik_init(NULL, &path, seed, v, a, 0.0), BK_TRAJ_ENULL);
    CHECK_EQ_INT(bk_path_ik_init(&s, NULL, seed, v, a, 0.0), BK_TRAJ_ENULL);
    CHECK_EQ_INT(bk_path_ik_next(&s, &t, q, NULL, NULL), BK_TRAJ_ENULL); /* sticky */
    v[2] = NAN;
    CHECK_EQ_INT(bk_path_ik_init(&s, &path, seed, v, a, 0.0), BK_TRAJ_ELIMIT);
    v[2] = 3.0;
    CHECK_EQ_INT(bk_path_ik_init(&s, &path, seed, v, a, -1.0), BK_TRAJ_ELIMIT);
    seed[0] = INFINITY;
    CHECK_EQ_INT(bk_path_ik_init(&s, &path, seed, v, a, 0.0), BK_TRAJ_EPOS);
    c.ts = 0.0; /* continuous path: nothing to stream */
    CHECK_EQ_INT(bk_path_circle_init(&path, &c), BK_TRAJ_OK);
    seed[0] = 0.0;
    CHECK_EQ_INT(bk_path_ik_init(&s, &path, seed, v, a, 0.0), BK_TRAJ_ETS);
}

/* The Python reference's results (generated header): every build agrees to 1e-12. */
static void test_python_vectors(void)
{
    const int nm = (int)(sizeof BK_TRAJ_VEC_MOVES / sizeof BK_TRAJ_VEC_MOVES[0]);
    double worst = 0.0, q[6], qd[6], qdd[6], T[16];
    int bad_n = 0;
    for (int n = 0; n < nm; n++) {
        const bk_traj_vec_move *m = &BK_TRAJ_VEC_MOVES[n];
        bk_traj_joint p;
        CHECK_EQ_INT(bk_traj_joint_plan(&p, m->q0, m->q1, m->v, m->a, m->ts, m->sync), BK_TRAJ_OK);
        worst = fmax(worst, fabs(p.T - m->T));
        if (p.n_periods != m->n_periods)
            bad_n++;
        for (int k = 0; k < 6; k++) {
            bk_traj_joint_eval(&p, m->t[k], q, qd, qdd);
            for (int i = 0; i < 6; i++) {
                worst = fmax(worst, fabs(q[i] - m->q[k][i]));
                worst = fmax(worst, fabs(qd[i] - m->qd[k][i]));
                worst = fmax(worst, fabs(qdd[i] - m->qdd[k][i]));
            }
        }
    }
    const int nc = (int)(sizeof BK_TRAJ_VEC_CIRCLES / sizeof BK_TRAJ_VEC_CIRCLES[0]);
    for (int n = 0; n < nc; n++) {
        const bk_traj_vec_circle *c = &BK_TRAJ_VEC_CIRCLES[n];
        bk_path path;
        CHECK_EQ_INT(bk_path_circle_init(&path, &c->spec), BK_TRAJ_OK);
        for (int k = 0; k < 5; k++) {
            CHECK_EQ_INT(bk_path_eval(&path, c->t[k], T), BK_TRAJ_OK);
            for (int i = 0; i < 16; i++)
                worst = fmax(worst, fabs(T[i] - c->T[k][i]));
        }
    }
    CHECK_EQ_INT(bad_n, 0);
    CHECK(worst <= 1e-12);
    printf("python vectors: %d moves, %d circles, worst |C - Python| = %.3g\n", nm, nc, worst);
}

int main(void)
{
    test_known_durations();
    test_random_moves();
    test_zero_and_tiny();
    test_bad_input();
    test_circle();
    test_line();
    test_path_errors();
    test_stream_circle();
    test_python_vectors();
    return check_summary();
}
