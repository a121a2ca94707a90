"""Feedforward (issue 13): the firmware's double part (fw/src/feedforward.c) against its numpy
twins (beearm.arm.gravity, beearm.control.feedforward) to ≤ 1e-12 relative, the quantised
duties equal (1 LSB allowed only within 1e-9 LSB of a rounding tie, counted); the gravity
model against MuJoCo's own gravity torque; the integer tick with feedforward and
d_source 0/1/2 bit-exact C vs Python."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beearm import tables as T
from beearm.arm import gravity as G
from beearm.arm.dh import JOINT_LIMITS_RAD
from beearm.control import ctrl as pyctrl
from beearm.control import feedforward as FF
from beearm.native import feedforward as nff
from beearm.native.ctrl import NativeCtrl

LIM = np.array(JOINT_LIMITS_RAD)
angles = st.lists(st.floats(-3.2, 3.2, allow_nan=False), min_size=6, max_size=6)
thetas = st.lists(st.floats(-100, 100, allow_nan=False), min_size=24, max_size=24)


def _rel(a, b, scale) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b)) / np.maximum(1.0, scale)))


@settings(max_examples=300, deadline=None)
@given(q=angles, th=thetas)
def test_regressor_and_gravity_c_equal_python(q, th):
    Yc = nff.regressor(q)[0]
    Yp = G.regressor(q)
    assert _rel(Yc, Yp, np.abs(Yp)) <= 1e-12
    gc, gp = nff.gravity(q, th)[0], G.gravity(q, th)
    scale = np.abs(Yp) @ np.abs(th)  # Σ|Y||θ|: the size of the terms that sum to g
    assert _rel(gc, gp, scale) <= 1e-12
    assert _rel(Yp @ np.array(th), gp, scale) <= 1e-12  # the regressor IS the model


def test_gravity_equals_mujoco():
    """Outside check: with the MuJoCo model's own link parameters, g(q) = MuJoCo's gravity
    torque (qfrc_bias at q̇ = 0) at random poses, to 1e-12 of the largest torque."""
    from beearm.sim import inertial, model

    m = model.build()
    th = inertial.true_theta(m)
    assert np.allclose(inertial.true_theta(m, q=[0.3, -0.2, 1.0, 0.5, -0.7, 2.0]), th, atol=1e-14)
    rng = np.random.default_rng(13)
    worst = 0.0
    for _ in range(300):
        q = rng.uniform(LIM[:, 0], LIM[:, 1])
        g_mj = inertial.mujoco_gravity(m, q)
        worst = max(worst, float(np.max(np.abs(G.gravity(q, th) - g_mj))) / max(1.0, float(np.max(np.abs(g_mj)))))
        assert np.allclose(nff.gravity(q, th)[0], g_mj, rtol=0, atol=1e-12 * max(1.0, np.abs(g_mj).max()))
    assert worst < 1e-12
    # and the heavier payload of the robustness plant is seen (the check can fail)
    m2 = model.build(payload_scale=1.5)
    q = np.array([0.2, -0.6, 0.3, 0.8, -0.4, 0.1])
    assert np.max(np.abs(G.gravity(q, th) - inertial.mujoco_gravity(m2, q))) > 1e-3


def _ff_table(kind="fopid", section=None, d_source=None) -> T.Table:
    from beearm.sim import inertial

    p = T.load_params(T.TUNED_FILES[kind])
    p["feedforward"] = inertial.feedforward_section() if section is None else section
    if d_source is not None:
        p["defaults"].pop("d_on_measurement", None)
        p["defaults"]["d_source"] = d_source
        for j in p.get("joint", []):
            j.pop("d_on_measurement", None)
    return T.from_params(p)


@pytest.fixture(scope="module")
def ff_ctrl():
    t = _ff_table()
    return t, NativeCtrl.from_image(T.encode(t))


def test_datasheet_table_has_feedforward(ff_ctrl):
    t, c = ff_ctrl
    assert t.has_ff and nff.table_on(c)
    # the compiled-in default (hand-picked, no [feedforward]) has none
    assert not nff.table_on(NativeCtrl.from_image(T.encode(T.from_params(T.load_params(T.DEFAULT_FILES["fopid"])))))


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(q=angles, qd=st.lists(st.floats(-5, 5, allow_nan=False), min_size=6, max_size=6),
       qdd=st.lists(st.floats(-50, 50, allow_nan=False), min_size=6, max_size=6))
def test_duty_c_equal_python(ff_ctrl, q, qd, qdd):
    t, c = ff_ctrl
    p = FF.FFParams.of_table(t)
    uc = nff.table_duty(c, q, qd, qdd)[0]
    up = FF.duty(p, q, qd, qdd)
    assert _rel(uc, up, np.abs(up)) <= 1e-12


def test_quantised_duties_equal_on_profiles(ff_ctrl):
    """Q16.16 set-points along random profiles: bk_ff_step == FF.step; a 1-LSB difference
    is allowed only where the double is within 1e-9 LSB of a tie (counted: expect none)."""
    t, c = ff_ctrl
    p = FF.FFParams.of_table(t)
    rng = np.random.default_rng(7)
    n = 4000
    q16 = np.round(rng.uniform(LIM[:, 0], LIM[:, 1], (n, 6)) * 65536).astype(np.int64)
    qd16 = np.round(rng.normal(0, 1.0, (n, 6)) * 65536).astype(np.int64)
    qd16[::7] = 0  # at rest, and inside the Coulomb ramp
    qd16[1::7] = rng.integers(-700, 700, (len(qd16[1::7]), 6))
    qdd16 = np.round(rng.normal(0, 10.0, (n, 6)) * 65536).astype(np.int64)
    uc = nff.table_step(c, q16, qd16, qdd16)
    ties = 0
    for k in range(n):
        up = FF.step(p, q16[k], qd16[k], qdd16[k])
        d = uc[k] - up
        if np.any(d):
            x = FF.duty(p, q16[k] / 65536, qd16[k] / 65536, qdd16[k] / 65536) * 65536
            near = np.abs(np.abs(x) - np.floor(np.abs(x)) - 0.5) < 1e-9
            assert np.all((np.abs(d) <= 1) & (near | (d == 0))), (k, d)
            ties += int(np.count_nonzero(d))
    assert ties == 0
    assert np.abs(uc).max() > 1000 and len(np.unique(uc[:, 1])) > 1000  # non-trivial duties


def test_quantise_rule():
    for x, want in [(0.5 / 65536, 1), (-0.5 / 65536, -1), (1.49999 / 65536, 1), (2.5 / 65536, 3),
                    (3.0, FF.U_MAX), (-3.0, -FF.U_MAX), (math.nan, 0), (math.inf, FF.U_MAX), (0.0, 0)]:
        assert FF.quantise([x])[0] == want == nff.quantise([x])[0], x
    xs = np.random.default_rng(1).normal(0, 0.5, 20000)
    assert np.array_equal(FF.quantise(xs), nff.quantise(xs))


@pytest.mark.parametrize("d_source", list(T.D_SOURCES))
@pytest.mark.parametrize("kind", ["pid", "fuzzy_pid", "fopid"])
def test_tick_with_feedforward_bit_exact(kind, d_source):
    """bk_ctrl_step with ff (u_ff from bk_ff_step, dq_ref) equals beearm.control.ctrl."""
    t = _ff_table(kind, d_source=d_source)
    nat = NativeCtrl.from_image(T.encode(t))
    ref = pyctrl.Ctrl(pyctrl.config_from_table(t))
    rng = np.random.default_rng(5)
    n = 600
    k = np.arange(n)[:, None]
    q = 0.4 * np.sin(2 * np.pi * k / 400 * (1 + np.arange(6)) / 3)
    qd = 0.4 * 2 * np.pi / 0.4 * (1 + np.arange(6)) / 3 * np.cos(2 * np.pi * k / 400 * (1 + np.arange(6)) / 3)
    tq = np.round(q * 65536).astype(np.int64)
    tqd = np.round(qd * 65536).astype(np.int64)
    meas = tq - np.round(rng.normal(0, 0.004, (n, 6)) * 65536).astype(np.int64)
    u_ff = nff.table_step(nat, tq, tqd, np.zeros_like(tq))
    assert np.abs(u_ff).max() > 0
    dc = nat.run(tq, meas, u_ff, tqd).astype(np.int64)
    dp = ref.run(tq, meas, u_ff, tqd)
    assert np.array_equal(dc, dp)
    # the feedforward and the velocity source change the duties (the comparison can fail)
    nat.reset()
    d0 = nat.run(tq, meas).astype(np.int64)
    assert not np.array_equal(d0, dc)


def test_old_parameter_files_build_zero_feedforward():
    """Files without [feedforward] (the compiled-in defaults, schema-1 style with
    d_on_measurement) build zero feedforward; the committed tuned tables carry the
    identified one and the derivative on the error (beearm.tuning.problem structure
    "feedforward")."""
    for kind in T.KINDS:
        t = T.from_params(T.load_params(T.DEFAULT_FILES[kind]))
        assert not t.has_ff and all(jt["controller"]["d_source"] == T.D_SOURCE_MEASUREMENT for jt in t.joints)
        t = T.from_params(T.load_params(T.TUNED_FILES[kind]))
        assert t.has_ff and all(jt["controller"]["d_source"] == T.D_SOURCE_ERROR for jt in t.joints)


def test_sincos_kernel_accuracy():
    """The firmware's sin/cos (twin G.sincos, same operations) against libm: ≤ 2 ulp of 1."""
    rng = np.random.default_rng(3)
    xs = np.concatenate([rng.uniform(-7, 7, 100000), rng.uniform(-40000, 40000, 20000),
                         np.arange(-40, 41) * np.pi / 4, [0.0, -0.0, 1e-300, 2.0 ** 20, np.nan]])
    sc = np.array([G.sincos(x) for x in xs])
    ok = np.isfinite(xs)
    assert np.max(np.abs(sc[ok, 0] - np.sin(xs[ok]))) <= 4.5e-16
    assert np.max(np.abs(sc[ok, 1] - np.cos(xs[ok]))) <= 4.5e-16
    assert np.isnan(sc[~ok]).all()


def test_identification_regressor_is_the_firmwares():
    """The shared definition (ff_spec): beearm.arm.dynamics (pinocchio, what `beearm
    identify` fits) and the firmware's Y_g are the same matrix."""
    pytest.importorskip("pinocchio")
    from beearm.arm import dynamics

    d = dynamics.Dynamics()
    rng = np.random.default_rng(11)
    for _ in range(30):
        q = rng.uniform(LIM[:, 0], LIM[:, 1])
        Yc = nff.regressor(q)[0]
        assert np.max(np.abs(d.gravity_regressor(q) - Yc)) <= 1e-12 * max(1.0, np.abs(Yc).max())
