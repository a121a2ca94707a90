"""Step-response metrics (beearm.tuning.response, used by beearm.rig.metrics and the engineer
criterion) on synthetic signals whose figures are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beearm.rig import metrics
from beearm.tuning import response as R

TS = 1e-3
sizes = st.floats(-0.4, 0.4).filter(lambda s: abs(s) > 0.05)


@settings(max_examples=60, deadline=None)
@given(tau=st.floats(0.005, 0.08), size=sizes, a=st.floats(-1.0, 1.0))
def test_first_order_step(tau, size, a):
    """q = a + s(1 − e^(−t/τ)): no overshoot, rise 10–90 % = τ·ln 9, 2 % settling = τ·ln 50
    (the band: 2 % of |s|, or the 1 mrad floor), final error = |s|·e^(−T_end/τ)
    averaged over the last 50 ms — all within a tick."""
    t = np.arange(0, 0.75, TS)
    q = a + size * (1 - np.exp(-t / tau))
    b = a + size
    r = R.step(t, q, b, size)
    assert r["overshoot_pct"] == 0.0
    assert r["rise_s"] == pytest.approx(tau * math.log(9), abs=1.01 * TS)
    band = max(R.SETTLE_FRAC * abs(size), R.SETTLE_MIN_RAD)
    assert r["settling_s"] == pytest.approx(tau * math.log(abs(size) / band), abs=1.01 * TS)
    w = t >= t[-1] - R.FINAL_WINDOW_S + 1e-9
    assert r["final_err_rad"] == pytest.approx(abs(size) * float(np.mean(np.exp(-t[w] / tau))), rel=1e-9, abs=1e-15)


@settings(max_examples=60, deadline=None)
@given(size=sizes, offset=st.floats(-5e-3, 5e-3), settle_at=st.integers(20, 400))
def test_final_error_is_the_offset_and_settling_is_the_last_exit(size, offset, settle_at):
    """A ramp to b + offset, then held with a ±1 µrad dither: final error = |offset|; settling =
    the ramp's end if the offset is inside the band, ∞ otherwise; overshoot = the offset's share
    past the target."""
    n = 750
    t = np.arange(n) * TS
    b = 0.2 + size
    q = np.empty(n)
    q[:settle_at] = 0.2 + (size + offset) * np.arange(settle_at) / settle_at
    q[settle_at:] = b + offset + 1e-6 * (-1.0) ** np.arange(n - settle_at)
    r = R.step(t, q, b, size)
    assert r["final_err_rad"] == pytest.approx(abs(offset), abs=1.1e-6)
    band = max(R.SETTLE_FRAC * abs(size), R.SETTLE_MIN_RAD)
    if abs(offset) + 1e-6 > band:
        assert r["settling_s"] == math.inf
    elif abs(offset) + 1e-6 < band:
        assert r["settling_s"] <= t[settle_at] + TS
    past = math.copysign(1.0, size) * offset + 1e-6
    assert r["overshoot_pct"] == pytest.approx(max(0.0, past) / abs(size) * 100, abs=1e-6)


@settings(max_examples=60, deadline=None)
@given(size=sizes, over=st.integers(1, 200), sat=st.integers(0, 200), level=st.floats(0.0, 1.0))
def test_windup_counts_saturated_push_past_the_target(size, over, sat, level):
    """The joint sits past the target for ``over`` ticks; the output is saturated towards
    the step for ``sat`` of them (the rest at ``level`` < the saturation level, or pushing
    back): windup = min(sat, over) ticks.  Effort RMS and saturation share follow."""
    n = 400
    t = np.arange(n) * TS
    sg = math.copysign(1.0, size)
    b = size
    q = np.full(n, b - sg * 0.01)
    q[100:100 + over] = b + sg * 0.005
    duty = np.full(n, -sg * level * 0.98)
    duty[100:100 + sat] = sg * 1.0
    r = R.step(t, q, b, size, duty)
    assert r["windup_s"] == pytest.approx(min(sat, over) * TS)
    assert r["saturation_pct"] == pytest.approx(100.0 * sat / n)
    assert r["effort_rms"] == pytest.approx(math.sqrt(np.mean(duty ** 2)))


def test_square_metrics_per_joint_from_a_synthetic_log():
    """A two-joint square wave with first-order responses (τ = 20 ms for J1, 40 ms for J2):
    the per-joint figures of beearm.rig.metrics are the response's, per joint."""
    n_hold = 750
    steps, q_rows, duty_rows = [], [], []
    q = np.zeros(2)
    tick = 0
    for j, tau in ((0, 0.02), (1, 0.04)):
        for level in (0.15, -0.15, 0.0):
            start = q[j]
            steps.append({"joint": j, "tick": tick, "target": level, "size": level - start})
            tt = np.arange(n_hold) * TS
            seg = np.tile(q, (n_hold, 1))
            seg[:, j] = level + (start - level) * np.exp(-tt / tau)
            u = np.zeros((n_hold, 6))
            u[:, j] = np.sign(level - start) * np.exp(-tt / tau)
            q_rows.append(np.pad(seg, ((0, 0), (0, 4))))
            duty_rows.append(u)
            q[j] = level
            tick += n_hold
    Q = np.concatenate(q_rows)
    n = len(Q)
    log = {"tick": np.arange(n), "time_s": np.arange(n) * TS, "q": Q, "q_target": Q, "duty_applied": np.concatenate(duty_rows),
           "current": np.zeros((n, 6)), "state": np.ones(n)}
    m = metrics.square_metrics(log, {"steps": steps, "motion_tick": 0})
    for j, tau in ((0, 0.02), (1, 0.04)):
        pj = m["per_joint"][str(j)]
        assert pj["rise_s"] == pytest.approx(tau * math.log(9), abs=1.01 * TS)
        assert pj["overshoot_pct"] == 0.0 and pj["windup_s"] == 0.0
        assert pj["saturation_pct"] == pytest.approx(100 * 3 / (3 * n_hold))  # duty 1 at each step's tick
    assert m["rise_s"] == pytest.approx(0.04 * math.log(9), abs=1.01 * TS)
