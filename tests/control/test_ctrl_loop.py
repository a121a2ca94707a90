"""Six-joint control tick, C (bk_ctrl_step via ctypes) against the Python reference, in
closed loop with a simple plant: identical duty sequences, tick for tick.

Plant (per joint, deterministic float64, semi-implicit Euler at Ts): a geared DC motor
reduced to θ'' = b·u − a·θ' − g·sin θ (b rad/s² per full duty, a 1/s viscous, g a gravity
term), measured through a 2^14-count/rev encoder and handed to both controllers as the
same Q16.16 integers.  Trajectories mix steps (saturation, anti-windup) and sinusoids
(fuzzy scheduling across many cells).
"""

from __future__ import annotations

import numpy as np
import pytest

from beearm import fixedpoint as fx
from beearm.control import ctrl, fopid, fuzzy
from beearm.native import ctrl as ctrl_native

TS = 1e-3
TS_NS = 1_000_000


def example_fuzzy(kp: float, ki: float, kd: float, seed: int) -> fuzzy.Fuzzy:
    """Seven uniform sets per input; gains grow with |e| and shrink with |ė| (a classic
    fuzzy-PID surface), perturbed per joint."""
    r = np.random.default_rng(seed)
    one = fuzzy.ONE
    c = [round((i - 3) * one / 3) for i in range(7)]
    w = [round(one / 3)] * 7
    rules = {}
    for ie in range(7):
        for ide in range(7):
            if r.random() < 0.15:
                continue  # sparse rule base: some cells empty
            a, b = abs(ie - 3) / 3, abs(ide - 3) / 3
            f = r.uniform(0.8, 1.2)
            rules[(ie, ide)] = (fx.to_q16(kp * f * (0.6 + 0.8 * a)), fx.to_q16(ki * f * (1.2 - 0.6 * a)),
                                fx.to_q16(kd * f * (0.5 + 1.0 * b)))
    fz = fuzzy.Fuzzy(scale_e=fx.to_q16(1 / 0.5), scale_de=fx.to_q16(1 / 5.0), c_e=c, w_e=w,
                     c_de=list(c), w_de=list(w), rules=rules,
                     fallback=(fx.to_q16(kp), fx.to_q16(ki), fx.to_q16(kd)))
    return fuzzy.validate(fz)


def config(kind: int) -> ctrl.CtrlConfig:
    joints, fz = [], []
    for j in range(6):
        kp, ki, kd = 4.0 + j, 2.0 + 0.5 * j, 0.08
        if kind == ctrl.KIND_FOPID:
            lam, mu = 0.6 + 0.12 * j, 0.5 + 0.15 * j
            joints.append(fopid.design(lam, mu, TS, kp, ki, kd, tf=0.004, d_on_measurement=j % 2 == 0))
        else:
            joints.append(fopid.pid(TS, kp, ki, kd, tf=0.004, d_on_measurement=j % 2 == 0))
        fz.append(example_fuzzy(kp, ki, kd, seed=j))
    return ctrl.CtrlConfig(kind, TS_NS, joints, fz if kind in ctrl.SCHEDULED else None)


def targets(n: int) -> np.ndarray:
    t = np.arange(n) * TS
    out = np.empty((n, 6))
    for j in range(6):
        step = 0.8 * np.sign(np.sin(2 * np.pi * t / (1.5 + 0.3 * j)))    # large steps
        out[:, j] = step + 0.3 * np.sin(2 * np.pi * (0.7 + 0.2 * j) * t)
    return np.floor(out * fx.ONE_SIG + 0.5).astype(np.int64)


class Plant:
    B = np.array([150.0, 120.0, 140.0, 300.0, 350.0, 400.0])
    A = np.array([4.0, 5.0, 4.0, 8.0, 8.0, 10.0])
    G = np.array([0.0, 20.0, 15.0, 2.0, 2.0, 0.0])
    RES = 2 * np.pi / (1 << 14)

    def __init__(self):
        self.th = np.zeros(6)
        self.om = np.zeros(6)

    def measured(self) -> np.ndarray:
        counts = np.floor(self.th / self.RES)
        return np.floor(counts * self.RES * fx.ONE_SIG + 0.5).astype(np.int64)

    def step(self, duty: np.ndarray) -> None:
        u = duty / fx.ONE_SIG
        self.om += TS * (self.B * u - self.A * self.om - self.G * np.sin(self.th))
        self.th += TS * self.om


