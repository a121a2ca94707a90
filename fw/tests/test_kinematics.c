/* Unit tests of the kinematics core (bk_fk, bk_ik, bk_ik_nearest), run natively, under
 * ASan/UBSan and, cross-built for the Cortex-A9, under qemu-arm.
 *
 * Truths checked here (the Python reference is compared in tests/test_kinematics.py):
 *   Table 3 (paper, generated header): FK -> IK -> FK within 1e-9 mm / 1e-9 rad, the
 *   pattern among the solutions, the seeded nearest solution equal to the pattern
 *   (pattern 9 is the elbow-straight singularity);
 *   random in-limit vectors (xorshift, fixed seed) and singular families (q4 = 0,
 *   q2 = +-90, q5 = +-90, axis 6 through the shoulder): every solution reproduces the
 *   pose; recovery of the original where the pose determines it;
 *   status codes and safe outputs on bad input.
 * With "--vectors" it is instead a driver: reads joint vectors (6 numbers a line) from
 * stdin and prints FK and the seeded IK solutions as hex floats, so pytest can compare
 * this build bit for bit with the x86-64 one and with Python. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "beearm/kinematics.h"
#include "check.h"
#include "kinematics_table3.h"

static const double qlo[6] = BK_JOINT_MIN_INIT;
static const double qhi[6] = BK_JOINT_MAX_INIT;

static double urand(void) /* [0, 1) */
{
    return (double)(check_rnd64() >> 11) * (1.0 / 9007199254740992.0);
}

static void random_q(double q[6])
{
    for (int i = 0; i < 6; i++)
        q[i] = qlo[i] + (qhi[i] - qlo[i]) * urand();
}

