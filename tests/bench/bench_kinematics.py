"""IK time per solve: closed form (C firmware core, Python reference) vs a numeric reference.

Poses: FK of in-limit joint vectors (fixed RNG), as a controller meets them, each solve
seeded with a nearby joint vector (the pose's own joints + N(0, 0.05 rad) noise, clipped
to the limits), in two sets: uniformly random, and singular neighbourhoods (θ4 = 0,
q2 = ±90°, q5 = ±90°, exactly or 1e-9 rad off).  The same poses and seeds go to:
* C   ``bk_ik_nearest_batch`` (libbeearm, x86-64 host build; one ctypes call per batch),
* Python ``beearm.arm.kinematics.ik_nearest``,
* Robotics Toolbox for Python ``ikine_LM`` (Levenberg–Marquardt, default tolerances,
  joint limits on, q0 = the seed) and its C++ ``ik_LM`` — the optional bench dependency.
"Failed" = the solver reported failure or its pose error exceeds 1e-6 mm / 1e-6 rad.
"""

from __future__ import annotations

import time

import numpy as np

from beearm.arm import dh
from beearm.arm import kinematics as K
from beearm.native import kinematics as KC

TITLE = "Inverse kinematics: closed form (C, Python) vs Robotics Toolbox ikine_LM"

N_RANDOM = 1000
N_SINGULAR = 300
N_RTB = 300  # numeric solver: fewer poses (it is ~100x slower), the first ones of each set
TOL_MM, TOL_RAD = 1e-6, 1e-6
TIGHT_TOL = 1e-24  # toolbox residual E = ½ eᵀe (m, rad): ~1e-9 mm needs E ~ 1e-24


def _poses(rng):
    lo, hi = K.JOINT_LIMITS[:, 0], K.JOINT_LIMITS[:, 1]
    q_rand = rng.uniform(lo, hi, (N_RANDOM, 6))
    q_sing = rng.uniform(lo, hi, (N_SINGULAR, 6))
    fam = rng.integers(0, 3, N_SINGULAR)
    off = np.where(rng.random(N_SINGULAR) < 0.5, 0.0, 1e-9)
    sign = rng.choice([-1.0, 1.0], N_SINGULAR)
    q_sing[fam == 0, 3] = off[fam == 0]
    q_sing[fam == 1, 1] = sign[fam == 1] * np.pi / 2 + off[fam == 1]
    q_sing[fam == 2, 4] = sign[fam == 2] * np.pi / 2 + off[fam == 2]
    out = {}
    for name, q in (("random", q_rand), ("singular", q_sing)):
        seeds = np.clip(q + rng.normal(0.0, 0.05, q.shape), lo, hi)
        out[name] = (q, K.fk(q), seeds)
    return out


def _errors(Ts, qs_out, fk=K.fk):
    dp = np.zeros(len(Ts))
    dr = np.zeros(len(Ts))
    for i, (T, q) in enumerate(zip(Ts, qs_out)):
        dp[i], dr[i] = K.pose_error(fk(q), T)
    return dp, dr


def _best_of(fn, repeats=3):
    best = None
    out = None
    for _ in range(repeats):
        t0 = time.process_time()
        out = fn()
        dt = time.process_time() - t0
        best = dt if best is None else min(best, dt)
    return best, out


def _row(name, n, seconds, ok, dp, dr):
    fails = int(np.sum(~ok))
    loose = int(np.sum(ok & ((dp > TOL_MM) | (dr > TOL_RAD))))
    med = float(np.median(dp[ok])) if ok.any() else float("nan")
    dpm = float(np.max(dp[ok])) if ok.any() else float("nan")
    drm = float(np.max(dr[ok])) if ok.any() else float("nan")
    return (f"| {name} | {n} | {seconds / n * 1e6:.2f} | {fails} ({100.0 * fails / n:.1f} %) "
            f"| {loose} ({100.0 * loose / n:.1f} %) | {med:.1e} | {dpm:.1e} | {drm:.1e} |")


