"""Step-response figures of one joint, shared by the report (``beearm.rig.metrics``) and the
"engineer" tuning criterion (``beearm.tuning.problem``), so both measure the same thing.

One step: at t = 0 the set-point jumps from a to b = a + s (s ≠ 0, rad); ``t`` (s) are the
sample times from the step, ``q`` (rad) the joint angle at those times, ``duty`` (1 = full,
optional) the output applied over [t_k, t_k+1).  The window is the whole of ``t`` (in the
experiments: until the next step).  With σ = sign(s):

* overshoot (%)   100 · max(0, max_k σ·(q_k − b)) / |s|.
* settling (s)    band = max(SETTLE_FRAC·|s|, SETTLE_MIN_RAD) (2 % of the step, never below
                  1 mrad: the encoder and friction limit cycle set a floor); the time of the
                  first sample after the last one outside |q − b| ≤ band; 0 if none is
                  outside, ∞ if the last sample is still outside (not settled in the window).
* rise (s)        10–90 %: first t with σ·(q − a) ≥ 0.9|s| minus first t with ≥ 0.1|s|
                  (∞ if 90 % is never reached).
* final error (rad)  |mean(q) − b| over the last FINAL_WINDOW_S of the window (the
                  steady-state error a slow integrator or Coulomb friction leaves; a mean,
                  so a ±1-count limit cycle reads as its offset, not its amplitude).
* windup (s)      time during which the output is saturated (σ·duty ≥ SAT_LEVEL) *towards*
                  the step although the joint is already past the target (σ·(q − b) > 0):
                  a P+D term alone pushes back there, so this is the integrator (or the
                  fractional integrator's memory) still unwinding.  0 for a loop without windup.
* effort RMS      sqrt(mean duty²) over the window (duty 1 = full).
* saturation (%)  100 · share of samples with |duty| ≥ SAT_LEVEL.

Duty chatter, of any run (not only steps): ``increment_rms(duty)`` = per joint
sqrt(mean_k (duty_k − duty_{k−1})²), duty per tick.  On a smooth reference the intended
duty moves by ≪ 0.001 per 1 ms tick, so what this reads is the encoder's quantisation
through the derivative (a count of 20 µrad is a kick of ≈ 0.014·Kd duty through a 100 Hz
filter): a ±a switching at the tick rate reads 2a.
"""

from __future__ import annotations

import math

import numpy as np

SAT_LEVEL = 0.99
SETTLE_FRAC = 0.02
SETTLE_MIN_RAD = 1e-3
FINAL_WINDOW_S = 0.05


def overshoot_pct(q: np.ndarray, target: float, size: float) -> float:
    if size == 0:
        return 0.0
    return max(0.0, float(np.max(math.copysign(1.0, size) * (q - target)))) / abs(size) * 100.0


def settling_s(t: np.ndarray, q: np.ndarray, target: float, size: float) -> float:
    band = max(SETTLE_FRAC * abs(size), SETTLE_MIN_RAD)
    outside = np.nonzero(np.abs(q - target) > band)[0]
    if len(outside) == 0:
        return 0.0
    last = outside[-1]
    if last == len(q) - 1:
        return math.inf
    return float(t[last + 1] - t[0])


def rise_s(t: np.ndarray, q: np.ndarray, target: float, size: float) -> float:
    if size == 0:
        return 0.0
    prog = math.copysign(1.0, size) * (q - (target - size))  # progress towards b, rad
    hi = np.nonzero(prog >= 0.9 * abs(size))[0]
    if len(hi) == 0:
        return math.inf
    lo = np.nonzero(prog >= 0.1 * abs(size))[0]
    return float(t[hi[0]] - t[lo[0]])


def final_error_rad(t: np.ndarray, q: np.ndarray, target: float) -> float:
    w = t >= t[-1] - FINAL_WINDOW_S + 1e-9
    return abs(float(np.mean(q[w])) - target)


def windup_s(t: np.ndarray, q: np.ndarray, duty: np.ndarray, target: float, size: float) -> float:
    if size == 0 or len(t) < 2:
        return 0.0
    sg = math.copysign(1.0, size)
    dt = float(t[1] - t[0])
    return float(np.count_nonzero((sg * (q - target) > 0) & (sg * duty >= SAT_LEVEL))) * dt


def step(t, q, target: float, size: float, duty=None) -> dict:
    """All figures of one step (module docstring); the duty-based ones only with ``duty``."""
    t, q = np.asarray(t, float), np.asarray(q, float)
    out = {"overshoot_pct": overshoot_pct(q, target, size), "settling_s": settling_s(t, q, target, size),
           "rise_s": rise_s(t, q, target, size), "final_err_rad": final_error_rad(t, q, target)}
    if duty is not None:
        u = np.asarray(duty, float)
        out.update(windup_s=windup_s(t, q, u, target, size), effort_rms=float(np.sqrt(np.mean(u * u))),
                   saturation_pct=float(100.0 * np.mean(np.abs(u) >= SAT_LEVEL)))
    return out


def increment_rms(duty: np.ndarray) -> np.ndarray:
    """Per column (joint) the RMS of the tick-to-tick change of ``duty`` (n, joints)."""
    d = np.diff(np.asarray(duty, np.float64), axis=0)
    return np.sqrt(np.mean(d * d, axis=0))
