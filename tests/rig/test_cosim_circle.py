"""Acceptance of the co-simulation (docs/cosim.md): a co-simulated circle (one 1 s turn,
r = 40 mm, the committed tuned FOPID table host/beearm/data/tuned_fopid.toml) against the SIL
run of the same spec.  ~1 min of wall time (more on a loaded machine), so opt-in: ``BEEARM_COSIM_CIRCLE=1`` (the
figures are also what ``make bench BENCH=cosim`` publishes)."""

from __future__ import annotations

import os

import pytest

from beearm.rig import cosim_compare

# Cartesian RMS may differ from SIL by this much (docs/cosim.md: PWM double buffering
# delays each new duty by up to one PWM period plus the bus time; counts then differ
# by a few, i.e. tens of µm at the tool).
RMS_TOL_MM = 0.05


@pytest.mark.slow
@pytest.mark.skipif(os.environ.get("BEEARM_COSIM_CIRCLE") != "1", reason="opt-in: BEEARM_COSIM_CIRCLE=1 (~50 s)")
def test_cosim_circle_within_tolerance_of_sil(tmp_path):
    r = cosim_compare.circle_vs_sil(tmp_path)
    assert r["table_ok"]
    assert not r["faults"] and not r["faults_sil"]
    assert r["stats"]["voltage_mismatch"] == 0
    assert abs(r["cart_rms_diff_mm"]) <= RMS_TOL_MM, r
    # identical inputs give identical duties; where a joint's counts have agreed for the
    # last 10 ticks (the derivative/fractional memory of the control law), its duty is
    # within one PWM count of SIL's
    assert r["duty_history_same_max_counts"] == 0.0, r
    assert r["duty_agree10_pairs"] > 1000 and r["duty_agree10_max_counts"] <= 1.0, r
