"""The C tuning episode (beearm.sim.episode, sim/cplant/episode.c) against the Python
reference (beearm.tuning._episode): bit-identical squared-error sums, == not approx."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beearm import tuning
from beearm.ctrl_native import NativeCtrl
from beearm.sim import episode


def _agent(kind: str, u) -> np.ndarray:
    lo, hi = tuning.bounds(kind)
    return np.clip(lo + np.asarray(u[: lo.size]) * (hi - lo), lo, hi)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kind=st.sampled_from(tuning.KINDS), u=st.lists(st.floats(0, 1), min_size=15, max_size=15))
def test_c_episode_is_bit_identical_to_the_python_reference(kind, u):
    ctrl = NativeCtrl(tuning.decode(kind, _agent(kind, u)))
    for case in tuning.training_set():
        ref = tuning._episode(ctrl, case)
        fast = tuning._episode_c(ctrl, case)
        assert fast == ref, case.name  # exact: same operations in the same order


@pytest.mark.parametrize("kind", tuning.KINDS)
def test_mse_engines_agree_on_a_random_agent(kind):
    x = _agent(kind, np.random.default_rng(7 + len(kind)).random(15))
    assert tuning.mse(kind, x) == tuning.mse(kind, x, engine="python")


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
