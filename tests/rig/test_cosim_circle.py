"""Acceptance of the co-simulation (docs/cosim.md): a co-simulated circle (one 1 s turn,
r = 40 mm, the committed tuned FOPID table host/beearm/data/tuned_fopid.toml) against the SIL
run of the same spec.  ~1 min of wall time (more on a loaded machine), so opt-in: ``BEEARM_COSIM_CIRCLE=1`` (the
figures are also what ``make bench BENCH=cosim`` publishes)."""

from __future__ import annotations

import copy
import os

import pytest

from beearm import tables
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
    # identical inputs give identical duties
    assert r["duty_history_same_max_counts"] == 0.0, r
    # where a joint's counts have agreed for the last 10 ticks its duty is near SIL's; not
    # always within one PWM count with this table: its integral gains reach 287 (J3) and an
    # integrator keeps Ki·Σδ·Ts of every earlier count difference δ, its Kd 3.0 (J2) with
    # the fractional derivative's and the D filter's memory likewise — measured 96.4 %
    # within one count, at most 13.1 counts (2026-12-24, docs/cosim.md)
    assert r["duty_agree10_pairs"] > 1000 and r["duty_agree10_within1_pct"] >= 90.0, r


@pytest.mark.slow
@pytest.mark.skipif(os.environ.get("BEEARM_COSIM_CIRCLE") != "1", reason="opt-in: BEEARM_COSIM_CIRCLE=1 (~50 s)")
def test_cosim_circle_short_memory_table_agrees_within_one_count(tmp_path):
    """The same table with every integral gain capped at 2 and every derivative gain at 0.5
    (so the control law's memory of a count difference — the integrator's, the fractional
    derivative's and the D filter's — fades within the 10-tick window): every duty whose
    joint's counts agreed for the last 10 ticks is within one PWM count of SIL's (measured
    2026-12-24: 100 %, ≤ 0.46 counts; with Ki capped alone 99.98 %, ≤ 1.14, Kd reaching 3.0)."""
    p = copy.deepcopy(tables.load_params(tables.TUNED_FILES["fopid"]))
    for j in p["joint"]:
        j["ki"] = min(j["ki"], 2.0)
        j["kd"] = min(j["kd"], 0.5)
    r = cosim_compare.circle_vs_sil(tmp_path, table_image=tables.encode(tables.from_params(p)))
    assert r["table_ok"] and not r["faults"] and not r["faults_sil"]
    assert abs(r["cart_rms_diff_mm"]) <= RMS_TOL_MM, r
    assert r["duty_history_same_max_counts"] == 0.0, r
    assert r["duty_agree10_pairs"] > 1000 and r["duty_agree10_max_counts"] <= 1.0, r
