"""Encoders as the FPGA sees them: floor-quantised x4 counts, 32-bit wrap, and the seeded
imperfections (noise, missed counts, latency)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beearm.arm.dh import N_JOINTS
from beearm.sim import params as plant_params
from beearm.sim.sensors import EncoderConfig, Encoders, wrap_int32

CPR = np.array([plant_params.load().counts_per_rad(i) for i in range(N_JOINTS)])


def test_counts_per_rad_is_4_cpr_gear():
    p = plant_params.load()
    for i in range(N_JOINTS):
        want = 4 * p.motor(i).encoder_cpr * p.joints[i].gear / (2 * math.pi)
        assert p.counts_per_rad(i) == want
        assert p.counts_per_joint_rev(i) == pytest.approx(2 * math.pi * want, rel=1e-15)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-3.2, 3.2, allow_nan=False), min_size=N_JOINTS, max_size=N_JOINTS))
def test_ideal_counts_are_the_floor_of_the_edge_position(q):
    enc = Encoders(CPR)
    c = enc.sample(np.array(q)).astype(np.int64)
    x = np.array(q) * CPR
    assert np.all(c <= x) and np.all(x < c + 1)
    # decoding the count gives the angle to within one count
    assert np.all(np.abs(enc.to_angle(c) - q) <= 1 / CPR)
    assert enc.sample(np.array(q)).dtype == np.int32  # the register width


@settings(max_examples=300, deadline=None)
@given(st.integers(-(1 << 62), 1 << 62))
def test_wrap_int32_is_twos_complement(c):
    w = int(wrap_int32(np.array([c]))[0])
    assert -(1 << 31) <= w < (1 << 31)
    assert (w - c) % (1 << 32) == 0


def test_counter_wraps_like_the_register():
    """A joint driven past 2³¹ counts (small counts_per_rad to get there) wraps, and
    differencing the readings in 32 bits recovers the motion."""
    enc = Encoders(np.full(N_JOINTS, 1e8))
    qs = np.linspace(0, 60, 601)  # 6e9 counts: past the int32 range
    prev = enc.reset(np.zeros(N_JOINTS)).astype(np.int64)
    total = np.zeros(N_JOINTS, dtype=np.int64)
    wrapped = False
    for q in qs[1:]:
        c = enc.sample(np.full(N_JOINTS, q)).astype(np.int64)
        wrapped |= bool(np.any(c < prev))
        total += wrap_int32(c - prev)
        prev = c
    assert wrapped
    assert np.all(total == math.floor(60 * 1e8))


def _run(cfg, qs):
    enc = Encoders(CPR, cfg)
    out = [enc.reset(qs[0])]
    out += [enc.sample(q) for q in qs[1:]]
    return np.array(out, dtype=np.int64)


@pytest.fixture(scope="module")
def sweep():
    t = np.arange(2000) * 1e-3
    return np.outer(np.sin(2 * np.pi * 1.3 * t), np.linspace(0.5, 1.5, N_JOINTS))


def test_noise_is_seeded_bounded_and_zero_mean(sweep):
    ideal = _run(EncoderConfig(), sweep)
    cfg = EncoderConfig(noise_counts=3.0, seed=11)
    a, b = _run(cfg, sweep), _run(cfg, sweep)
    assert np.array_equal(a, b)  # deterministic
    assert not np.array_equal(a, _run(EncoderConfig(noise_counts=3.0, seed=12), sweep))
    err = (a - ideal).astype(float)
    assert abs(err.mean()) < 0.2
    assert 2.5 < err.std() < 3.5
    assert np.abs(err).max() < 3.0 * 7  # no accumulation: bounded by a few σ


def test_missed_counts_accumulate_against_motion():
    q = np.outer(np.linspace(0, 1.0, 500), np.ones(N_JOINTS))  # monotone forward
    ideal = _run(EncoderConfig(), q)
    cfg = EncoderConfig(miss_prob=1e-3, seed=5)
    a = _run(cfg, q)
    assert np.array_equal(a, _run(cfg, q))
    lost = ideal[-1] - a[-1]
    edges = ideal[-1] - ideal[0]
    assert np.all(lost >= 0) and np.all(np.diff(ideal - a, axis=0) >= 0)  # never regained
    # binomial(edges, 1e-3): mean edges/1000, within 5 σ
    assert np.all(np.abs(lost - edges * 1e-3) < 5 * np.sqrt(edges * 1e-3) + 1)
    back = _run(cfg, q[::-1])  # reverse motion loses counts the other way
    assert np.all((back[-1] - _run(EncoderConfig(), q[::-1])[-1]) >= 0)


@pytest.mark.parametrize("lat", [1, 3, 17])
def test_latency_delays_by_whole_ticks(sweep, lat):
    ideal = _run(EncoderConfig(), sweep)
    late = _run(EncoderConfig(latency_ticks=lat), sweep)
    assert np.array_equal(late[lat:], ideal[:-lat])
    assert np.all(late[:lat] == ideal[0])  # the reset reading fills the pipeline


@pytest.mark.parametrize(
    "kw", [dict(noise_counts=-1), dict(noise_counts=float("inf")), dict(miss_prob=1.5), dict(latency_ticks=-1)]
)
def test_bad_config_is_refused(kw):
    with pytest.raises(ValueError):
        EncoderConfig(**kw)