def _rtb_robot():
    import roboticstoolbox as rtb

    links = [
        rtb.RevoluteDH(d=r.d / 1000.0, a=r.a / 1000.0, alpha=r.alpha, offset=r.offset, qlim=list(lim))
        for r, lim in zip(dh.DH_TABLE, dh.JOINT_LIMITS_RAD)
    ]
    return rtb.DHRobot(links, name="beearm")


def run() -> str:
    rng = np.random.default_rng(20261213)
    sets = _poses(rng)
    lines = [
        "Per-solve time is the process CPU time of the whole set divided by its size (best",
        "of 3 runs; CPU rather than wall time because the 2-core machine is shared; the C",
        "figure includes one ctypes call per batch, amortised).  \"failed\": the solver",
        "reported failure; \"> 1e-6\": reported success but the pose misses by more than",
        "1e-6 mm or 1e-6 rad.  Pose errors over the successful solves, with beearm's FK.",
        "",
        "| solver | poses | µs / solve | failed | > 1e-6 | median pos err (mm) | max pos err (mm) | max rot err (rad) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    rtb_note = ""
    try:
        robot = _rtb_robot()
        from spatialmath import SE3
    except Exception as exc:  # optional dependency: say so, never drop silently
        robot = None
        rtb_note = f"Robotics Toolbox not available ({type(exc).__name__}: {exc}); `make bench` installs it."
    for set_name, (q, Ts, seeds) in sets.items():
        n = len(q)
        KC.c_ik_nearest_batch(Ts[:10], seeds[:10])  # load/build the library outside the timing
        t_c, (qc, st) = _best_of(lambda: KC.c_ik_nearest_batch(Ts, seeds))
        dp, dr = _errors(Ts, qc)
        lines.append(_row(f"C bk_ik_nearest ({set_name})", n, t_c, st == 0, dp, dr))

        def py():
            out, ok = np.zeros((n, 6)), np.ones(n, bool)
            for i in range(n):
                try:
                    out[i] = K.ik_nearest(Ts[i], seeds[i])
                except K.KinematicsError:
                    ok[i] = False
            return out, ok

        t_p, (qp, okp) = _best_of(py)
        dp, dr = _errors(Ts, qp)
        lines.append(_row(f"Python ik_nearest ({set_name})", n, t_p, okp, dp, dr))
        if robot is None:
            continue
        m = min(N_RTB, n)
        Tm = Ts[:m].copy()
        Tm[:, :3, 3] /= 1000.0  # the toolbox model is in metres

        def rtb_py():
            out, ok = np.zeros((m, 6)), np.zeros(m, bool)
            for i in range(m):
                sol = robot.ikine_LM(SE3(Tm[i], check=False), q0=seeds[i])
                out[i], ok[i] = sol.q, bool(sol.success)
            return out, ok

        def rtb_cpp(**kw):
            out, ok = np.zeros((m, 6)), np.zeros(m, bool)
            for i in range(m):
                sol = robot.ik_LM(Tm[i], q0=seeds[i], **kw)
                out[i], ok[i] = sol.q, bool(sol.success)
            return out, ok

        rtb_py()  # warm-up (first call compiles/caches)
        tight = lambda: rtb_cpp(tol=TIGHT_TOL, ilimit=100)  # noqa: E731
        for label, fn, reps in (("RTB ikine_LM", rtb_py, 1), ("RTB ik_LM (C++)", rtb_cpp, 3),
                                (f"RTB ik_LM (C++), tol {TIGHT_TOL:g}, ilimit 100", tight, 3)):
            t_r, (qr, okr) = _best_of(fn, reps)
            dp, dr = _errors(Ts[:m], qr)
            lines.append(_row(f"{label} ({set_name})", m, t_r, okr, dp, dr))
    if rtb_note:
        lines += ["", rtb_note]
    else:
        import roboticstoolbox as rtb

        lines += ["", f"roboticstoolbox-python {rtb.__version__}, default tolerances (tol = 1e-6 "
                  "on its residual, ilimit 30, slimit 100), q0 = the seed."]
    lines += [
        "",
        "The closed form returns every solution (up to 8, here the nearest) to ~1e-10 mm and",
        "keeps the seed's free angle at singular poses; a numeric solver returns one solution",
        "near q0 at the accuracy its tolerance buys.",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    print(run())
