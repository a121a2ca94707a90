"""The tuner runs what the board runs: for the same table image and the same case, the
tuning episode (beearm.sim.episode on sim/cplant/episode.c: bk_table_parse's table,
bk_ctrl_step, armio over the SIL bank — fw-host's own objects) gives, tick for tick,
the duties fw-host commanded and the plant applied in a SIL run (beearm.rig.hil: build/fw-host
against the MuJoCo plant), bit for bit, == not approx.

The SIL run arms at E.ARM_TICK and moves the joints with the firmware's own trajectory
planner; the episode gets the set-points the firmware logged (Q16.16, exact in the log)
and arms at the same tick.  Compared per tick and joint: the Q1.15 duty the plant applied
(plant log), the firmware's commanded duty (telemetry, Q16.16 → Q1.15 as the runtime packs
it) and the angle the firmware read (telemetry, Q16.16).  A one-LSB change of one
set-point must show in the commanded duties, a 1 mrad one in the applied duties (the
comparison can fail)."""

from __future__ import annotations

import numpy as np
import pytest

from beearm import tables
from beearm.native.ctrl import NativeCtrl
from beearm.rig import experiments as E
from beearm.rig import hil
from beearm.rig.hil import Command, RunSpec
from beearm.sim import episode
from beearm.tuning import problem as tuning
from conftest import fw_build

TICKS = 450
Q0 = np.array(tuning.CIRCLE_Q0)  # a training pose (not HOME_Q): the tuner's own start


@pytest.fixture(scope="module")
def fw_exe():
    return fw_build("host", "fw-host") / "fw-host"


def _sil(kind: str, image: bytes, fw_exe, tmp_path):
    goal = Q0 + np.array([0.15, -0.1, 0.12, 0.2, -0.15, 0.25])
    spec = RunSpec("tuner-vs-sil", kind, tuple(Q0), TICKS,
                   [Command(E.ARM_TICK, "arm"), Command(40, "target_joint", (tuple(goal),)),
                    Command(300, "target_joint", (tuple(Q0),))], table_image=image)
    r = hil.run(spec, controller=fw_exe, workdir=tmp_path)
    assert r.meta["table_ok"] and r.meta["telemetry_missing"] == 0 and not r.meta["faults"]
    return r.log


def _episode(image: bytes, target: np.ndarray, arm_at: int) -> episode.Record:
    plant = tuning._plant()
    plant.reset(Q0)
    plant.data.qfrc_applied[:] = 0.0
    return episode.record(plant, NativeCtrl.from_image(image), target, arm_at=arm_at)


def _telemetry_q15(duty_q16: np.ndarray) -> np.ndarray:
    """The runtime's telemetry packing: clamp(round_half_up(u·32767 / 2^16), ±32767)."""
    v = duty_q16.astype(np.int64) * 32767
    return np.clip((v >> 16) + ((v >> 15) & 1), -32767, 32767)


@pytest.mark.parametrize("kind", tuning.KINDS)
def test_tuning_episode_duties_equal_fw_host_sil_log(kind, fw_exe, tmp_path):
    image = tables.encode(tables.from_params(tables.load_params(tables.TUNED_FILES[kind])))
    log = _sil(kind, image, fw_exe, tmp_path)
    armed = np.flatnonzero(log["state"] == 1)
    arm_at = int(armed[0])
    assert arm_at <= E.ARM_TICK + 1 and np.all(log["state"][arm_at:] == 1)
    target = log["q_target"]  # rad = Q16.16 / 2^16: exact
    assert np.all(np.isfinite(target)) and np.ptp(target[:, 1]) > 0.09  # the move happened
    rec = _episode(image, target, arm_at)

    applied = np.rint(log["duty_applied"] * 32768).astype(np.int64)
    assert np.array_equal(rec.raw.astype(np.int64), applied)
    assert np.array_equal(_telemetry_q15(rec.duty), np.rint(log["duty"] * 32768).astype(np.int64))
    assert np.array_equal(rec.measured.astype(np.int64), np.rint(log["q_measured"] * 65536).astype(np.int64))
    # the run exercised the path: driven, not saturated throughout, not idle
    assert np.count_nonzero(applied[arm_at:]) > 0.9 * applied[arm_at:].size
    assert np.abs(applied).max() > 1000 and len(np.unique(applied[:, 1])) > 100

    # the comparison can fail: one set-point one LSB (15 µrad) off at one tick changes the
    # controller's command from that tick on; 1 mrad changes what the PWM drives
    for bump, field in ((1.0 / 65536, "duty"), (1e-3, "raw")):
        bumped = target.copy()
        bumped[100, 1] += bump
        a, b = getattr(_episode(image, bumped, arm_at), field), getattr(rec, field)
        assert np.array_equal(a[:100], b[:100]) and not np.array_equal(a, b), (bump, field)


