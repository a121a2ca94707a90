/* Kinematics of the six-DOF arm: D-H forward kinematics and the closed-form inverse.
 *
 * C twin of host/beearm/arm/kinematics.py: the same formulas in the same order (scalar libm calls
 * only: atan2, sqrt, sin, cos, remainder), so both agree to <= 1e-12 (tests prove it).
 * Units rad and mm; poses row-major double[16].  API, status codes: beearm/kinematics.h.
 *
 * With D-H angles th_i = q_i + offset_i the chain collapses to
 *   R03 = Rz(th1) Ry(th2) Rz(th3) Rx(-90),   R36 = Rz(th4) Ry(-th5) Rz(th6).
 * Shoulder centre S = (0, 0, L0), wrist point W = p - L3 x6, u = R^T (W - S) (tool frame):
 *   u = L2 a(th6) + L1 d,  a(phi) = (sin phi, cos phi, 0),  |d| = 1,
 *   Rz(th6) d = (cos th5 sin th4, cos th4, -sin th5 sin th4).
 * 1. th6: u . a(th6) = kappa = (|u|^2 + L2^2 - L1^2) / (2 L2), i.e.
 *    rho cos(th6 - psi) = kappa, rho = |u_xy|, psi = atan2(u_x, u_y): 2 roots, or 1.
 * 2. d = (u - L2 a) / L1 -> th4 = +-atan2(|(d'_x, d'_z)|, d'_y), th5 = atan2(-+d'_z, +-d'_x).
 * 3. M = R R36^T Rx(90) = Rz(th1) Ry(th2) Rz(th3): Z-Y-Z, +-th2; th3 from th1 +- th3.
 * Singular sets: every weakly determined angle is taken inside a tolerance band that
 * moves the tool by a few BK_IK_SING_TOL_MM, at the point nearest the seed: elbow
 * straight -> th5 := seed q5 (nearly straight: the th5 family member nearest it);
 * shoulder aligned (sin th2 ~ 0) -> nearest in-limit split of th1 +- th3; merged th6
 * roots (wrist) -> the band point nearest seed q6; axis 6 through S -> th6 := seed q6;
 * a continuum whose seeded member violates a limit -> scan of the free joint.
 * Derivation, tolerances and the one known limitation: docs/kinematics.md. */
#include "beearm/kinematics.h"

#include <math.h>
#include <stddef.h>

static const double dh_off[6] = BK_DH_OFFSET_INIT;
static const double dh_d[6] = BK_DH_D_INIT;
static const double dh_a[6] = BK_DH_A_INIT;
static const double dh_ca[6] = BK_DH_COS_ALPHA_INIT;
static const double dh_sa[6] = BK_DH_SIN_ALPHA_INIT;
static const double q_min[6] = BK_JOINT_MIN_INIT;
static const double q_max[6] = BK_JOINT_MAX_INIT;

#define TWO_PI (2.0 * BK_PI)