/* Position error (mm) and orientation error (rad, from the skew part of Ra^T Rb). */
static void pose_err(const double Ta[16], const double Tb[16], double *dp, double *dr)
{
    double ex = Ta[3] - Tb[3], ey = Ta[7] - Tb[7], ez = Ta[11] - Tb[11];
    *dp = sqrt(ex * ex + ey * ey + ez * ez);
    double D[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            D[i][j] = Ta[i] * Tb[j] + Ta[4 + i] * Tb[4 + j] + Ta[8 + i] * Tb[8 + j];
    double s = 0.5 * sqrt((D[2][1] - D[1][2]) * (D[2][1] - D[1][2]) +
                          (D[0][2] - D[2][0]) * (D[0][2] - D[2][0]) +
                          (D[1][0] - D[0][1]) * (D[1][0] - D[0][1]));
    double c = 0.5 * (D[0][0] + D[1][1] + D[2][2] - 1.0);
    *dr = atan2(s, c);
}

static double maxdiff6(const double a[6], const double b[6])
{
    double m = 0.0;
    for (int i = 0; i < 6; i++)
        m = fmax(m, fabs(a[i] - b[i]));
    return m;
}

static double worst_dp, worst_dr;

/* FK -> IK(seed) -> FK for q; returns max |nearest - q|, or -1 on a solver error. */
static double round_trip(const double q[6], const double *seed, int *nsol)
{
    double T[16], T2[16], sols[BK_IK_MAX_SOLS][6];
    CHECK_EQ_INT(bk_fk(q, T), BK_OK);
    int n = bk_ik(T, seed, sols, BK_IK_MAX_SOLS);
    *nsol = n;
    if (n <= 0)
        return -1.0;
    for (int k = 0; k < n; k++) {
        double dp, dr;
        bk_fk(sols[k], T2);
        pose_err(T, T2, &dp, &dr);
        worst_dp = fmax(worst_dp, dp);
        worst_dr = fmax(worst_dr, dr);
        CHECK(bk_within_limits(sols[k]));
    }
    /* sorted by distance from the seed */
    const double zero[6] = {0, 0, 0, 0, 0, 0};
    const double *s = seed ? seed : zero;
    for (int k = 1; k < n; k++) {
        double d0 = 0, d1 = 0;
        for (int i = 0; i < 6; i++) {
            d0 += (sols[k - 1][i] - s[i]) * (sols[k - 1][i] - s[i]);
            d1 += (sols[k][i] - s[i]) * (sols[k][i] - s[i]);
        }
        CHECK(d0 <= d1);
    }
    return maxdiff6(sols[0], q);
}

static void test_table3(void)
{
    for (int p = 0; p < BK_TABLE3_N; p++) {
        double q[6];
        for (int i = 0; i < 6; i++)
            q[i] = bk_table3_deg[p][i] * (BK_PI / 180.0);
        CHECK(bk_within_limits(q));
        int n;
        worst_dp = worst_dr = 0.0;
        double near = round_trip(q, q, &n);
        CHECK(n >= 1);
        CHECK(near >= 0.0 && near <= 1e-9); /* seeded nearest == pattern (incl. 9) */
        CHECK(worst_dp <= 1e-9);
        CHECK(worst_dr <= 1e-9);
        /* unseeded: the pattern is among the solutions (9 is a continuum: pose only) */
        double T[16], sols[BK_IK_MAX_SOLS][6];
        bk_fk(q, T);
        int m = bk_ik(T, NULL, sols, BK_IK_MAX_SOLS);
        CHECK(m >= 1);
        double best = 1e9;
        for (int k = 0; k < m; k++)
            best = fmin(best, maxdiff6(sols[k], q));
        if (p != 8)
            CHECK(best <= 1e-9);
        double qn[6];
        CHECK_EQ_INT(bk_ik_nearest(T, q, qn), BK_OK);
        CHECK(maxdiff6(qn, q) <= 1e-9);
    }
}

/* Distance from the singular sets, for deciding whether the pose determines q. */
static int well_conditioned(const double q[6])
{
    double c4 = -BK_DH_L2 / BK_DH_L1;
    return fabs(sin(q[3])) > 1e-2 && fabs(cos(q[1])) > 1e-2 && fabs(cos(q[4])) > 1e-2 &&
           fabs(cos(q[3]) - c4) > 1e-2;
}

static void test_random(void)
{
    worst_dp = worst_dr = 0.0;
    int fails = 0, bad_recover = 0;
    for (int t = 0; t < 20000; t++) {
        double q[6];
        random_q(q);
        int n;
        double near = round_trip(q, q, &n);
        if (n <= 0)
            fails++;
        else if (well_conditioned(q) && near > 1e-7)
            bad_recover++;
    }
    CHECK_EQ_INT(fails, 0);
    CHECK_EQ_INT(bad_recover, 0);
    CHECK(worst_dp <= 1e-9);
    CHECK(worst_dr <= 1e-9);
    printf("random: worst pose error %.2e mm, %.2e rad\n", worst_dp, worst_dr);
}

/* Exact singular families: each pose must be solved, the seeded nearest solution must be
 * the original (the free angle comes from the seed). */
static void test_singular(void)
{
    const double half_pi = 0.5 * BK_PI, through = acos(-BK_DH_L2 / BK_DH_L1);
    for (int fam = 0; fam < 4; fam++) {
        worst_dp = worst_dr = 0.0;
        int fails = 0, bad_recover = 0;
        for (int t = 0; t < 2000; t++) {
            double q[6];
            random_q(q);
            double sgn = urand() < 0.5 ? -1.0 : 1.0;
            if (fam == 0)
                q[3] = 0.0; /* elbow straight */
            else if (fam == 1)
                q[1] = sgn * half_pi; /* shoulder: axes 1 and 3 aligned */
            else if (fam == 2)
                q[4] = sgn * half_pi; /* wrist: axis 6 in the arm plane */
            else {
                q[3] = sgn * through; /* axis 6 through the shoulder centre */
                q[4] = (urand() < 0.5 ? -1.0 : 1.0) * half_pi;
            }
            int n;
            double near = round_trip(q, q, &n);
            /* only one singularity at a time is "exact"; skip doubly singular draws */
            int other = (fam != 0 && fabs(sin(q[3])) < 1e-2) ||
                        (fam != 1 && fabs(cos(q[1])) < 1e-2) || (fam < 2 && fabs(cos(q[4])) < 1e-2);
            if (n <= 0)
                fails++;
            else if (!other && near > 1e-7)
                bad_recover++;
        }
        CHECK_EQ_INT(fails, 0);
        CHECK_EQ_INT(bad_recover, 0);
        CHECK(worst_dp <= 1e-9);
        CHECK(worst_dr <= 1e-9);
        printf("singular family %d: worst pose error %.2e mm, %.2e rad\n", fam, worst_dp, worst_dr);
    }
}

static void test_errors(void)
{
    double q[6] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6}, T[16], sols[BK_IK_MAX_SOLS][6], qo[6];
    bk_fk(q, T);
    CHECK_EQ_INT(bk_ik(NULL, NULL, sols, 8), BK_E_BADARG);
    CHECK_EQ_INT(bk_ik(T, NULL, NULL, 8), BK_E_BADARG);
    CHECK_EQ_INT(bk_ik(T, NULL, sols, 0), BK_E_BADARG);
    CHECK_EQ_INT(bk_fk(NULL, T), BK_E_BADARG);
    double qnan[6] = {0, NAN, 0, 0, 0, 0};
    double Tkeep[16];
    memcpy(Tkeep, T, sizeof T);
    CHECK_EQ_INT(bk_fk(qnan, T), BK_E_BADARG);
    CHECK(memcmp(Tkeep, T, sizeof T) == 0);
    CHECK_EQ_INT(bk_ik(T, qnan, sols, 8), BK_E_BADARG);
    double Tbad[16];
    memcpy(Tbad, T, sizeof T);
    Tbad[0] *= 1.001; /* not orthonormal */
    CHECK_EQ_INT(bk_ik(Tbad, NULL, sols, 8), BK_E_BADARG);
    memcpy(Tbad, T, sizeof T);
    Tbad[15] = 2.0;
    CHECK_EQ_INT(bk_ik(Tbad, NULL, sols, 8), BK_E_BADARG);
    memcpy(Tbad, T, sizeof T);
    for (int c = 0; c < 3; c++) /* mirror: det -1 */
        Tbad[c] = -Tbad[c];
    CHECK_EQ_INT(bk_ik(Tbad, NULL, sols, 8), BK_E_BADARG);
    memcpy(Tbad, T, sizeof T);
    Tbad[3] = INFINITY;
    CHECK_EQ_INT(bk_ik(Tbad, NULL, sols, 8), BK_E_BADARG);
    /* out of reach */
    memcpy(Tbad, T, sizeof T);
    Tbad[3] += 1000.0;
    CHECK_EQ_INT(bk_ik(Tbad, NULL, sols, 8), BK_E_UNREACHABLE);
    for (int i = 0; i < 6; i++)
        qo[i] = -7.0;
    CHECK_EQ_INT(bk_ik_nearest(Tbad, q, qo), BK_E_UNREACHABLE);
    CHECK(maxdiff6(qo, q) == 0.0); /* safe answer: stay at the seed */
    /* wrist point within reach (400 mm above S) but an orientation no elbow/wrist angle
     * fits: u = (0, 0, 400) lies on axis 6, which must then be perpendicular to it */
    double Tz[16] = {1, 0, 0, BK_DH_L3, 0, 1, 0, 0, 0, 0, 1, BK_DH_L0 + 400.0, 0, 0, 0, 1};
    CHECK_EQ_INT(bk_ik(Tz, NULL, sols, 8), BK_E_UNREACHABLE);
    /* reachable only with the elbow beyond its limit */
    double qx[6] = {0.1, 0.2, 0.3, 160.0 * BK_PI / 180.0, 0.5, 0.6};
    bk_fk(qx, T);
    CHECK(!bk_within_limits(qx));
    CHECK_EQ_INT(bk_ik(T, NULL, sols, 8), BK_E_LIMITS);
    /* max_sols truncates to the nearest */
    bk_fk(q, T);
    int all = bk_ik(T, q, sols, 8);
    CHECK(all >= 2);
    double one[1][6];
    CHECK_EQ_INT(bk_ik(T, q, one, 1), 1);
    CHECK(maxdiff6(one[0], sols[0]) == 0.0);
    /* batch */
    double Tb[2 * 16], sb[2 * 6], qb[2 * 6];
    int st[2];
    memcpy(Tb, T, sizeof T);
    memcpy(Tb + 16, T, sizeof T);
    Tb[16 + 3] += 1000.0;
    memcpy(sb, q, sizeof q);
    memcpy(sb + 6, q, sizeof q);
    CHECK_EQ_INT(bk_ik_nearest_batch(2, Tb, sb, qb, st), 1);
    CHECK_EQ_INT(st[0], BK_OK);
    CHECK_EQ_INT(st[1], BK_E_UNREACHABLE);
    CHECK(maxdiff6(qb, q) <= 1e-9);
    CHECK_EQ_INT(bk_ik_nearest_batch(-1, Tb, sb, qb, st), BK_E_BADARG);
    CHECK_EQ_INT(bk_ik_nearest_batch(1, NULL, sb, qb, st), BK_E_BADARG);
    CHECK(!bk_within_limits(qnan));
    CHECK(!bk_within_limits(NULL));
    CHECK(strcmp(bk_strerror(BK_E_LIMITS), bk_strerror(BK_E_UNREACHABLE)) != 0);
}