@pytest.mark.parametrize("kind,d_source", [("fopid", "velocity"), ("pid", "error")])
def test_tuning_episode_with_feedforward_equals_fw_host(kind, d_source, fw_exe, tmp_path):
    """The same with a non-zero feedforward (the datasheet set and the MuJoCo links' θ_g,
    beearm.sim.inertial) and another derivative source: the episode's bk_ff_step of the
    logged set-point (at rest between the steps: q̇ = q̈ = 0) and fw-host's agree bit for bit."""
    from beearm.sim import inertial

    p = tables.load_params(tables.TUNED_FILES[kind])
    for d in [p["defaults"], *p.get("joint", [])]:
        d.pop("d_on_measurement", None)
    p["defaults"]["d_source"] = d_source
    p["feedforward"] = inertial.feedforward_section()
    t = tables.from_params(p)
    assert t.has_ff
    image = tables.encode(t)
    log = _sil(kind, image, fw_exe, tmp_path)
    arm_at = int(np.flatnonzero(log["state"] == 1)[0])
    rec = _episode(image, log["q_target"], arm_at)
    applied = np.rint(log["duty_applied"] * 32768).astype(np.int64)
    assert np.array_equal(rec.raw.astype(np.int64), applied)
    assert np.array_equal(_telemetry_q15(rec.duty), np.rint(log["duty"] * 32768).astype(np.int64))
    assert np.array_equal(rec.measured.astype(np.int64), np.rint(log["q_measured"] * 65536).astype(np.int64))
    # the feedforward is in those duties: without it the episode's commands differ
    plain = tables.encode(tables.from_params({k: v for k, v in p.items() if k != "feedforward"}))
    assert not np.array_equal(_episode(plain, log["q_target"], arm_at).duty, rec.duty)


def test_tuning_episode_with_feedforward_on_a_joint_move_equals_fw_host(fw_exe, tmp_path):
    """With motion: a `traj_joint_move` runs the firmware's own planner, so q̇_ref, q̈_ref
    are non-zero and enter the feedforward (back-EMF, Coulomb, inertia) and d_source
    VELOCITY.  The episode gets the same profile from the same C planner (beearm.native.
    trajectory, bit-identical), quantised as the runtime does (round half away), and must
    give fw-host's duties bit for bit."""
    from beearm.arm.trajectory import SYNC_PHASE
    from beearm.native.trajectory import CJointPlan
    from beearm.sim import armconfig, inertial

    kind = "fopid"
    p = tables.load_params(tables.TUNED_FILES[kind])
    for d in [p["defaults"], *p.get("joint", [])]:
        d.pop("d_on_measurement", None)
    p["defaults"]["d_source"] = "velocity"
    p["feedforward"] = inertial.feedforward_section()
    image = tables.encode(tables.from_params(p))
    goal = Q0 + np.array([0.2, -0.15, 0.2, 0.3, -0.2, 0.3])
    move_at, ticks = 40, 700
    spec = RunSpec("ff-move", kind, tuple(Q0), ticks,
                   [Command(E.ARM_TICK, "arm"), Command(move_at, "traj_joint_move", (tuple(goal),))],
                   table_image=image)
    log = hil.run(spec, controller=fw_exe, workdir=tmp_path).log
    arm_at = int(np.flatnonzero(log["state"] == 1)[0])
    tgt = log["q_target"]
    moving = move_at + np.flatnonzero(np.any(tgt[move_at:] != tgt[move_at - 1], axis=1))
    assert moving.size > 100 and np.array_equal(tgt[-1], np.round(goal * 65536) / 65536)  # arrived
    lim = armconfig.derive()
    q16 = lambda x: np.sign(x) * np.floor(np.abs(x) * 65536 + 0.5) / 65536  # noqa: E731  lround
    q0 = tgt[moving[0] - 1]
    goal_q16 = np.array([round(x * 65536) for x in goal]) / 65536  # the link's quantisation
    plan = CJointPlan(q0, goal_q16, lim["vmax"], lim["amax"], 1e-3, SYNC_PHASE)
    best = None
    for start in range(moving[0] - 3, moving[0] + 1):  # the tick the move began (t = 0 there)
        k = np.arange(start, ticks)
        q, qd, qdd = plan.eval((k - start) * 1e-3)
        if np.array_equal(q16(q), tgt[start:]):
            best = (start, qd, qdd)
    assert best is not None, "the firmware's move not reproduced"
    start, qd, qdd = best
    vel, acc = np.zeros_like(tgt), np.zeros_like(tgt)
    vel[start:], acc[start:] = q16(qd), q16(qdd)
    assert np.abs(vel).max() > 0.5 and np.abs(acc).max() > 1.0
    plant = tuning._plant()
    plant.reset(Q0)
    plant.data.qfrc_applied[:] = 0.0
    rec = episode.record(plant, NativeCtrl.from_image(image), tgt, arm_at=arm_at, target_vel=vel, target_acc=acc)
    applied = np.rint(log["duty_applied"] * 32768).astype(np.int64)
    assert np.array_equal(_telemetry_q15(rec.duty), np.rint(log["duty"] * 32768).astype(np.int64))
    assert np.array_equal(rec.raw.astype(np.int64), applied)
    # the profile's velocity is in those duties (the comparison can fail)
    plant.reset(Q0)
    rec0 = episode.record(plant, NativeCtrl.from_image(image), tgt, arm_at=arm_at)
    assert not np.array_equal(rec0.duty, rec.duty)