def closed_loop(kind: int, n: int):
    """C controller in the loop; the Python reference replays the same measurements.
    Identical inputs and identical outputs at every tick = identical closed loops."""
    cfg = config(kind)
    nat, plant = ctrl_native.NativeCtrl(cfg), Plant()
    tgt = targets(n)
    meas = np.empty((n, 6), np.int64)
    duties = np.empty((n, 6), np.int64)
    for k in range(n):
        meas[k] = plant.measured()
        duties[k] = nat.step(tgt[k], meas[k])
        plant.step(duties[k])
    ref = ctrl.Ctrl(cfg)
    d_py = ref.run(tgt[: n // 2], meas[: n // 2])                   # batch form ...
    d_py = np.vstack([d_py] + [ref.step(tgt[k], meas[k])[None, :] for k in range(n // 2, n // 2 + 50)])
    d_py = np.vstack([d_py, ref.run(tgt[n // 2 + 50:], meas[n // 2 + 50:])])  # ... and per tick
    bad = np.argwhere(d_py != duties)
    assert bad.size == 0, f"{len(bad)} mismatches, first at (tick, joint) = {tuple(bad[0])}"
    return duties, (tgt - meas) / fx.ONE_SIG, ref


@pytest.mark.parametrize("kind,n", [(ctrl.KIND_FOPID, 10_000), (ctrl.KIND_FUZZY_PID, 2_000),
                                    (ctrl.KIND_PID, 2_000)])
def test_closed_loop_bit_exact(kind, n):
    duties, errs, ref = closed_loop(kind, n)
    # the run did what it is meant to exercise: saturation both ways, then tracking
    assert (duties == fx.DUTY_FULL).any() and (duties == -fx.DUTY_FULL).any()
    # it controls: RMS error well below the RMS of the target itself (u = 0 would give it);
    # steps of 1.6 rad against saturating drives keep it far from 0 (tracking: next test)
    tgt_rms = np.sqrt(np.mean((targets(n) / fx.ONE_SIG) ** 2, axis=0))
    assert (np.sqrt(np.mean(errs ** 2, axis=0)) < 0.8 * tgt_rms).all()
    if kind in ctrl.SCHEDULED:
        assert len({tuple(g) for g in ref.gains}) > 1


def test_closed_loop_tracks():
    """The FOPID loop settles: after 3 s on a constant target (steps up to 0.6 rad, gravity
    on joints 1-2) every error is below 0.02 rad and still shrinking (the integrator acts)."""
    cfg = config(ctrl.KIND_FOPID)
    nat, plant = ctrl_native.NativeCtrl(cfg), Plant()
    tgt = np.tile(np.floor(np.array([0.5, -0.4, 0.3, 0.6, -0.2, 0.1]) * fx.ONE_SIG).astype(np.int64), (3000, 1))
    err = []
    for k in range(3000):
        meas = plant.measured()
        plant.step(nat.step(tgt[k], meas))
        if k in (1500, 2999):
            err.append(np.abs(tgt[k] - meas) / fx.ONE_SIG)
    assert err[1].max() < 0.02, err[1]
    assert (err[1][:2] < err[0][:2]).all(), err


def test_config_rejects_bad_setups():
    cfg = config(ctrl.KIND_PID)
    with pytest.raises(ValueError):
        ctrl.CtrlConfig(ctrl.KIND_PID, TS_NS, cfg.joints[:5])
    with pytest.raises(ValueError):
        ctrl.CtrlConfig(7, TS_NS, cfg.joints)
    with pytest.raises(ValueError):
        ctrl.CtrlConfig(ctrl.KIND_FUZZY_PID, TS_NS, cfg.joints)          # no schedulers
    frac = config(ctrl.KIND_FOPID).joints
    with pytest.raises(ValueError, match="integer orders"):
        ctrl.CtrlConfig(ctrl.KIND_PID, TS_NS, frac)


@pytest.mark.parametrize("kind_name", ["pid", "fuzzy_pid", "fopid"])
def test_default_tables_c_equals_python(kind_name):
    """The committed default tables (beearm.tables images, as flashed) run identically in
    C and in the reference: 1500 ticks of random small errors plus full-range spikes."""
    from beearm import tables

    cfg = ctrl.config_from_table(tables.parse(tables.default_image(kind_name)))
    r = np.random.default_rng(11)
    n = 1500
    tgt = r.integers(-(1 << 17), 1 << 17, size=(n, 6))
    meas = tgt + r.integers(-(1 << 12), 1 << 12, size=(n, 6))
    spikes = r.random((n, 6)) < 0.01
    meas[spikes] = r.choice([fx.INT32_MIN, fx.INT32_MAX, 0], size=spikes.sum())
    d_c = ctrl_native.NativeCtrl(cfg).run(tgt, meas)
    d_py = ctrl.Ctrl(cfg).run(tgt, meas)
    assert np.array_equal(d_c, d_py)