/* Driver mode: stdin lines "q1 .. q6 [T0 .. T15]" (any strtod format, e.g. hex floats)
 * -> stdout "fk <rc> <16 %a>" (FK of q) and "ik <n> <n*6 %a>": IK seeded with q, of the
 * given T if present (so every build solves the very same pose), else of FK(q). */
static int driver(void)
{
    char line[2048];
    while (fgets(line, sizeof line, stdin)) {
        double v[22];
        char *p = line, *end;
        int nv = 0;
        while (nv < 22) {
            v[nv] = strtod(p, &end);
            if (end == p)
                break;
            p = end;
            nv++;
        }
        if (nv != 6 && nv != 22)
            continue;
        const double *q = v;
        double T[16], sols[BK_IK_MAX_SOLS][6];
        int rc = bk_fk(q, T);
        printf("fk %d", rc);
        for (int i = 0; i < 16; i++)
            printf(" %a", T[i]);
        int n = bk_ik(nv == 22 ? v + 6 : T, q, sols, BK_IK_MAX_SOLS);
        printf("\nik %d", n);
        for (int k = 0; k < n; k++)
            for (int i = 0; i < 6; i++)
                printf(" %a", sols[k][i]);
        printf("\n");
    }
    CHECK(1);
    return check_summary();
}

int main(int argc, char **argv)
{
    if (argc > 1 && strcmp(argv[1], "--vectors") == 0)
        return driver();
    test_table3();
    test_errors();
    test_random();
    test_singular();
    return check_summary();
}