static int finite6(const double v[6])
{
    for (int i = 0; i < 6; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

static double wrap(double x)
{
    return remainder(x, TWO_PI);
}

static double clampd(double x, double lo, double hi)
{
    return x < lo ? lo : x > hi ? hi : x;
}

int bk_fk(const double q[6], double T[16])
{
    if (q == NULL || T == NULL || !finite6(q))
        return BK_E_BADARG;
    double M[4][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};
    for (int i = 0; i < 6; i++) {
        double th = q[i] + dh_off[i];
        double ct = cos(th), st = sin(th);
        double ca = dh_ca[i], sa = dh_sa[i], a = dh_a[i], d = dh_d[i];
        double A[4][4] = {{ct, -st * ca, st * sa, a * ct},
                          {st, ct * ca, -ct * sa, a * st},
                          {0.0, sa, ca, d},
                          {0.0, 0.0, 0.0, 1.0}};
        double P[4][4];
        for (int r = 0; r < 4; r++)
            for (int c = 0; c < 4; c++)
                P[r][c] =
                    M[r][0] * A[0][c] + M[r][1] * A[1][c] + M[r][2] * A[2][c] + M[r][3] * A[3][c];
        for (int r = 0; r < 4; r++)
            for (int c = 0; c < 4; c++)
                M[r][c] = P[r][c];
    }
    for (int r = 0; r < 4; r++)
        for (int c = 0; c < 4; c++)
            T[4 * r + c] = M[r][c];
    return BK_OK;
}

int bk_within_limits(const double q[6])
{
    if (q == NULL)
        return 0;
    for (int i = 0; i < 6; i++)
        if (!(q[i] >= q_min[i] - BK_LIMIT_TOL_RAD && q[i] <= q_max[i] + BK_LIMIT_TOL_RAD))
            return 0;
    return 1;
}

/* A rigid transform: finite, bottom row 0 0 0 1, R^T R = I and det R > 0 (to ORTHO_TOL). */
static int valid_pose(const double T[16])
{
    for (int i = 0; i < 16; i++)
        if (!isfinite(T[i]))
            return 0;
    const double bottom[4] = {0.0, 0.0, 0.0, 1.0};
    for (int c = 0; c < 4; c++)
        if (fabs(T[12 + c] - bottom[c]) > BK_IK_ORTHO_TOL)
            return 0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double g = T[i] * T[j] + T[4 + i] * T[4 + j] + T[8 + i] * T[8 + j];
            if (fabs(g - (i == j ? 1.0 : 0.0)) > BK_IK_ORTHO_TOL)
                return 0;
        }
    double det = T[0] * (T[5] * T[10] - T[6] * T[9]) - T[1] * (T[4] * T[10] - T[6] * T[8]) +
                 T[2] * (T[4] * T[9] - T[5] * T[8]);
    return det > 0.0;
}

/* D-H th5 for a free wrist roll: the seed's q5, clamped to the limits. */
static double seed_t5(const double seed[6])
{
    double q5 = seed[4];
    return clampd(q5, q_min[4], q_max[4]) + dh_off[4];
}

/* D-H th6 for a free th6: the seed's q6, clamped to the limits. */
static double seed_t6(const double seed[6])
{
    double q6 = seed[5];
    return clampd(q6, q_min[5], q_max[5]) + dh_off[5];
}

/* The angle nearest t whose |sin| >= smin (0 < smin <= 1). */
static double nearest_sin_at_least(double t, double smin)
{
    if (fabs(sin(t)) >= smin)
        return t;
    double a = asin(smin);
    const double c[4] = {a, BK_PI - a, -a, a - BK_PI};
    double best = t, best_d = 10.0;
    for (int k = 0; k < 4; k++) {
        double dc = wrap(c[k] - t);
        if (fabs(dc) < best_d) {
            best_d = fabs(dc);
            best = t + dc;
        }
    }
    return best;
}

/* Wrist sub-problem: (th4, th5, th6) D-H triples placing S at u.  Returns the count
 * (<= 4) or BK_E_UNREACHABLE; *free_joint = index of the joint the pose leaves free and the
 * seed fixed (4: q5, 5: q6) or -1. */
static int wrist_solutions(const double u[3], const double seed[6], int seeded, double out[4][3],
                           int *free_joint)
{
    *free_joint = -1;
    const double L1 = BK_DH_L1, L2 = BK_DH_L2;
    double ux = u[0], uy = u[1], uz = u[2];
    double r = sqrt(ux * ux + uy * uy + uz * uz);
    double reach = L1 + L2;
    if (r > reach + BK_IK_SING_TOL_MM)
        return BK_E_UNREACHABLE;
    if (r < L1 - L2 - BK_IK_SING_TOL_MM)
        return BK_E_UNREACHABLE;
    if (r >= reach - BK_IK_SING_TOL_MM && fabs(uz) <= BK_IK_SING_TOL_MM) {
        /* Elbow straight: th4 = 0, th6 = psi, th5 free (the shoulder compensates). */
        out[0][0] = 0.0;
        out[0][1] = seed_t5(seed);
        out[0][2] = atan2(ux, uy);
        *free_joint = 4;
        return 1;
    }
    if (r >= reach - BK_IK_SING_TOL_MM && fabs(uz) <= L1 * BK_IK_ELBOW_TILT_MAX) {
        /* Nearly straight: only u_z = -L1 sin th4 sin th5 resolves the tilt; the member
         * of the th5 family nearest the seed's th5 with |sin th5| large enough. */
        double t5 = nearest_sin_at_least(seed_t5(seed), fabs(uz) / (L1 * BK_IK_ELBOW_TILT_BAND));
        double s4 = -uz / (L1 * sin(t5));
        double t4 = asin(s4);
        double vx = cos(t5) * L1 * s4, vy = L2 + L1 * cos(t4);
        out[0][0] = t4;
        out[0][1] = t5;
        out[0][2] = atan2(ux, uy) - atan2(vx, vy);
        *free_joint = 4;
        return 1;
    }
    double rho = sqrt(ux * ux + uy * uy);
    double kappa = (r * r + L2 * L2 - L1 * L1) / (2.0 * L2);
    /* |u.a(th6) - kappa| <= eps moves the tool by <= BK_IK_SING_TOL_MM */
    double eps = BK_IK_SING_TOL_MM * L1 / L2;
    if (rho < fabs(kappa) - eps)
        return BK_E_UNREACHABLE;
    double phis[2];
    int nphi;
    if (rho <= BK_IK_SING_TOL_MM) {
        /* Axis 6 through the shoulder centre: th6 free. */
        phis[0] = seed_t6(seed);
        nphi = 1;
        *free_joint = 5;
    } else {
        double psi = atan2(ux, uy);
        double c_hi = (kappa + eps) / rho, c_lo = (kappa - eps) / rho;
        if (c_hi >= 1.0 || c_lo <= -1.0) {
            /* Merged roots (wrist singular): the th6 band nearest the seed. */
            double centre, half;
            if (c_hi >= 1.0 && c_lo <= -1.0) {
                centre = 0.0;
                half = BK_PI;
            } else if (c_hi >= 1.0) {
                centre = 0.0;
                half = acos(c_lo);
            } else {
                centre = BK_PI;
                half = BK_PI - acos(c_hi);
            }
            *free_joint = 5; /* th6 (nearly) free within the band: a limit retry may scan it */
            double x = wrap(seed_t6(seed) - psi - centre);
            phis[0] = psi + centre + clampd(x, -half, half);
            nphi = 1;
        } else {
            double gap = rho - fabs(kappa);
            double delta = atan2(sqrt(gap * (rho + fabs(kappa))), kappa);
            phis[0] = psi + delta;
            phis[1] = psi - delta;
            nphi = 2;
            /* Near the merge: the point of each root's tolerance band nearest the seed. */
            double a_in = acos(c_hi), a_out = acos(c_lo);
            if (seeded && 0.5 * (a_out - a_in) > BK_IK_BAND_MIN_RAD) {
                double x = wrap(seed_t6(seed) - psi);
                phis[0] = psi + clampd(x, a_in, a_out);
                phis[1] = psi + clampd(x, -a_out, -a_in);
            }
        }
    }
    int n = 0;
    for (int k = 0; k < nphi; k++) {
        double phi = phis[k];
        double cp = cos(phi), sp = sin(phi);
        double dx = (ux - L2 * sp) / L1, dy = (uy - L2 * cp) / L1, dz = uz / L1;
        double nd = sqrt(dx * dx + dy * dy + dz * dz);
        dx = dx / nd;
        dy = dy / nd;
        dz = dz / nd;
        double ex = cp * dx - sp * dy;
        double ey = sp * dx + cp * dy;
        double h = sqrt(ex * ex + dz * dz);
        double t4 = atan2(h, ey);
        double t5 = atan2(-dz, ex);
        out[n][0] = t4;
        out[n][1] = t5;
        out[n][2] = phi;
        n++;
        out[n][0] = -t4;
        out[n][1] = t5 + BK_PI;
        out[n][2] = phi;
        n++;
    }
    return n;
}

/* Rz(t4) Ry(-t5) Rz(t6). */
static void r36(double t4, double t5, double t6, double R[3][3])
{
    double c4 = cos(t4), s4 = sin(t4), c5 = cos(t5), s5 = sin(t5), c6 = cos(t6), s6 = sin(t6);
    double m00 = c4 * c5, m02 = -c4 * s5, m20 = s5, m22 = c5;
    double m10 = s4 * c5, m12 = -s4 * s5;
    R[0][0] = m00 * c6 - s4 * s6;
    R[0][1] = -m00 * s6 - s4 * c6;
    R[0][2] = m02;
    R[1][0] = m10 * c6 + c4 * s6;
    R[1][1] = -m10 * s6 + c4 * c6;
    R[1][2] = m12;
    R[2][0] = m20 * c6;
    R[2][1] = -m20 * s6;
    R[2][2] = m22;
}

/* q1, q3 with q1 + sign q3 = total (mod 2 pi) nearest to (s1, s3) within the limits,
 * q1 optionally inside the band centre +- half (mod 2 pi; half < 0: no band);
 * 0 on success, -1 if nothing meets the limits. */
static int split_sum(double total, double sign, double s1, double s3, double centre, double half,
                     double *q1o, double *q3o)
{
    int found = 0;
    double best = 0.0, b1 = 0.0, b3 = 0.0;
    for (int k = -1; k <= 1; k++) {
        double tk = total + (double)k * TWO_PI;
        double t, lo, hi;
        if (sign > 0.0) { /* q3 = tk - q1 */
            t = 0.5 * (s1 + tk - s3);
            lo = fmax(q_min[0], tk - q_max[2]);
            hi = fmin(q_max[0], tk - q_min[2]);
        } else { /* q3 = q1 - tk */
            t = 0.5 * (s1 + s3 + tk);
            lo = fmax(q_min[0], tk + q_min[2]);
            hi = fmin(q_max[0], tk + q_max[2]);
        }
        int m0 = half < 0.0 ? 0 : -1, m1 = half < 0.0 ? 0 : 1;
        for (int m = m0; m <= m1; m++) {
            double blo = lo, bhi = hi;
            if (half >= 0.0) {
                blo = fmax(lo, centre - half + (double)m * TWO_PI);
                bhi = fmin(hi, centre + half + (double)m * TWO_PI);
            }
            if (blo > bhi)
                continue;
            double q1 = clampd(t, blo, bhi);
            double q3 = sign * (tk - q1);
            double cost = (q1 - s1) * (q1 - s1) + (q3 - s3) * (q3 - s3);
            if (!found || cost < best) {
                found = 1;
                best = cost;
                b1 = q1;
                b3 = q3;
            }
        }
    }
    if (!found)
        return -1;
    *q1o = b1;
    *q3o = b3;
    return 0;
}

/* Shoulder sub-problem: (th1, th2, th3) with Rz Ry Rz = R R36^T Rx(90).  Returns count. */
static int shoulder_solutions(const double R[3][3], const double t456[3], const double seed[6],
                              double out[2][3])
{
    double R36[3][3], R03[3][3], M[3][3];
    r36(t456[0], t456[1], t456[2], R36);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            R03[i][j] = R[i][0] * R36[j][0] + R[i][1] * R36[j][1] + R[i][2] * R36[j][2];
    for (int i = 0; i < 3; i++) {
        M[i][0] = R03[i][0];
        M[i][1] = R03[i][2];
        M[i][2] = -R03[i][1];
    }
    double cb = M[2][2];
    double sb = sqrt(M[0][2] * M[0][2] + M[1][2] * M[1][2]);
    double o1 = dh_off[0], o3 = dh_off[2];
    if (sb <= BK_IK_SING_TOL_MM / (BK_DH_L1 + BK_DH_L2 + BK_DH_L3)) {
        /* Axes 1 and 3 aligned: only th1 + th3 (th2 = 0) or th1 - th3 (th2 = pi) fixed. */
        double total, sign, b, total_q;
        if (cb > 0.0) {
            total = atan2(M[1][0] - M[0][1], M[0][0] + M[1][1]);
            sign = 1.0;
            b = 0.0;
            total_q = total - o1 - o3;
        } else {
            total = atan2(-(M[1][0] + M[0][1]), -(M[0][0] - M[1][1]));
            sign = -1.0;
            b = BK_PI;
            total_q = total - o1 + o3;
        }
        double q1, q3;
        if (split_sum(wrap(total_q), sign, seed[0], seed[2], 0.0, -1.0, &q1, &q3) != 0)
            return 0;
        out[0][0] = q1 + o1;
        out[0][1] = b;
        out[0][2] = q3 + o3;
        return 1;
    }
    double sum13 = atan2(M[1][0] - M[0][1], M[0][0] + M[1][1]);
    double dif13 = atan2(-(M[1][0] + M[0][1]), -(M[0][0] - M[1][1]));
    /* Near alignment th1 may move by half (th3 following; the tool turns by <= sin th2
     * |delta th1|): the split nearest the seed within that band. */
    double half = BK_IK_SING_TOL_MM / ((BK_DH_L1 + BK_DH_L2 + BK_DH_L3) * sb);
    double sign = cb >= 0.0 ? 1.0 : -1.0;
    double total_q = cb >= 0.0 ? sum13 - o1 - o3 : dif13 - o1 + o3;
    for (int k = 0; k < 2; k++) {
        double sg = k == 0 ? 1.0 : -1.0;
        double t1 = atan2(sg * M[1][2], sg * M[0][2]);
        double t2 = atan2(sg * sb, cb);
        double t3 = cb >= 0.0 ? sum13 - t1 : t1 - dif13;
        if (half > BK_IK_BAND_MIN_RAD) {
            double q1, q3;
            if (split_sum(wrap(total_q), sign, seed[0], seed[2], wrap(t1 - o1), half, &q1, &q3) ==
                0) {
                t1 = q1 + o1;
                t3 = q3 + o3;
            }
        }
        out[k][0] = t1;
        out[k][1] = t2;
        out[k][2] = t3;
    }
    return 2;
}

/* Add the in-limit solutions over the wrist triples to cand (sorted by squared distance
 * from s, at most BK_IK_MAX_SOLS, near-duplicates dropped; stable bounded insertion as in
 * Python).  Returns the number of geometric solutions seen. */
static int collect(const double R[3][3], const double wrist[4][3], int nw, const double seed[6],
                   const double s[6], double cand[BK_IK_MAX_SOLS][6], double dist[BK_IK_MAX_SOLS],
                   int *ncp)
{
    int nc = *ncp, ngeom = 0;
    for (int w = 0; w < nw; w++) {
        double sh[2][3];
        int ns = shoulder_solutions(R, wrist[w], seed, sh);
        for (int k = 0; k < ns; k++) {
            ngeom++;
            double th[6] = {sh[k][0], sh[k][1], sh[k][2], wrist[w][0], wrist[w][1], wrist[w][2]};
            double q[6];
            int ok = 1;
            for (int i = 0; i < 6; i++) {
                q[i] = wrap(th[i] - dh_off[i]);
                if (!(q[i] >= q_min[i] - BK_LIMIT_TOL_RAD && q[i] <= q_max[i] + BK_LIMIT_TOL_RAD))
                    ok = 0;
            }
            if (!ok)
                continue;
            int dup = 0;
            for (int c = 0; c < nc && !dup; c++) {
                double m = 0.0;
                for (int i = 0; i < 6; i++)
                    m = fmax(m, fabs(q[i] - cand[c][i]));
                dup = m <= BK_IK_DEDUP_TOL_RAD;
            }
            if (dup)
                continue;
            double dd = 0.0;
            for (int i = 0; i < 6; i++) {
                double e = q[i] - s[i];
                dd += e * e;
            }
            if (nc == BK_IK_MAX_SOLS && !(dist[nc - 1] > dd))
                continue;
            int pos = nc < BK_IK_MAX_SOLS ? nc : BK_IK_MAX_SOLS - 1;
            while (pos > 0 && dist[pos - 1] > dd) {
                dist[pos] = dist[pos - 1];
                for (int i = 0; i < 6; i++)
                    cand[pos][i] = cand[pos - 1][i];
                pos--;
            }
            dist[pos] = dd;
            for (int i = 0; i < 6; i++)
                cand[pos][i] = q[i];
            if (nc < BK_IK_MAX_SOLS)
                nc++;
        }
    }
    *ncp = nc;
    return ngeom;
}

int bk_ik(const double T[16], const double *seed, double sols[][6], int max_sols)
{
    if (T == NULL || sols == NULL || max_sols < 1 || !valid_pose(T))
        return BK_E_BADARG;
    if (seed != NULL && !finite6(seed))
        return BK_E_BADARG;
    double R[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            R[i][j] = T[4 * i + j];
    double wx = T[3] - BK_DH_L3 * R[0][0];
    double wy = T[7] - BK_DH_L3 * R[1][0];
    double wz = T[11] - BK_DH_L3 * R[2][0] - BK_DH_L0;
    double u[3] = {R[0][0] * wx + R[1][0] * wy + R[2][0] * wz,
                   R[0][1] * wx + R[1][1] * wy + R[2][1] * wz,
                   R[0][2] * wx + R[1][2] * wy + R[2][2] * wz};
    const double zero[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    const double *s = seed == NULL ? zero : seed;
    double wrist[4][3];
    int free_joint;
    int seeded = seed != NULL; /* without a seed the th6 root bands are skipped */
    int nw = wrist_solutions(u, s, seeded, wrist, &free_joint);
    if (nw < 0)
        return nw;
    double cand[BK_IK_MAX_SOLS][6];
    double dist[BK_IK_MAX_SOLS];
    int nc = 0;
    int ngeom = collect(R, wrist, nw, s, s, cand, dist, &nc);
    if (nc == 0 && free_joint >= 0) {
        /* A continuum whose seeded member violates a limit: scan the free joint. */
        for (int k = 0; k < BK_IK_FREE_GRID; k++) {
            double trial[6];
            for (int i = 0; i < 6; i++)
                trial[i] = s[i];
            trial[free_joint] = q_min[free_joint] + (q_max[free_joint] - q_min[free_joint]) *
                                                        ((double)k + 0.5) / BK_IK_FREE_GRID;
            int fr;
            nw = wrist_solutions(u, trial, seeded, wrist, &fr);
            if (nw > 0)
                ngeom += collect(R, wrist, nw, trial, s, cand, dist, &nc);
        }
    }
    (void)ngeom;
    if (nc == 0)
        return BK_E_LIMITS;
    int n = nc < max_sols ? nc : max_sols;
    for (int c = 0; c < n; c++)
        for (int i = 0; i < 6; i++)
            sols[c][i] = cand[c][i];
    return n;
}

int bk_ik_nearest(const double T[16], const double seed[6], double q_out[6])
{
    if (q_out == NULL || seed == NULL || !finite6(seed))
        return BK_E_BADARG;
    double sol[1][6];
    int n = bk_ik(T, seed, sol, 1);
    for (int i = 0; i < 6; i++)
        q_out[i] = n > 0 ? sol[0][i] : seed[i];
    return n > 0 ? BK_OK : n;
}

int bk_ik_nearest_batch(int n, const double *T, const double *seed, double *q_out, int *status)
{
    if (n < 0 || (n > 0 && (T == NULL || seed == NULL || q_out == NULL || status == NULL)))
        return BK_E_BADARG;
    int fails = 0;
    for (int k = 0; k < n; k++) {
        status[k] = bk_ik_nearest(T + 16 * k, seed + 6 * k, q_out + 6 * k);
        fails += status[k] != BK_OK;
    }
    return fails;
}

const char *bk_strerror(int code)
{
    switch (code) {
        case BK_OK: return "ok";
        case BK_E_UNREACHABLE: return "pose unreachable";
        case BK_E_LIMITS: return "pose reachable only outside the joint limits";
        case BK_E_BADARG: return "bad argument (NULL, non-finite, or not a rigid transform)";
        default: return "unknown status";
    }
}
