"""The plant step API: exact tick timing, determinism, the H-bridge mapping and the safe
state."""

from __future__ import annotations

import numpy as np
import pytest

from beearm.arm.dh import N_JOINTS
from beearm.sim.plant import Plant, PlantInputError
from beearm.sim.sensors import EncoderConfig

ALL = (1 << N_JOINTS) - 1


@pytest.fixture(scope="module")
def plant():
    return Plant()


def _inputs(seed, n):
    rng = np.random.default_rng(seed)
    duties = rng.uniform(-1.3, 1.3, size=(n, N_JOINTS))  # includes saturating values
    enables = rng.integers(0, ALL + 1, size=n)
    return duties, enables


def _trace(plant, q0, duties, enables):
    out = [plant.reset(q0)]
    out += [plant.step(d, int(e)) for d, e in zip(duties, enables)]
    return out, plant.q, plant.qd


def test_step_advances_exactly_one_tick(plant):
    s = plant.reset()
    assert (s.tick, s.sim_time) == (0, 0.0)
    for k in range(1, 251):
        s = plant.step(np.zeros(N_JOINTS), ALL)
        assert s.tick == k and s.sim_time == k * plant.ts and plant.sim_time_ns == k * 1_000_000
        assert plant.data.time == pytest.approx(k * plant.ts, abs=1e-12)
    assert plant.model.opt.timestep * plant.params.substeps == pytest.approx(plant.ts, rel=1e-15)


def test_same_inputs_same_outputs():
    """Two independent plants (one with seeded encoder noise + misses + latency) driven by
    the same random inputs give bit-identical traces."""
    duties, enables = _inputs(3, 400)
    q0 = np.array([0.3, -0.4, 0.2, 0.5, -0.1, 0.7])
    cfg = EncoderConfig(noise_counts=1.5, miss_prob=1e-3, latency_ticks=2, seed=9)
    runs = [_trace(Plant(encoder=cfg), q0, duties, enables) for _ in range(2)]
    (ta, qa, qda), (tb, qb, qdb) = runs
    assert [s.tick for s in ta] == [s.tick for s in tb]
    assert all(np.array_equal(a.counts, b.counts) for a, b in zip(ta, tb))
    assert np.array_equal(qa, qb) and np.array_equal(qda, qdb)
    # and a reset of the same plant replays it too
    p = Plant(encoder=cfg)
    first = _trace(p, q0, duties, enables)
    again = _trace(p, q0, duties, enables)
    assert all(np.array_equal(a.counts, b.counts) for a, b in zip(first[0], again[0]))
    assert np.array_equal(first[1], again[1])


def test_hbridge_voltage_mapping(plant):
    plant.reset()
    d = np.array([-2.0, -1.0, -0.25, 0.0, 0.6, 5.0])
    plant.step(d, ALL)
    assert np.array_equal(plant.voltages, plant.v_bus * np.clip(d, -1, 1))
    plant.step(d, 0b101010)
    assert np.array_equal(plant.voltages, plant.v_bus * np.clip(d, -1, 1) * [0, 1, 0, 1, 0, 1])
    plant.step(d, np.array([True, False, True, False, False, False]))
    assert np.array_equal(plant.voltages, plant.v_bus * np.clip(d, -1, 1) * [1, 0, 1, 0, 0, 0])


def test_all_enables_off_is_unpowered_and_the_arm_falls_braked(plant):
    """Enables off: 0 V on every motor; under gravity the arm sags, braked by back-EMF,
    far slower than the drives could move it."""
    plant.reset(np.array([0.0, 1.2, 0.0, 0.0, 0.0, 0.0]))
    for _ in range(200):
        plant.step(np.ones(N_JOINTS), 0)
        assert np.all(plant.voltages == 0.0)
    assert np.all(np.abs(plant.qd) < 0.5)


