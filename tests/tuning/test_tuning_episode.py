"""The C tuning episode (beearm.sim.episode, sim/cplant/episode.c) against the Python
reference (beearm.tuning.problem._episode): bit-identical squared-error and ITAE sums, == not
approx, and the criteria built on them equal whichever engine runs the episode."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beearm.native.ctrl import NativeCtrl
from beearm.sim import episode
from beearm.tuning import problem as tuning


def _agent(kind: str, u, structure: str = "paper") -> np.ndarray:
    lo, hi = tuning.bounds(kind, structure=structure)
    return np.clip(lo + np.asarray(u[: lo.size]) * (hi - lo), lo, hi)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kind=st.sampled_from(tuning.KINDS), u=st.lists(st.floats(0, 1), min_size=15, max_size=15))
def test_c_episode_is_bit_identical_to_the_python_reference(kind, u):
    ctrl = NativeCtrl(tuning.decode(kind, _agent(kind, u)))
    for case in tuning.training_set():
        ref = tuning._episode(ctrl, case)
        fast = tuning._episode_c(ctrl, case)
        # exact: same operations in the same order, for (Σe², Σ t_k·Σ|e|, ticks)
        assert fast == ref, case.name
        assert ref[1] > 0 and ref[2] == case.ticks


@pytest.mark.parametrize("criterion", ["mse", "itae"])  # engineer: tests/tuning/test_tuning_criteria.py
@pytest.mark.parametrize("kind", tuning.KINDS)
def test_criterion_engines_agree_on_a_random_agent(kind, criterion):
    x = _agent(kind, np.random.default_rng(7 + len(kind)).random(15))
    v = tuning.objective(kind, x, criterion)
    assert v == tuning.objective(kind, x, criterion, engine="python")
    assert v == (tuning.mse if criterion == "mse" else tuning.itae)(kind, x)
    assert 0 < v < 1


def test_itae_is_time_weighted_and_normalised():
    """A target 1000 rad away (the arm moves a few rad at most, so |e| = 1000 ± 4 rad on
    every joint at every tick): Σ t_k·Σ|e| is 6·1000·Σ t_k within the arm's reach, i.e.
    normalised by W = 6·Σ t_k it reads 1000 rad — the time weights are t_k = (k + 1)·Ts."""
    ctrl = NativeCtrl(tuning.decode("pid", _agent("pid", np.full(15, 0.5))))
    n = 120
    case = tuning.Case("far", np.zeros(6), np.full((n, 6), 1000.0))
    w = 6.0 * sum((k + 1) * tuning.TS for k in range(n))
    for run in (tuning._episode, tuning._episode_c):
        se, ita, m = run(ctrl, case)
        assert m == n
        assert ita / w == pytest.approx(1000.0, abs=4.0)
        assert se / (6 * n) == pytest.approx(1e6, rel=1e-2)


def test_itae_weighs_late_errors_more_than_mse_does():
    """The same error early or late: the same squared sum to within the plant's response,
    but the ITAE sum of the late one is larger by the ratio of the times (≈ 3×: the
    error block sits at 100-200 vs 300-400 ticks on a 400-tick case)."""
    ctrl = NativeCtrl(tuning.decode("pid", _agent("pid", np.full(15, 0.5))))
    n = 400
    early, late = np.zeros((n, 6)), np.zeros((n, 6))
    early[100:200] = 500.0
    late[300:400] = 500.0
    a = tuning._episode_c(ctrl, tuning.Case("early", np.zeros(6), early))
    b = tuning._episode_c(ctrl, tuning.Case("late", np.zeros(6), late))
    assert b[0] == pytest.approx(a[0], rel=0.02)
    assert b[1] / a[1] == pytest.approx(350.5 / 150.5, rel=0.02)


def test_c_episode_follows_a_torque_and_a_random_target():
    """Beyond the training set: an arbitrary target stream and torque pulses, from a
    non-zero start pose (a wrong index or a dropped torque would change the sum)."""
    rng = np.random.default_rng(3)
    ctrl = NativeCtrl(tuning.decode("pid", _agent("pid", rng.random(15))))
    n = 150
    q0 = rng.uniform(-0.3, 0.3, 6)
    case = tuning.Case("random", q0, q0 + np.cumsum(rng.normal(0, 0.01, (n, 6)), axis=0),
                       rng.normal(0, 0.5, (n, 6)))
    a, b = tuning._episode(ctrl, case), tuning._episode_c(ctrl, case)
    assert a == b
    no_torque = tuning.Case("random", q0, case.target)
    assert tuning._episode_c(ctrl, no_torque) != b


def test_bad_arrays_refused():
    plant = tuning._plant()
    plant.reset()
    ctrl = NativeCtrl(tuning.decode("pid", _agent("pid", np.full(15, 0.5))))
    with pytest.raises(ValueError):
        episode.run(plant, ctrl, np.zeros((10, 5)))
    with pytest.raises(ValueError):
        episode.run(plant, ctrl, np.full((10, 6), np.nan))
    with pytest.raises(ValueError):
        episode.run(plant, ctrl, np.zeros((10, 6)), torque=np.zeros((9, 6)))
    with pytest.raises(ValueError):
        episode.sums(plant, ctrl, np.zeros((10, 6)), torque=np.full((10, 6), np.inf))


@pytest.mark.parametrize("kind", tuning.KINDS)
def test_tuner_controller_is_the_parsed_image(kind):
    """The tuner's controller is what bk_table_parse makes of the encoded image; it runs
    the same ticks as the table bk_ctrl_table_build makes from the decoded blocks, and a
    refused image is the parser's refusal (its reason), not a Python check."""
    from beearm import tables
    from beearm.control import ctrl

    t = tables.from_params(tuning.params(kind, _agent(kind, np.full(15, 0.4))))
    img = tables.encode(t)
    a, b = NativeCtrl.from_image(img), NativeCtrl(ctrl.config_from_table(t))
    r = np.random.default_rng(5)
    tgt = r.integers(-(1 << 16), 1 << 16, size=(300, 6))
    meas = tgt + r.integers(-(1 << 12), 1 << 12, size=(300, 6))
    assert np.array_equal(a.run(tgt, meas), b.run(tgt, meas))
    bad = bytearray(img)
    bad[-1] ^= 1
    with pytest.raises(tables.TableError) as e:
        NativeCtrl.from_image(bytes(bad))
    assert e.value.reason == "BAD_CRC"


