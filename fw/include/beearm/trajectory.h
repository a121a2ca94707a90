/* Motion profiles: synchronised trapezoidal joint moves and Cartesian line/circle paths.
 *
 * C twin of host/beearm/arm/trajectory.py (the reference; same formulas in the same order, held to
 * <= 1e-12 by tests/arm/test_trajectory.py).  Units: rad, rad/s, rad/s^2 for joints; mm,
 * mm/s, mm/s^2 for paths; s for time.  Poses are 4x4 homogeneous transforms, row-major
 * double[16], as in beearm/kinematics.h.  No malloc, no I/O: callers own every struct.
 *
 * Trapezoid per axis (distance D, acceleration a, cruise v_c, ramp t_a, duration T):
 *   x(t) = a t^2/2 (t < t_a),  v_c (t - t_a/2) (t_a <= t <= T - t_a),  D - a (T-t)^2/2.
 *   Minimum time: D/v + v/a when D >= v^2/a, else 2 sqrt(D/a) (triangular move).
 *   Stretched to a longer T at the same a: v_c = 2D / (T + sqrt(T^2 - 4D/a)).
 * Synchronisation (all axes start at 0 and arrive at T):
 *   BK_TRAJ_SYNC_TIME  : T = slowest axis's minimum time, others cruise slower.
 *   BK_TRAJ_SYNC_PHASE : one normalised profile for all axes (straight line in joint
 *                        space), T from the tightest normalised limits (>= SYNC_TIME's).
 *   ts > 0 rounds T up to whole sample periods and refits; ts = 0 keeps it continuous.
 *   eval: t >= T gives q1 exactly, t <= 0 gives q0, with zero velocity/acceleration.
 * Paths: line p0 -> p1 (trapezoid in arc length), circle c + r (cos phi u + sin phi v)
 *   with phi = phase + s(t), s a trapezoid in rad (cruise 2 pi / period or speed / r,
 *   ramp accel / r): the tool starts and ends at rest on the path.  Orientation constant,
 *   or (circle, rotate = 1) turned about the plane normal by s(t).
 * Joint streaming (bk_path_ik_*): IK of each sample seeded with the previous solution;
 *   checks per sample: a jump (|dq| > jump_max, default BK_TRAJ_JUMP_MAX, and > v_max ts:
 *   a branch switch), then |dq|/ts <= v_max,
 *   |second difference|/ts^2 <= a_max (slack BK_TRAJ_LIMIT_RTOL, BK_TRAJ_ACC_ATOL).
 *   A sample is emitted only after its own and its neighbours' checks passed (one-sample
 *   look-ahead: qd, qdd are central differences, the path at rest outside [0, T]).
 *   bk_path_ik_check runs the whole stream as a dry run, so a controller can refuse a
 *   path before moving: streaming alone would stop mid-path on an error.
 * Limits: v_max, a_max finite > 0; positions finite; ts 0 or in [BK_TRAJ_TS_MIN,
 *   BK_TRAJ_TS_MAX]; T <= BK_TRAJ_T_MAX.  Functions return BK_TRAJ_OK (0) or a negative
 *   BK_TRAJ_E* code (gen/traj.h).  A failed plan is a safe one: it holds still at q0 (at
 *   0 if q0 was not finite) with n_periods = -1; a failed path has kind BK_PATH_NONE.
 *   Full text: docs/trajectory.md. */
#ifndef BEEARM_TRAJECTORY_H
#define BEEARM_TRAJECTORY_H

#include <stdint.h>

#include "beearm/gen/dh.h"
#include "beearm/gen/traj.h"

#define BK_TRAJ_AXES BK_N_JOINTS /* joints of the arm; internal 1-axis profiles use n = 1 */

/* A synchronised move of n axes (n = BK_TRAJ_AXES for joint plans). */
typedef struct {
    int n;
    int sync;
    double q0[BK_TRAJ_AXES], q1[BK_TRAJ_AXES];
    double sgn[BK_TRAJ_AXES]; /* +1 / -1 direction */
    double dist[BK_TRAJ_AXES]; /* |q1 - q0| */
    double acc[BK_TRAJ_AXES]; /* acceleration used (<= a_max) */
    double vc[BK_TRAJ_AXES]; /* cruise velocity (<= v_max) */
    double ta[BK_TRAJ_AXES]; /* ramp time (<= T/2) */
    double T; /* duration, s */
    double ts; /* sample period, s (0: continuous) */
    int64_t n_periods; /* T / ts when ts > 0 */
} bk_traj_joint;

