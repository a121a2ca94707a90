"""Metrics of a SIL/HIL run (merged log of beearm.rig.hil; Ts = 1 ms ticks).

Window: from the motion command's tick (``meta["motion_tick"]``) to the end of the run
(the motion plus the settling tail).  Over the window, with k the tick:

* Cartesian tracking error (circle): e_k = p(q_k) − p(q_target,k) in mm, both by
  ``beearm.arm.kinematics.fk`` — q the plant's TRUE joint angles (the encoders quantise
  them to < 0.02 mrad, far below the errors), q_target the firmware's set-point, which
  is the on-board IK of the commanded path (so p(q_target) is the commanded path as the
  firmware realised it; its distance from the ideal circle, from the first point on
  it (after the joint-space approach), is reported as ``path_dev_mm``).  RMS = sqrt(mean |e_k|²); max = max |e_k|; per-axis RMS of e_x, e_y,
  e_z (Fig. 12).
* Per-joint RMS error: sqrt(mean (q_target − q)²), rad.
* Square wave, per step of size s from target a to b = a + s, the window running from the
  step's tick to the next step's (the hold), t from the step; the definitions are
  ``beearm.tuning.response``'s (the "engineer" tuning criterion measures the same):
  overshoot % = 100·max(0, max σ(q − b))/|s| (σ = sign s); 2 % settling time = time after
  which |q − b| stays ≤ max(2 % |s|, 1 mrad) up to the next step (∞ if still outside at
  its end); rise time = 10 % → 90 % of the step (first crossings; ∞ if 90 % never
  reached); final (steady-state) error = |mean q over the last 50 ms of the hold − b|;
  effort RMS = sqrt(mean duty_j²) and saturation = share of ticks with |duty_j| ≥ 0.99
  over the joint's own steps; windup = time the output is saturated towards the step
  while the joint is already past the target (σ·duty ≥ 0.99 and σ(q − b) > 0: a P+D law
  pushes back there, so it is the integrator unwinding; 0 for a loop without windup).
  Per joint the worst of its steps is reported (effort, saturation: over all its steps;
  windup: the sum), and the worst joint as the headline.
* Control effort: sqrt(mean Σ_j duty_j²) (duty, 1 = full on one joint), and the
  electrical energy delivered, Σ_k Σ_j V_bus·duty_j·i_j·Ts (J; braking returns show
  as negative contributions).
* Time in saturation: share of window ticks with any |duty_j| ≥ 0.99 (%).
* Duty chatter: per joint the RMS of the duty's tick-to-tick change over the window
  (``beearm.tuning.response.increment_rms``; the engineer criterion's target on its
  circles is 0.01 per tick).
* Circle (Cartesian) tracking: RMS and max of |e_k| in mm, above.
* Faults: any tick with the supervisor in FAULT (the run then measures a stopped arm).
"""

from __future__ import annotations

import math

import numpy as np

from beearm.arm import kinematics
from beearm.tuning import response as R

SAT_LEVEL = R.SAT_LEVEL
SETTLE_FRAC = R.SETTLE_FRAC
SETTLE_MIN_RAD = R.SETTLE_MIN_RAD


def _window(log: dict, meta: dict) -> slice:
    return slice(int(meta.get("motion_tick", 0)), len(log["tick"]))


def positions_mm(q: np.ndarray) -> np.ndarray:
    return kinematics.fk(np.asarray(q, float))[:, :3, 3]


