/* Host entry points of the motion profiles (see beearm/trajectory.h), so that the ctypes
 * binding (host/beearm/native/trajectory.py) keeps the firmware's structs opaque: it
 * allocates bk_traj_sizeof() bytes, passes plain arrays and scalars, and reads results
 * through the accessors below, so no layout is written twice.  Host-only glue. */
#include <stddef.h>
#include <string.h>

#include "beearm/trajectory.h"

size_t bk_host_traj_sizeof(int which);
int bk_host_circle_init(bk_path *path, const double centre[3], double radius, int by_axes,
                        const double normal[3], const double axis_u[3], const double axis_v[3],
                        double period, double speed, double accel, double turns, double phase,
                        int rotate, const double R[9], double ts);
void bk_host_joint_info(const bk_traj_joint *plan, double *T, double *ts, int64_t *n_periods);
void bk_host_path_info(const bk_path *path, double *T, double *ts, int64_t *n_periods);
void bk_host_path_ik_error(const bk_path_ik *s, int64_t *err_index, int *err_joint, int *ik_status);

/* 0: bk_traj_joint, 1: bk_path, 2: bk_path_ik; 0 for anything else */
size_t bk_host_traj_sizeof(int which)
{
    switch (which) {
        case 0: return sizeof(bk_traj_joint);
        case 1: return sizeof(bk_path);
        case 2: return sizeof(bk_path_ik);
        default: return 0;
    }
}

int bk_host_circle_init(bk_path *path, const double centre[3], double radius, int by_axes,
                        const double normal[3], const double axis_u[3], const double axis_v[3],
                        double period, double speed, double accel, double turns, double phase,
                        int rotate, const double R[9], double ts)
{
    bk_circle_spec spec;
    memset(&spec, 0, sizeof spec);
    memcpy(spec.centre, centre, sizeof spec.centre);
    spec.radius = radius;
    spec.by_axes = by_axes;
    memcpy(spec.normal, normal, sizeof spec.normal);
    memcpy(spec.axis_u, axis_u, sizeof spec.axis_u);
    memcpy(spec.axis_v, axis_v, sizeof spec.axis_v);
    spec.period = period;
    spec.speed = speed;
    spec.accel = accel;
    spec.turns = turns;
    spec.phase = phase;
    spec.rotate = rotate;
    memcpy(spec.R, R, sizeof spec.R);
    spec.ts = ts;
    return bk_path_circle_init(path, &spec);
}

void bk_host_joint_info(const bk_traj_joint *plan, double *T, double *ts, int64_t *n_periods)
{
    *T = plan->T;
    *ts = plan->ts;
    *n_periods = plan->n_periods;
}

void bk_host_path_info(const bk_path *path, double *T, double *ts, int64_t *n_periods)
{
    bk_host_joint_info(&path->prof, T, ts, n_periods);
}

void bk_host_path_ik_error(const bk_path_ik *s, int64_t *err_index, int *err_joint, int *ik_status)
{
    *err_index = s->err_index;
    *err_joint = s->err_joint;
    *ik_status = s->ik_status;
}