def test_no_firmware_struct_is_mirrored_in_python():
    """Every ctypes binding (beearm.native.*, the episode, the test drivers) holds firmware
    structs as opaque bytes only: no ctypes.Structure copies a C layout by hand."""
    import ctypes
    import importlib
    import inspect
    import pkgutil

    import beearm.native
    import tables_c

    mods = [importlib.import_module(m.name) for m in pkgutil.iter_modules(beearm.native.__path__, "beearm.native.")]
    assert len(mods) >= 4, mods
    for mod in (beearm.native, *mods, tables_c, episode):
        mirrors = [n for n, o in vars(mod).items() if inspect.isclass(o) and issubclass(o, (ctypes.Structure, ctypes.Union))]
        assert not mirrors, (mod.__name__, mirrors)


@pytest.mark.parametrize("name", ["lstep", "robust-a"])
def test_c_episode_is_bit_identical_on_the_engineers_cases(name):
    """The engineer's added cases (issue #13): a longer raw-step case and a circle on a plant
    with payload and friction changed — the C episode equals the Python reference there too."""
    case = next(c for c in tuning.engineer_set() if c.name == name)
    ctrl = NativeCtrl(tuning.decode("fopid", _agent("fopid", np.full(tuning.bounds("fopid", structure="feedforward")[0].size, 0.6), "feedforward"), structure="feedforward"))
    assert tuning._episode_c(ctrl, case) == tuning._episode(ctrl, case)