def cartesian_error(log: dict, meta: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t_s, p_cmd mm, e mm) over the window (ticks with a telemetry record)."""
    w = _window(log, meta)
    qt, q = log["q_target"][w], log["q"][w]
    ok = np.all(np.isfinite(qt), axis=1)
    p_cmd = positions_mm(qt[ok])
    e = positions_mm(q[ok]) - p_cmd
    return log["time_s"][w][ok], p_cmd, e


def path_deviation_mm(p_cmd: np.ndarray, circle: dict) -> float:
    """Largest distance of the commanded points from the ideal circle (XY plane)."""
    c = np.asarray(circle["centre_mm"])
    d = p_cmd - c
    dev = np.hypot(np.hypot(d[:, 0], d[:, 1]) - circle["radius_mm"], d[:, 2])
    on = np.nonzero(dev < 0.05)[0]  # skip the joint-space approach to the start point
    return float(np.max(dev[on[0]:])) if len(on) else float(np.max(dev))


def common(log: dict, meta: dict) -> dict:
    w = _window(log, meta)
    err = log["q_target"][w] - log["q"][w]
    duty = log["duty_applied"][w]
    ts = float(meta.get("ts_s", 1e-3))
    v_bus = float(meta.get("v_bus", 24.0))
    st = log["state"][w]
    return {
        "joint_rms_rad": [float(x) for x in np.sqrt(np.nanmean(err ** 2, axis=0))],
        "effort_rms": float(np.sqrt(np.mean(np.sum(duty ** 2, axis=1)))),
        "duty_increment_rms": [float(x) for x in R.increment_rms(duty)],
        "energy_j": float(np.sum(v_bus * duty * log["current"][w]) * ts),
        "saturation_pct": float(100.0 * np.mean(np.any(np.abs(duty) >= SAT_LEVEL, axis=1))),
        "fault": bool(np.any(st == 2)),
        "faults": meta.get("faults", []),
        "telemetry_missing": int(meta.get("telemetry_missing", 0)),
    }


def circle_metrics(log: dict, meta: dict) -> dict:
    t, p_cmd, e = cartesian_error(log, meta)
    n = np.linalg.norm(e, axis=1)
    out = {
        "cart_rms_mm": float(np.sqrt(np.mean(n ** 2))),
        "cart_max_mm": float(np.max(n)),
        "axis_rms_mm": [float(x) for x in np.sqrt(np.mean(e ** 2, axis=0))],
        "path_dev_mm": path_deviation_mm(p_cmd, meta["circle"]) if "circle" in meta else math.nan,
    }
    out.update(common(log, meta))
    return out


def step_response(t: np.ndarray, q: np.ndarray, target: float, size: float) -> tuple[float, float]:
    """(overshoot %, settling time s) of one step, t measured from the step."""
    if size == 0:
        return 0.0, 0.0
    return R.overshoot_pct(q, target, size), R.settling_s(t, q, target, size)


PER_JOINT = ("overshoot_pct", "settling_s", "rise_s", "final_err_rad", "windup_s", "effort_rms", "saturation_pct")


def square_metrics(log: dict, meta: dict) -> dict:
    steps = meta["steps"]
    per_joint: dict[int, dict] = {}
    dsum: dict[int, list] = {}
    n = len(log["tick"])
    duty = log["duty_applied"]
    for i, s in enumerate(steps):
        j = s["joint"]
        k0 = s["tick"]
        k1 = steps[i + 1]["tick"] if i + 1 < len(steps) else n
        t = log["time_s"][k0:k1] - log["time_s"][k0]
        r = R.step(t, log["q"][k0:k1, j], s["target"], s["size"], duty[k0:k1, j])
        d = per_joint.setdefault(j, {"overshoot_pct": 0.0, "settling_s": 0.0, "rise_s": 0.0, "final_err_rad": 0.0,
                                     "windup_s": 0.0})
        for k in ("overshoot_pct", "settling_s", "rise_s", "final_err_rad"):
            d[k] = max(d[k], r[k])
        d["windup_s"] += r["windup_s"]
        dsum.setdefault(j, []).append(duty[k0:k1, j])
    for j, d in per_joint.items():
        u = np.concatenate(dsum[j])
        d["effort_rms"] = float(np.sqrt(np.mean(u * u)))
        d["saturation_pct"] = float(100.0 * np.mean(np.abs(u) >= SAT_LEVEL))
    out = {"per_joint": {str(j): v for j, v in sorted(per_joint.items())}}
    for k in ("overshoot_pct", "settling_s", "rise_s", "final_err_rad", "windup_s"):
        out[k] = max(v[k] for v in per_joint.values())
    out.update(common(log, meta))
    return out


def metrics(log: dict, meta: dict) -> dict:
    exp = meta.get("experiment")
    if exp == "circle":
        return circle_metrics(log, meta)
    if exp == "square":
        return square_metrics(log, meta)
    return common(log, meta)
