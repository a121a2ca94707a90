"""Integral separation (controller-table field ``i_band``, table version 3, issue 13): the
C controller (fw/src/fopid.c via ctypes) equals the Python twin (beearm.control.fopid) bit
for bit with random bands including 0 and errors on the band's edge; i_band = 0 gives
exactly the outputs of the controller before the field existed (a digest recorded from
that code); the six-joint tick built from a table image carries the field."""

from __future__ import annotations

import hashlib

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beearm import fixedpoint as fx
from beearm import tables as T
from beearm.control import ctrl as pyctrl
from beearm.control import fopid
from beearm.native import ctrl as cn

# sha256 of the (40, 3000) int64 duties of _legacy_case(), computed by the controller
# before i_band existed (commit 2b2517c's beearm.control.fopid.run; fw/src/fopid.c equal)
LEGACY_DIGEST = "c62fc04ff9b68720a9792bcada6515924b1cf3ab1495f05967729572a25b0f87"


def _legacy_case(i_band: int = 0):
    r = np.random.default_rng(13)
    ps = []
    for i in range(40):
        integer = i % 4 == 0
        lam = 1.0 if integer else float(r.uniform(0.3, 1.7))
        mu = 1.0 if integer else float(r.uniform(0.3, 1.7))
        ps.append(fopid.design(lam, mu, 1e-3, kp=float(r.uniform(0, 30)), ki=float(r.uniform(0, 40)),
                               kd=float(r.uniform(0, 1)), tf=0.002, d_source=int(r.integers(0, 3)),
                               u_limit=float(r.uniform(0.2, 1.0))))
        ps[-1].i_band = i_band
    t = 3000
    k = np.arange(t)
    target = np.round(np.where((k // 500) % 2 == 0, 0.3, -0.2)[None, :] * r.uniform(0.1, 2, (40, 1))
                      * 65536).astype(np.int64)
    measured = np.round(np.cumsum(r.normal(0, 0.002, (40, t)), axis=1) * 65536).astype(np.int64)
    gains = np.array([[p.kp, p.ki, p.kd] for p in ps])[:, None, :].repeat(t, 1)
    return ps, target, measured, gains


def _digest(u) -> str:
    return hashlib.sha256(np.asarray(u, dtype="<i8").tobytes()).hexdigest()


def test_i_band_zero_reproduces_the_old_outputs():
    ps, target, measured, gains = _legacy_case(0)
    py = fopid.run(ps, target, measured, gains)
    c = cn.fopid_run(ps, target, measured, gains).astype(np.int64)
    assert _digest(py) == LEGACY_DIGEST
    assert np.array_equal(c, py)
    # a band changes them (the digest can fail), in C and Python alike
    ps, *_ = _legacy_case(fx.to_q16(0.02))
    py_b = fopid.run(ps, target, measured, gains)
    assert _digest(py_b) != LEGACY_DIGEST
    assert np.array_equal(cn.fopid_run(ps, target, measured, gains), py_b)


def test_validation_same_in_c_and_python():
    base = fopid.design(0.8, 1.2, 1e-3, 5.0, 2.0, 0.1, tf=0.005)
    for v, want in ((0, fopid.OK), (1, fopid.OK), (fopid.I_BAND_MAX, fopid.OK),
                    (-1, fopid.E_I_BAND), (fopid.I_BAND_MAX + 1, fopid.E_I_BAND),
                    (fx.INT32_MIN, fopid.E_I_BAND), (fx.INT32_MAX, fopid.E_I_BAND)):
        base.i_band = v
        assert fopid.validate(base) == want
        assert cn.validate(base) == want
    assert fopid.I_BAND_MAX == T.I_BAND_RAW


@st.composite
def separation_case(draw):
    """B controllers with random bands (0 and the maximum included) whose errors sit on,
    just inside and just outside ±i_band, mixed with large and small errors."""
    b = draw(st.integers(1, 6))
    t = draw(st.integers(5, 120))
    seed = draw(st.integers(0, 2 ** 32 - 1))
    bands = [draw(st.sampled_from([0, 1, fopid.I_BAND_MAX, fx.to_q16(0.02)]) | st.integers(0, fopid.I_BAND_MAX))
             for _ in range(b)]
    r = np.random.default_rng(seed)
    ps = []
    for i in range(b):
        integer = draw(st.booleans())
        lam = 1.0 if integer else float(r.uniform(0.05, 1.95))
        mu = 1.0 if integer else float(r.uniform(0.05, 1.95))
        p = fopid.design(lam, mu, float(r.choice([1e-3, 1e-4])), kp=float(r.uniform(0, 50)),
                         ki=float(r.uniform(0, 50)), kd=float(r.uniform(0, 2)),
                         tf=float(r.choice([0.0, 0.003])), d_source=int(r.integers(0, 3)),
                         u_limit=float(r.uniform(0.05, 1.0)), n_sections=int(r.integers(1, 9)))
        p.i_band = bands[i]
        ps.append(p)
    measured = r.integers(-(1 << 18), 1 << 18, (b, t))
    ib = np.array(bands, dtype=np.int64)[:, None]
    pick = r.integers(0, 6, (b, t))
    sign = r.choice([-1, 1], (b, t))
    err = np.select([pick == 0, pick == 1, pick == 2, pick == 3, pick == 4],
                    [sign * ib, sign * (ib + 1), sign * np.maximum(ib - 1, 0), r.integers(-(1 << 20), 1 << 20, (b, t)),
                     r.integers(-3, 4, (b, t))],
                    r.integers(fx.INT32_MIN // 2, fx.INT32_MAX // 2, (b, t)))
    target = np.clip(measured + err, fx.INT32_MIN, fx.INT32_MAX)
    gains = np.stack([r.integers(0, 1 << 22, (b, t)) for _ in range(3)], axis=-1)
    if draw(st.booleans()):
        gains = np.stack([r.integers(fx.INT32_MIN, fx.INT32_MAX, (b, t), endpoint=True) for _ in range(3)], axis=-1)
    return ps, target, measured, gains


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(separation_case())
def test_c_equals_python_with_random_bands(case):
    ps, target, measured, gains = case
    c = cn.fopid_run(ps, target, measured, gains).astype(np.int64)
    py = fopid.run(ps, target, measured, gains)
    bad = np.argwhere(c != py)
    assert bad.size == 0, f"{len(bad)} mismatches, first at (ctrl, t) = {tuple(bad[0])}"


def test_band_edge_integrates_and_outside_holds():
    """λ = 1 (Tustin): |e| = i_band integrates, |e| = i_band + 1 LSB feeds 0 (the
    integrator holds after its half step), i_band = 0 integrates any error."""
    p = fopid.pid(1e-3, 0.0, 1.0, 0.0)
    p.i_band = fx.to_q16(0.02)
    p0 = fopid.pid(1e-3, 0.0, 1.0, 0.0)
    g = np.array([[0, fx.ONE_SIG, 0]])
    pa, pa0 = fopid.ParamArrays.of([p]), fopid.ParamArrays.of([p0])
    s, s0 = fopid.FopidState.zeros(1), fopid.FopidState.zeros(1)
    for _ in range(50):
        u = fopid.step(s, pa, [p.i_band + 1], [0], g)
        u0 = fopid.step(s0, pa0, [p.i_band + 1], [0], g)
    assert u[0] == 0 and u0[0] > 0
    for _ in range(50):
        u = fopid.step(s, pa, [-p.i_band], [0], g)
    assert u[0] < 0


def test_tick_from_image_carries_i_band():
    """A table with per-joint bands: the C tick (bk_table_parse → bk_ctrl_step) equals the
    Python Ctrl built from the same table, and differs from the table without bands."""
    p = T.load_params(T.TUNED_FILES["fopid"])
    for j, jo in enumerate(p["joint"]):
        jo["i_band"] = [0.0, 0.02, 0.005, 0.1, 2.0, 0.01][j]
    t = T.from_params(p)
    nat = cn.NativeCtrl.from_image(T.encode(t))
    ref = pyctrl.Ctrl(pyctrl.config_from_table(t))
    n = 800
    k = np.arange(n)[:, None]
    tq = np.round(np.where((k // 200) % 2 == 0, 0.3, -0.1) * np.ones((1, 6)) * 65536).astype(np.int64)
    meas = np.round(0.3 * (1 - np.exp(-k / 60.0)) * np.ones((1, 6)) * 65536).astype(np.int64)
    dc = nat.run(tq, meas).astype(np.int64)
    assert np.array_equal(dc, ref.run(tq, meas))
    p0 = T.load_params(T.TUNED_FILES["fopid"])
    for jo in p0["joint"]:
        jo["i_band"] = 0.0  # the committed table has its own bands: compare against none
    nat0 = cn.NativeCtrl.from_image(T.encode(T.from_params(p0)))
    d0 = nat0.run(tq, meas).astype(np.int64)
    assert np.array_equal(d0[:, 0], dc[:, 0])        # joint 0: i_band 0, unchanged
    assert not np.array_equal(d0[:, 1], dc[:, 1])    # joint 1: 0.02 rad, separated