@pytest.mark.parametrize(
    "duties, enables, match",
    [
        (np.full(N_JOINTS, np.nan), ALL, "finite"),
        (np.zeros(N_JOINTS - 1), ALL, "finite numbers"),
        (np.zeros(N_JOINTS), 1 << N_JOINTS, "bitmask"),
        (np.zeros(N_JOINTS), np.array([1, 0, 2, 0, 0, 0]), "0/1"),
        (np.zeros(N_JOINTS), np.ones(3), "shape"),
    ],
)
def test_bad_input_is_refused_and_leaves_the_plant_safe(plant, duties, enables, match):
    plant.reset()
    plant.step(np.ones(N_JOINTS), ALL)
    tick = plant.tick
    with pytest.raises(PlantInputError, match=match):
        plant.step(duties, enables)
    assert plant.tick == tick  # did not advance
    assert np.all(plant.data.ctrl == 0.0)  # and is unpowered


def test_bad_reset_is_refused(plant):
    with pytest.raises(PlantInputError, match="limits"):
        plant.reset(plant.limits[:, 1] + 0.1)
    with pytest.raises(PlantInputError, match="finite"):
        plant.reset([0, 0, np.inf, 0, 0, 0])


def test_counts_track_the_joint_angles(plant):
    plant.reset()
    duties, enables = _inputs(8, 300)
    for d, e in zip(duties, enables):
        s = plant.step(d, int(e))
        assert np.array_equal(s.counts, np.floor(plant.q * plant.counts_per_rad).astype(np.int32))


def test_payload_changes_the_dynamics():
    """Heavier payload → the unpowered arm sags faster (friction knob: covered in the
    model tests, here the effect on motion)."""
    sag = []
    for scale in (0.5, 1.5):
        p = Plant(payload_scale=scale)
        p.reset(np.array([0.0, 1.2, 0.0, 0.0, 0.0, 0.0]))
        for _ in range(150):
            p.step(np.zeros(N_JOINTS), ALL)
        sag.append(abs(p.q[1] - 1.2))
    assert sag[1] > sag[0] > 0


def test_substep_convergence_documented_in_plant_md():
    """implicitfast is first order: over 0.3 s of open-loop piecewise-constant random drive,
    the default 2 substeps stay within 2 mrad of a 16-substep run, and doubling the
    substeps cuts the deviation as first order predicts, (1/2 − 1/16)/(1/4 − 1/16) ≈ 0.43
    (docs/plant.md quotes the measured figures)."""
    rng = np.random.default_rng(1)
    duties = np.repeat(rng.uniform(-0.4, 0.4, size=(15, N_JOINTS)), 20, axis=0)
    q0 = np.array([0.1, 0.4, -0.2, 0.6, 0.3, -0.1])

    def run(sub):
        p = Plant(substeps=sub)
        p.reset(q0)
        out = []
        for d in duties:
            p.step(d, ALL)
            out.append(p.q)
        return np.array(out)

    ref = run(16)
    e2, e4 = (np.abs(run(s) - ref).max() for s in (2, 4))
    assert e2 < 2e-3
    assert 0.3 * e2 < e4 < 0.6 * e2


def test_10khz_tick():
    """DESIGN: ticks up to 10 kHz.  At Ts = 100 µs time stays exact in integer ns and the
    trajectory agrees with the 1 kHz plant driven by the same constant voltages."""
    fast, slow = Plant(ts=1e-4, substeps=1), Plant()
    assert fast.model.opt.timestep == 1e-4 and fast.ts_ns == 100_000
    d = np.array([0.3, -0.2, 0.25, 0.2, -0.3, 0.4])
    fast.reset()
    slow.reset()
    for k in range(1, 201):
        s = fast.step(d, ALL)
        assert s.tick == k and fast.sim_time_ns == k * 100_000
        if k % 10 == 0:
            slow.step(d, ALL)
    assert np.abs(fast.q).max() > 0.05  # it moved
    assert np.abs(fast.q - slow.q).max() < 5e-4  # first-order steps: 0.5 ms vs 0.1 ms (measured 2e-4)


def test_bad_tick_settings_are_refused():
    with pytest.raises(ValueError, match="nanoseconds"):
        Plant(ts=1e-3 + 1e-13)
    with pytest.raises(ValueError):
        Plant(substeps=0)
