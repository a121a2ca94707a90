"""Motion-profile timings: C core (native, -O2) and the Python reference.

What a 1 kHz control tick pays for the reference: one bk_traj_joint_eval of a joint
move, or one bk_path_ik_next of a Cartesian circle (path pose and bk_ik_nearest plus the
jump and limit checks).  The C figures come from a small timing program compiled here
against fw/src/trajectory.c and fw/src/kinematics.c with the host variant's flags.  It
times per call with clock_gettime and reports the median, p99 and max over every
sample of the path.  These are x86-64 host figures: the Cortex-A9 figures need the
board (qemu-user timings mean nothing).
"""

from __future__ import annotations

import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

TITLE = "Motion profiles (trajectory)"

C_BENCH = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "beearm/kinematics.h"
#include "beearm/trajectory.h"

static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }
static int cmp(const void *a, const void *b) { double x = *(const double *)a, y = *(const double *)b; return (x > y) - (x < y); }
static void stats(const char *name, double *d, int n) {
    qsort(d, (size_t)n, sizeof *d, cmp);
    printf("%s %d %.4f %.4f %.4f\n", name, n, 1e6 * d[n / 2], 1e6 * d[(int)(0.99 * (n - 1))], 1e6 * d[n - 1]);
}

int main(void) {
    enum { N = 20000 };
    static double dt[N];
    double q0[6] = {0.1, -0.4, 0.7, 0.0, 1.1, -2.0}, q1[6] = {-1.2, 0.5, 0.75, 2.0, -0.3, 2.5};
    double v[6] = {2, 2, 3, 4, 6, 6}, a[6] = {10, 8, 12, 20, 40, 40}, q[6], qd[6], qdd[6];
    bk_traj_joint p;
    for (int k = 0; k < N; k++) {            /* planning (6 axes) */
        double t0 = now();
        bk_traj_joint_plan(&p, q0, q1, v, a, 1e-3, k & 1);
        dt[k] = now() - t0;
    }
    stats("plan", dt, N);
    bk_traj_joint_plan(&p, q0, q1, v, a, 1e-3, BK_TRAJ_SYNC_TIME);
    for (int k = 0; k < N; k++) {            /* one control tick of a joint move */
        double t = (double)(k % (p.n_periods + 1)) * 1e-3, t0 = now();
        bk_traj_joint_eval(&p, t, q, qd, qdd);
        dt[k] = now() - t0;
    }
    stats("joint_eval", dt, N);

    static const double deg[6] = {15, 20, 25, 30, 35, 45};
    double qs[6], T[16];
    for (int i = 0; i < 6; i++) qs[i] = deg[i] * (BK_TRAJ_TWO_PI / 360.0);
    bk_fk(qs, T);
    bk_circle_spec c; memset(&c, 0, sizeof c);
    c.centre[0] = T[3] - 40.0; c.centre[1] = T[7]; c.centre[2] = T[11];
    c.radius = 40.0; c.normal[2] = 1.0; c.period = 2.0; c.accel = 400.0; c.turns = 3.0;
    for (int i = 0; i < 3; i++) for (int j = 0; j < 3; j++) c.R[i * 3 + j] = T[i * 4 + j];
    c.ts = 1e-3;
    bk_path path; bk_path_circle_init(&path, &c);
    int n = (int)path.prof.n_periods + 1;
    double *d2 = malloc(sizeof(double) * (size_t)n);
    for (int k = 0; k < n; k++) {
        double t0 = now();
        bk_path_eval(&path, k * 1e-3, T);
        d2[k] = now() - t0;
    }
    stats("path_eval", d2, n);
    double v6[6] = {3, 3, 3, 3, 3, 3}, a6[6] = {30, 30, 30, 30, 30, 30}, t;
    bk_path_ik s;
    double t0 = now();
    int rc = bk_path_ik_init(&s, &path, qs, v6, a6, 0.0);
    double tinit = now() - t0;
    int k = 0;
    for (;;) {
        t0 = now();
        rc = bk_path_ik_next(&s, &t, q, qd, qdd);
        double e = now() - t0;
        if (rc != 1) break;
        d2[k++] = e;
    }
    if (rc != 0 || k != n) { printf("stream failed rc=%d k=%d n=%d\n", rc, k, n); return 1; }
    stats("ik_stream", d2, n);
    t0 = now();
    rc = bk_path_ik_check(&path, qs, v6, a6, 0.0, NULL, NULL);
    printf("check %d %.4f %d %.4f\n", n, 1e3 * (now() - t0), rc, 1e6 * tinit);
    free(d2);
    return 0;
}
"""


def _c_figures(root: Path) -> dict[str, tuple]:
    with tempfile.TemporaryDirectory() as tmp:
        src, exe = Path(tmp) / "bench.c", Path(tmp) / "bench"
        src.write_text(C_BENCH)
        cmd = ["gcc", "-std=c11", "-O2", f"-I{root}/fw/include", "-o", str(exe), str(src),
               str(root / "fw/src/trajectory.c"), str(root / "fw/src/kinematics.c"), "-lm"]
        subprocess.run(cmd, check=True, capture_output=True, text=True)
        out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    figs = {}
    for line in out.splitlines():
        name, *vals = line.split()
        figs[name] = tuple(float(v) for v in vals)
    return figs


def _py_figures() -> dict[str, float]:
    from beearm.arm import kinematics
    from beearm.arm import trajectory as tr

    q0 = np.array([0.1, -0.4, 0.7, 0.0, 1.1, -2.0])
    q1 = np.array([-1.2, 0.5, 0.75, 2.0, -0.3, 2.5])
    v, a = np.array([2, 2, 3, 4, 6, 6.0]), np.array([10, 8, 12, 20, 40, 40.0])
    n = 2000
    t0 = time.perf_counter()
    for _ in range(n):
        p = tr.plan_joint(q0, q1, v, a, ts=1e-3)
    plan = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    for k in range(n):
        p.eval(k * 1e-3)
    ev1 = (time.perf_counter() - t0) / n
    tt = np.arange(p.n_periods + 1) * 1e-3
    t0 = time.perf_counter()
    p.eval(tt)
    evv = (time.perf_counter() - t0) / len(tt)
    qs = np.radians([15, 20, 25, 30, 35, 45.0])
    T = kinematics.fk(qs)
    circ = tr.Circle(T[:3, 3] - [40.0, 0, 0], 40.0, T[:3, :3], normal=[0, 0, 1], period=2.0, accel=400.0,
                     turns=1.0, ts=1e-3)
    t0 = time.perf_counter()
    s = circ.to_joints(qs, np.full(6, 3.0), np.full(6, 30.0))
    conv = (time.perf_counter() - t0) / len(s.t)
    return dict(plan=plan, eval1=ev1, evalv=evv, conv=conv, conv_n=len(s.t))


def run() -> str:
    root = Path(__file__).resolve().parents[2]
    c = _c_figures(root)
    py = _py_figures()
    us = 1e6
    lines = [
        "C core, native x86-64, gcc -O2, per call (µs): median / p99 / max over N calls.",
        "",
        "| operation | N | median µs | p99 µs | max µs |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    names = {
        "plan": "bk_traj_joint_plan (6 axes, ts = 1 ms, both sync modes)",
        "joint_eval": "bk_traj_joint_eval (6 axes): one tick of a joint move",
        "path_eval": "bk_path_eval (circle pose)",
        "ik_stream": "bk_path_ik_next: one tick of a circle (pose + bk_ik_nearest + checks)",
    }
    for key, label in names.items():
        n, med, p99, mx = c[key]
        lines.append(f"| {label} | {int(n)} | {med:.3f} | {p99:.3f} | {mx:.3f} |")
    n, ms, rc, init_us = c["check"]
    lines += [
        "",
        f"bk_path_ik_check (dry run of the whole path): {ms:.2f} ms wall time (preemption included) for {int(n)} samples of a 3-turn "
        f"40 mm circle at 1 kHz (rc {int(rc)}); bk_path_ik_init {init_us:.2f} µs.  The median Cartesian "
        f"tick is {c['ik_stream'][1] / 10:.2f} % of a 1 kHz period ({c['ik_stream'][1] / 1:.2f} of 1000 µs) "
        "on this host.  The max column is OS preemption on a shared 2-core machine, not a bound of "
        "the code (no loop in it depends on the data beyond the fixed IK branches).  Cortex-A9 "
        "figures need the board.",
        "",
        "Python reference (same machine):",
        "",
        "| operation | µs per call/sample |",
        "| --- | ---: |",
        f"| plan_joint (6 axes) | {py['plan'] * us:.1f} |",
        f"| JointProfile.eval, scalar t | {py['eval1'] * us:.1f} |",
        f"| JointProfile.eval, vectorised over the whole move (per sample) | {py['evalv'] * us:.3f} |",
        f"| Circle.to_joints, per sample (IK + checks, {py['conv_n']} samples) | {py['conv'] * us:.1f} |",
    ]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(run())
