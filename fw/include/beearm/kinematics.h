/* Kinematics of the six-DOF arm: forward (D-H) and closed-form inverse, double precision.
 *
 * C twin of host/beearm/arm/kinematics.py (the reference; same formulas in the same order, held to
 * <= 1e-12 by tests/arm/test_kinematics.py).  Geometry, joint limits, tolerances and status
 * codes are generated from Python (beearm/gen/dh.h, beearm/gen/kinematics_consts.h).
 * Derivation and limits in docs/kinematics.md.
 *
 * Units: joint angles q in rad (the joint variable; D-H theta_i = q_i + offset_i),
 * lengths in mm.  Poses are 4x4 homogeneous transforms, row-major double[16]
 * (T[4*r + c]): rotation in the upper-left 3x3, position (mm) in T[3], T[7], T[11].
 *
 * FK:  T = A1 A2 ... A6, A_i = Rot_z(theta_i) Trans_z(d_i) Trans_x(a_i) Rot_x(alpha_i).
 * IK:  shoulder axes 1-3 meet at S = (0, 0, L0); the wrist point W = p - L3 x6 (x6 =
 *      first column of R).  u = R^T (W - S) fixes theta4..theta6, R03 = R R36^T fixes
 *      theta1..theta3 (a Z-Y-Z Euler set).  Up to 8 solutions.
 * Singular poses return solutions whose FK equals the pose (to a few
 *      BK_IK_SING_TOL_MM); the free or weakly determined angle is the member of its
 *      tolerance band nearest the seed (NULL seed: zeros): elbow straight (q4 = 0):
 *      q5 = seed q5; shoulder aligned (q2 = +-90 deg): the nearest in-limit split of
 *      q1 +- q3; wrist (q5 = +-90 deg): the merged q6 root nearest seed q6; axis 6
 *      through S: q6 = seed q6.  If that member violates a limit the free joint is
 *      scanned (BK_IK_FREE_GRID points).
 * Limits: |q_i| within BK_JOINT_MIN/MAX (+ BK_LIMIT_TOL_RAD); a pose T must be finite,
 *      its rotation orthonormal with det +1 (to BK_IK_ORTHO_TOL) and bottom row 0 0 0 1.
 * Status: BK_OK (0) or a negative BK_E_* code (beearm/gen/kinematics_consts.h); on
 *      error nothing is written to the outputs except where stated.  No malloc, no I/O. */
#ifndef BEEARM_KINEMATICS_H
#define BEEARM_KINEMATICS_H

#include "beearm/gen/dh.h"
#include "beearm/gen/kinematics_consts.h"

#define BK_IK_MAX_SOLS 8 /* closed-form solutions of a regular pose */

/* Forward kinematics of q (rad) -> T (row-major 4x4, mm).  BK_E_BADARG on NULL or a
 * non-finite q (T untouched).  Joint limits are not enforced here. */
int bk_fk(const double q[6], double T[16]);

/* Every closed-form solution of T within the joint limits, nearest to seed first
 * (Euclidean distance in joint space; NULL seed = zero configuration).  Writes the
 * min(n, max_sols) nearest into sols and returns that count (>= 1), or:
 *   BK_E_UNREACHABLE  the wrist point or the orientation cannot be reached at all,
 *   BK_E_LIMITS       reachable, but every solution violates a joint limit,
 *   BK_E_BADARG       NULL T/sols, max_sols < 1, non-finite seed, T not a rigid pose. */
int bk_ik(const double T[16], const double *seed, double sols[][6], int max_sols);

/* The solution nearest to seed (required), as bk_ik; 0 (BK_OK) or a negative code.
 * On a pose error q_out is set to seed (the safe "stay where you are" answer); with a
 * NULL or non-finite seed (BK_E_BADARG) q_out is left untouched. */
int bk_ik_nearest(const double T[16], const double seed[6], double q_out[6]);

/* n independent bk_ik_nearest calls (T: n*16, seed and q_out: n*6, status: n codes);
 * returns the number of failed poses, or BK_E_BADARG (n < 0, NULL array; nothing
 * written).  For batch use from the host (ctypes, benchmarks). */
int bk_ik_nearest_batch(int n, const double *T, const double *seed, double *q_out, int *status);

/* 1 if every q_i is within its limits (+ BK_LIMIT_TOL_RAD) and finite, else 0. */
int bk_within_limits(const double q[6]);

/* Short English text for a BK_* status code (static storage). */
const char *bk_strerror(int code);

#endif