/* Plan q0 -> q1 under per-joint v_max, a_max.  sync: BK_TRAJ_SYNC_TIME or _PHASE. */
int bk_traj_joint_plan(bk_traj_joint *plan, const double q0[BK_TRAJ_AXES],
                       const double q1[BK_TRAJ_AXES], const double vmax[BK_TRAJ_AXES],
                       const double amax[BK_TRAJ_AXES], double ts, int sync);

/* Position, velocity, acceleration of every axis at time t (s); qd/qdd may be NULL.
 * A NaN t is treated as t <= 0 (q0). */
void bk_traj_joint_eval(const bk_traj_joint *plan, double t, double *q, double *qd, double *qdd);

enum {
    BK_PATH_NONE = 0,
    BK_PATH_LINE = 1,
    BK_PATH_CIRCLE = 2
};

typedef struct {
    int kind;
    bk_traj_joint prof; /* n = 1: s(t) in mm (line) or rad (circle) */
    double R[9]; /* orientation at s = 0, row-major */
    /* line */
    double p0[3], p1[3], length;
    /* circle */
    double centre[3], u[3], v[3], normal[3];
    double radius, phase, omega, alpha, turns;
    int rotate;
} bk_path;

typedef struct {
    double centre[3]; /* mm */
    double radius; /* mm, > 0 */
    int by_axes; /* 0: plane from normal[]; 1: from axis_u[], axis_v[] */
    double normal[3];
    double axis_u[3], axis_v[3]; /* need not be unit or orthogonal, not parallel */
    double period; /* s per turn at cruise, or 0 to use speed */
    double speed; /* mm/s at cruise when period is 0 */
    double accel; /* mm/s^2, tangential ramp */
    double turns; /* revolutions; negative: v -> u direction */
    double phase; /* rad, start angle from u towards v */
    int rotate; /* 0: constant orientation R; 1: R turned about n by s */
    double R[9]; /* orientation, row-major rotation matrix */
    double ts; /* s: sample period (0: continuous) */
} bk_circle_spec;

int bk_path_line_init(bk_path *path, const double p0[3], const double p1[3], const double R[9],
                      double speed, double accel, double ts);
int bk_path_circle_init(bk_path *path, const bk_circle_spec *spec);

/* Pose at time t (s) into T_out (row-major 4x4).  BK_TRAJ_ENULL / EGEOM if uninitialised. */
int bk_path_eval(const bk_path *path, double t, double T_out[16]);

static inline double bk_path_duration(const bk_path *path)
{
    return path->prof.T;
}

/* Streaming Cartesian -> joint converter for a control loop: one bk_ik_nearest per call.
 * Samples k = 0 .. n_samples-1 at t = k * ts (ts = the path's, which must be > 0). */
typedef struct {
    const bk_path *path;
    double vmax[BK_TRAJ_AXES], amax[BK_TRAJ_AXES], jump_max, ts;
    int64_t n_samples; /* n_periods + 1 */
    int64_t next; /* index of the next sample to emit */
    int64_t solved; /* samples solved so far (next + 1 while streaming) */
    double q[3][BK_TRAJ_AXES]; /* q[next-1], q[next], q[next+1] */
    int status; /* 0 while healthy, then the sticky error (BK_TRAJ_E*) */
    int64_t err_index; /* first failing sample (-1 if none) */
    int err_joint; /* 0-based joint of a jump / limit error (-1 if none) */
    int ik_status; /* bk_ik_nearest's code of an BK_TRAJ_EIK failure */
} bk_path_ik;

/* Start converting path (seeded with seed, e.g. the measured joints); jump_max 0 means
 * BK_TRAJ_JUMP_MAX.  Solves sample 0; the path must outlive the streamer. */
int bk_path_ik_init(bk_path_ik *s, const bk_path *path, const double seed[BK_TRAJ_AXES],
                    const double vmax[BK_TRAJ_AXES], const double amax[BK_TRAJ_AXES],
                    double jump_max);

/* Emit the next checked sample: returns 1 (t, q, qd, qdd written; qd/qdd may be NULL),
 * 0 when the path is done, or the sticky negative error with s->err_index/err_joint.
 * On an error nothing is written: the caller holds its last reference. */
int bk_path_ik_next(bk_path_ik *s, double *t, double q[BK_TRAJ_AXES], double qd[BK_TRAJ_AXES],
                    double qdd[BK_TRAJ_AXES]);

/* Dry run of the whole conversion (the same checks, nothing kept): 0 or the first error,
 * with its sample index / joint in *err_index / *err_joint (either may be NULL). */
int bk_path_ik_check(const bk_path *path, const double seed[BK_TRAJ_AXES],
                     const double vmax[BK_TRAJ_AXES], const double amax[BK_TRAJ_AXES],
                     double jump_max, int64_t *err_index, int *err_joint);

#endif
