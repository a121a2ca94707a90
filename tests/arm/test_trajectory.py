"""Motion profiles (beearm.arm.trajectory) and their C twin (fw/src/trajectory.c).

Properties by hypothesis on random moves (zero, tiny and short moves mixed in): every
joint starts at 0 and arrives at T exactly, v/a limits hold at every instant, position
and velocity are continuous, short moves are triangular, the duration is the slowest
axis's minimum time; C and Python agree to ≤ 1e-12 on the same random vectors and raise
the same error codes; Cartesian paths stay on their geometry and convert through IK with
FK equal to the path pose and no jumps.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from beearm.arm import trajectory as tr
from beearm.native import trajectory as trc

# ----------------------------------------------------------------------------- inputs
angle = st.floats(-math.pi, math.pi, allow_nan=False)
vlim = st.floats(0.1, 10.0)
alim = st.floats(0.1, 100.0)
ts_choice = st.sampled_from([None, 1e-3, 1e-4, 5e-3])
sync_choice = st.sampled_from([tr.SYNC_TIME, tr.SYNC_PHASE])


@st.composite
def moves(draw):
    q0 = np.array(draw(st.lists(angle, min_size=6, max_size=6)))
    q1 = q0.copy()
    for i in range(6):
        kind = draw(st.sampled_from(["zero", "tiny", "short", "long", "long"]))
        if kind == "tiny":
            q1[i] += draw(st.sampled_from([1e-300, 1e-15, 1e-9, -1e-12]))
        elif kind == "short":
            q1[i] += draw(st.floats(-0.02, 0.02))
        elif kind == "long":
            q1[i] = draw(angle)
    v = np.array(draw(st.lists(vlim, min_size=6, max_size=6)))
    a = np.array(draw(st.lists(alim, min_size=6, max_size=6)))
    return q0, q1, v, a


def min_time(D, v, a):
    return D / v + v / a if D >= v * v / a else 2.0 * math.sqrt(D / a)


def grid(T, m=600):
    return np.concatenate([[-0.01, 0.0], np.linspace(0.0, T, m), [T, T + 0.01]])


PROFILE = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# ------------------------------------------------------------------- joint profiles
@PROFILE
@given(moves(), ts_choice, sync_choice)
def test_synchronised_arrival_limits_continuity(move, ts, sync):
    q0, q1, v, a = move
    p = tr.plan_joint(q0, q1, v, a, ts=ts, sync=sync)
    T = p.duration
    t = grid(T)
    q, qd, qdd = p.eval(t)
    # start and arrive together, exactly, at rest
    assert np.array_equal(q[0], q0) and np.array_equal(q[1], q0)
    assert np.array_equal(q[-1], q1) and np.array_equal(q[-2], q1)
    assert not qd[[0, 1, -2, -1]].any() and not qdd[[0, 1, -2, -1]].any()
    # limits at every instant
    assert (np.abs(qd) <= v * (1 + 1e-12)).all()
    assert (np.abs(qdd) <= a * (1 + 1e-12)).all()
    # continuity: over a step h, |Δq| ≤ v·h and |Δqd| ≤ a·h; q is ∫qd (trapezoid rule
    # error ≤ a·h²/4 per step on a piecewise-quadratic)
    h = np.diff(t)[:, None]
    dq, dqd = np.diff(q, axis=0), np.diff(qd, axis=0)
    assert (np.abs(dq) <= v * h * (1 + 1e-9) + 1e-12).all()
    assert (np.abs(dqd) <= a * h * (1 + 1e-9) + 1e-12).all()
    assert (np.abs(dq - 0.5 * (qd[1:] + qd[:-1]) * h) <= a * h * h / 4 + 1e-12).all()
    # monotone: never leaves [q0, q1]
    lo, hi = np.minimum(q0, q1), np.maximum(q0, q1)
    assert ((q >= lo - 1e-12) & (q <= hi + 1e-12)).all()
    # duration: the slowest axis's minimum time (rounded up to whole periods)
    Tmin = max(min_time(abs(q1[i] - q0[i]), v[i], a[i]) for i in range(6))
    assert T >= Tmin * (1 - 1e-12)
    if sync == tr.SYNC_TIME:
        assert T <= Tmin * (1 + 1e-12) + (ts or 0.0) + 1e-12
    if ts:
        assert math.isclose(T, p.n_periods * ts, rel_tol=0, abs_tol=1e-9)
        s = p.sample()
        assert len(s.t) == p.n_periods + 1 and np.array_equal(s.q[-1], q1)


@settings(max_examples=60, deadline=None)
@given(moves(), ts_choice, sync_choice, st.lists(st.floats(-0.5, 20.0), min_size=1, max_size=10))
def test_scalar_and_array_eval_are_identical(move, ts, sync, times):
    p = tr.plan_joint(*move, ts=ts, sync=sync)
    times = times + [0.0, p.duration, p.duration / 3, math.nan]
    arr = p.eval(np.array(times))
    for k, t in enumerate(times):
        for x, y in zip(p.eval(t), arr):
            assert np.array_equal(x, y[k])


@PROFILE
@given(moves())
def test_phase_sync_is_a_straight_line_and_never_faster(move):
    q0, q1, v, a = move
    pt = tr.plan_joint(q0, q1, v, a, ts=None, sync=tr.SYNC_TIME)
    pp = tr.plan_joint(q0, q1, v, a, ts=None, sync=tr.SYNC_PHASE)
    assert pp.duration >= pt.duration * (1 - 1e-12)
    dq = q1 - q0
    i = int(np.argmax(np.abs(dq)))
    assume(abs(dq[i]) > 1e-6)
    q, _, _ = pp.eval(np.linspace(0, pp.duration, 101))
    frac = (q[:, i] - q0[i]) / dq[i]
    assert np.allclose(q, q0 + frac[:, None] * dq, rtol=0, atol=1e-12)


@PROFILE
@given(angle, st.floats(1e-6, 1.0), vlim, alim)
def test_short_moves_are_triangular(q0, frac, v, a):
    D = frac * v * v / a  # below v²/a: cannot reach v_max
    assume(D < v * v / a * (1 - 1e-9))
    q0v = np.full(6, q0)
    q1v = q0v.copy()
    q1v[2] += D
    D = q1v[2] - q0v[2]  # the distance as represented
    p = tr.plan_joint(q0v, q1v, np.full(6, v), np.full(6, a), ts=None)
    assert p.triangular[2] and not p.triangular[[0, 1, 3, 4, 5]].any()
    assert math.isclose(p.duration, 2 * math.sqrt(D / a), rel_tol=1e-12)
    assert p.peak_velocity[2] < v
    _, qd, qdd = p.eval(p.duration / 2 * (1 - 1e-9))
    assert math.isclose(qd[2], math.sqrt(a * D), rel_tol=1e-6) and qdd[2] == a


def test_long_move_cruises_at_vmax_and_known_duration():
    q0, q1 = np.zeros(6), np.array([2.0, 0.25, 0, 0, 0, 0])
    p = tr.plan_joint(q0, q1, np.ones(6), np.full(6, 2.0), ts=None)
    assert p.duration == pytest.approx(2.5, rel=1e-15)
    assert p.peak_velocity[0] == pytest.approx(1.0, rel=1e-15)
    assert not p.triangular[0] and not p.triangular[1]  # joint 2 stretched: it cruises


@pytest.mark.parametrize("ts", [None, 1e-3])
@pytest.mark.parametrize("sync", [tr.SYNC_TIME, tr.SYNC_PHASE])
def test_zero_move(ts, sync):
    q = np.array([0.1, -0.2, 0.3, 0.0, 1.0, -3.0])
    p = tr.plan_joint(q, q, np.ones(6), np.ones(6), ts=ts, sync=sync)
    assert p.duration == 0.0
    for t in (0.0, 0.5, -1.0):
        qq, qd, qdd = p.eval(t)
        assert np.array_equal(qq, q) and not qd.any() and not qdd.any()
    if ts:
        s = p.sample()
        assert len(s.t) == 1 and np.array_equal(s.q[0], q)


# ----------------------------------------------------------------- bad input, both sides
BAD_CASES = {
    "v zero": dict(v=[1, 1, 0, 1, 1, 1], code="ELIMIT"),
    "v negative": dict(v=[1, 1, 1, 1, 1, -2], code="ELIMIT"),
    "v nan": dict(v=[math.nan, 1, 1, 1, 1, 1], code="ELIMIT"),
    "v inf": dict(v=[1, 1, 1, math.inf, 1, 1], code="ELIMIT"),
    "a zero": dict(a=[1, 0, 1, 1, 1, 1], code="ELIMIT"),
    "a nan": dict(a=[1, 1, 1, 1, math.nan, 1], code="ELIMIT"),
    "q1 nan": dict(q1=[0, 0, math.nan, 0, 0, 0], code="EPOS"),
    "q0 inf": dict(q0=[0, 0, 0, 0, 0, math.inf], code="EPOS"),
    "move overflows": dict(q0=[-1e308, 0, 0, 0, 0, 0], q1=[1e308, 0, 0, 0, 0, 0], code="EPOS"),
    "too long": dict(q1=[1e7, 0, 0, 0, 0, 0], code="ERANGE"),
    "ts too small": dict(ts=1e-5, code="ETS"),
    "ts negative": dict(ts=-1e-3, code="ETS"),
    "ts nan": dict(ts=math.nan, code="ETS"),
    "bad sync": dict(sync=5, code="EGEOM"),
}


@pytest.mark.parametrize("case", BAD_CASES, ids=list(BAD_CASES))
def test_bad_input_same_error_in_python_and_c(case):
    c = dict(q0=[0.0] * 6, q1=[1.0] * 6, v=[1.0] * 6, a=[1.0] * 6, ts=1e-3, sync=tr.SYNC_TIME) | BAD_CASES[case]
    code = tr.CODE[c.pop("code")]
    with pytest.raises(tr.TrajectoryError) as py:
        tr.plan_joint(c["q0"], c["q1"], c["v"], c["a"], ts=c["ts"], sync=c["sync"])
    assert py.value.code == code
    assert isinstance(py.value, ValueError)
    with pytest.raises(tr.TrajectoryError) as cc:
        trc.CJointPlan(c["q0"], c["q1"], c["v"], c["a"], ts=c["ts"], sync=c["sync"])
    assert cc.value.code == code


def test_generated_header_matches_codes():
    text = tr.generated_files()["fw/include/beearm/gen/traj.h"]
    for name, (num, _) in tr.ERROR_CODES.items():
        assert f"#define BK_TRAJ_{name} ({num})" in text


# ------------------------------------------------------------- C ⇄ Python agreement
def _rand_move(rng):
    q0 = rng.uniform(-math.pi, math.pi, 6)
    q1 = np.where(rng.random(6) < 0.2, q0, rng.uniform(-math.pi, math.pi, 6))
    q1 = np.where(rng.random(6) < 0.2, q0 + rng.uniform(-0.01, 0.01, 6), q1)
    return q0, q1, rng.uniform(0.1, 10, 6), rng.uniform(0.1, 100, 6)


@pytest.mark.parametrize("sync", [tr.SYNC_TIME, tr.SYNC_PHASE])
@pytest.mark.parametrize("ts", [None, 1e-3, 1e-4])
def test_c_and_python_profiles_agree(sync, ts):
    rng = np.random.default_rng(1234 + sync + int((ts or 0) * 1e5))
    worst = 0.0
    for _ in range(40):
        q0, q1, v, a = _rand_move(rng)
        py = tr.plan_joint(q0, q1, v, a, ts=ts, sync=sync)
        c = trc.CJointPlan(q0, q1, v, a, ts=ts, sync=sync)
        assert c.duration == pytest.approx(py.duration, rel=0, abs=1e-12)
        assert c.n_periods == py.n_periods
        t = np.concatenate([rng.uniform(-0.1, py.duration + 0.1, 200), [0.0, py.duration]])
        for x, y in zip(py.eval(t), c.eval(t)):
            worst = max(worst, float(np.abs(x - y).max()))
    assert worst <= 1e-12, worst


@settings(max_examples=60, deadline=None)
@given(moves(), ts_choice, sync_choice, st.lists(st.floats(-0.5, 20.0), min_size=1, max_size=20))
def test_c_and_python_agree_hypothesis(move, ts, sync, times):
    q0, q1, v, a = move
    py = tr.plan_joint(q0, q1, v, a, ts=ts, sync=sync)
    c = trc.CJointPlan(q0, q1, v, a, ts=ts, sync=sync)
    assert abs(c.duration - py.duration) <= 1e-12
    t = np.array(times + [py.duration, py.duration / 2])
    for x, y in zip(py.eval(t), c.eval(t)):
        assert np.abs(x - y).max() <= 1e-12


# --------------------------------------------------------------------- Cartesian paths
def _rand_rotation(rng):
    qq = rng.normal(size=4)
    w, x, y, z = qq / np.linalg.norm(qq)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _rand_circle_kwargs(rng, k):
    kw = dict(
        centre=rng.uniform(-300, 300, 3), radius=float(rng.uniform(5, 150)), orientation=_rand_rotation(rng),
        accel=float(rng.uniform(50, 2000)), turns=float(rng.uniform(-2, 2)), phase=float(rng.uniform(-4, 4)),
        rotate=bool(k % 3 == 1), ts=[1e-3, None, 1e-4][k % 3],
    )
    if k % 2:
        kw["axes"] = (rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3))
    else:
        kw["normal"] = rng.uniform(-1, 1, 3)
    if k % 4 < 2:
        kw["period"] = float(rng.uniform(0.5, 5))
    else:
        kw["speed"] = float(rng.uniform(10, 300))
    return kw


def test_circle_geometry_and_c_agreement():
    rng = np.random.default_rng(7)
    worst = 0.0
    for k in range(24):
        kw = _rand_circle_kwargs(rng, k)
        P, C = tr.Circle(**kw), trc.CPath.circle(**kw)
        assert C.duration == pytest.approx(P.duration, abs=1e-12) and C.n_periods == P.n_periods
        t = np.concatenate([np.linspace(0, P.duration, 300), rng.uniform(-1, P.duration + 1, 50)])
        Tp, Tc = P.pose(t), C.pose(t)
        worst = max(worst, float(np.abs(Tp - Tc).max()))
        d = Tp[:, :3, 3] - kw["centre"]
        assert np.allclose(np.linalg.norm(d, axis=1), kw["radius"], atol=1e-9)  # on the circle
        assert np.allclose(d @ P.n, 0.0, atol=1e-9)  # in its plane
        R = Tp[:, :3, :3]
        assert np.allclose(R.transpose(0, 2, 1) @ R, np.eye(3), atol=1e-12)
        if not kw["rotate"]:
            assert np.array_equal(R, np.broadcast_to(kw["orientation"], R.shape))
        # at rest at both ends: the first step from rest moves at most accel·h²/2
        h = 1e-4
        assert np.linalg.norm(P.pose(h)[:3, 3] - P.pose(0.0)[:3, 3]) <= 0.5 * kw["accel"] * h * h * (1 + 1e-6)
        # start at phase, end at phase + 2π·turns
        for tt, ph in ((0.0, kw["phase"]), (P.duration, kw["phase"] + tr.TWO_PI * kw["turns"])):
            want = kw["centre"] + kw["radius"] * (math.cos(ph) * P.u + math.sin(ph) * P.v)
            assert np.allclose(P.pose(tt)[:3, 3], want, atol=1e-9)
    assert worst <= 1e-12, worst


def test_circle_tangential_speed_and_period():
    c = tr.Circle([300, 0, 200], 50, np.eye(3), normal=[0, 0, 1], period=2.0, accel=1000.0, turns=3, ts=1e-3)
    t = c.times()
    p = c.pose(t)[:, :3, 3]
    speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / 1e-3
    assert speed.max() <= 50 * math.pi * (1 + 1e-6)  # v = 2πr / period
    # reaches cruise, less the refit to whole periods (+≤ 1 ms on 6.16 s)
    assert speed.max() >= 50 * math.pi * (1 - 1e-3 / c.duration) * (1 - 1e-6)
    assert c.duration == pytest.approx(3 * 2.0 + (math.pi / 20.0), abs=1e-3)  # sweep/ω + ω/α


def test_line_geometry_and_c_agreement():
    rng = np.random.default_rng(3)
    for k in range(20):
        p0, p1 = rng.uniform(-400, 400, 3), rng.uniform(-400, 400, 3)
        R, sp, ac = _rand_rotation(rng), float(rng.uniform(10, 500)), float(rng.uniform(50, 5000))
        ts = [1e-3, None][k % 2]
        P, C = tr.Line(p0, p1, R, sp, ac, ts=ts), trc.CPath.line(p0, p1, R, sp, ac, ts=ts)
        t = np.linspace(-0.1, P.duration + 0.1, 200)
        Tp = P.pose(t)
        assert np.abs(Tp - C.pose(t)).max() <= 1e-12
        assert np.array_equal(P.pose(P.duration)[:3, 3], p1) and np.array_equal(P.pose(0.0)[:3, 3], p0)
        d = (p1 - p0) / np.linalg.norm(p1 - p0)
        off = Tp[:, :3, 3] - p0
        assert np.allclose(off - np.outer(off @ d, d), 0.0, atol=1e-9)  # on the line
        sp_meas = np.linalg.norm(np.diff(P.pose(np.arange(0, P.duration, 1e-3))[:, :3, 3], axis=0), axis=1) / 1e-3
        assert sp_meas.max() <= sp * (1 + 1e-9)


PATH_BAD = {
    "radius 0": (dict(radius=0.0), "EGEOM"),
    "radius nan": (dict(radius=math.nan), "EGEOM"),
    "zero normal": (dict(normal=[0, 0, 0]), "EGEOM"),
    "parallel axes": (dict(normal=None, axes=([1, 0, 0], [-2, 0, 0])), "EGEOM"),
    "not a rotation": (dict(orientation=np.diag([1.0, 1.0, -1.0])), "EGEOM"),
    "skewed rotation": (dict(orientation=np.array([[1, 0.1, 0], [0, 1, 0], [0, 0, 1.0]])), "EGEOM"),
    "period and speed": (dict(speed=10.0), "ELIMIT"),
    "period negative": (dict(period=-1.0), "ELIMIT"),
    "accel zero": (dict(accel=0.0), "ELIMIT"),
    "turns inf": (dict(turns=math.inf), "EGEOM"),
    "ts bad": (dict(ts=0.5), "ETS"),
    "centre nan": (dict(centre=[math.nan, 0, 0]), "EPOS"),
    "too long": (dict(turns=1e6), "ERANGE"),
}


@pytest.mark.parametrize("case", PATH_BAD, ids=list(PATH_BAD))
def test_bad_circle_same_error_in_python_and_c(case):
    kw = dict(centre=[300, 0, 200], radius=50.0, orientation=np.eye(3), normal=[0, 0, 1], period=2.0,
              accel=100.0, turns=1.0, ts=1e-3)
    change, name = PATH_BAD[case]
    kw |= change
    for make in (tr.Circle, trc.CPath.circle):
        with pytest.raises(tr.TrajectoryError) as e:
            make(**kw)
        assert e.value.code == tr.CODE[name], make


# ------------------------------------------------------------ Cartesian → joints (IK)
from beearm.arm import kinematics  # noqa: E402

V6, A6 = np.full(6, 3.0), np.full(6, 30.0)


def _circle_at(q_deg, radius=40.0, period=2.0, ts=1e-3, **extra):
    """A circle (normal z) whose phase-0 point is FK(q): the path starts at that pose."""
    q = np.radians(q_deg)
    T = kinematics.fk(q)
    kw = dict(centre=T[:3, 3] - np.array([radius, 0.0, 0.0]), radius=radius, orientation=T[:3, :3],
              normal=[0, 0, 1], period=period, accel=400.0, ts=ts) | extra
    return q, kw


@pytest.mark.parametrize("pattern", [2, 6, 7])  # Table 3 patterns 3, 7 and 8 (regular)
def test_circle_through_ik_fk_matches_and_c_agrees(pattern):
    q0, kw = _circle_at(kinematics.TABLE3_DEG[pattern])
    path = tr.Circle(**kw)
    s = path.to_joints(q0, V6, A6)
    assert len(s.t) == path.n_periods + 1
    assert np.allclose(s.q[0], q0, atol=1e-9)  # starts at the pose it was built on
    F, P = kinematics.fk(s.q), path.pose(s.t)
    assert np.abs(F[:, :3, 3] - P[:, :3, 3]).max() <= 1e-9  # mm
    assert np.abs(F[:, :3, :3] - P[:, :3, :3]).max() <= 1e-9
    dq = np.abs(np.diff(s.q, axis=0))
    assert dq.max() <= V6.max() * path.ts * (1 + 1e-9)  # no jumps
    assert (np.abs(s.qd) <= V6 * (1 + 1e-9)).all() and (np.abs(s.qdd) <= A6 + 1e-3).all()
    assert not s.qd[0].any() or np.abs(s.qd[0]).max() < 1e-3  # from rest
    assert kinematics.within_limits(s.q).all()
    # the C streamer: same samples, same derivatives
    c = trc.c_path_to_joints(trc.CPath.circle(**kw), q0, V6, A6)
    assert np.array_equal(c.t, s.t)
    assert np.abs(c.q - s.q).max() <= 1e-12
    assert np.abs(c.qd - s.qd).max() <= 1e-12 / path.ts
    assert np.abs(c.qdd - s.qdd).max() <= 4e-12 / path.ts**2


def test_line_through_ik():
    q0 = np.radians(kinematics.TABLE3_DEG[7])
    T = kinematics.fk(q0)
    p1 = T[:3, 3] + np.array([-30.0, 40.0, -25.0])
    kw = dict(p0=T[:3, 3], p1=p1, orientation=T[:3, :3], speed=80.0, accel=500.0, ts=2e-3)
    line = tr.Line(**kw)
    s = line.to_joints(q0, V6, A6)
    F = kinematics.fk(s.q)
    assert np.abs(F - line.pose(s.t)).max() <= 1e-9
    assert np.allclose(F[-1, :3, 3], p1, atol=1e-9)
    c = trc.c_path_to_joints(trc.CPath.line(**kw), q0, V6, A6)
    assert np.abs(c.q - s.q).max() <= 1e-12


def _same_failure(kw, seed, v, a, jump_max=tr.JUMP_MAX, cls=tr.SampleError):
    with pytest.raises(cls) as py:
        tr.Circle(**kw).to_joints(seed, v, a, jump_max=jump_max)
    with pytest.raises(cls) as c:
        trc.c_path_to_joints(trc.CPath.circle(**kw), seed, v, a, jump_max=jump_max)
    code, idx, joint = trc.c_path_check(trc.CPath.circle(**kw), seed, v, a, jump_max)
    e = py.value
    assert (c.value.code, c.value.index, c.value.joint) == (e.code, e.index, e.joint)
    assert (code, idx, joint if joint >= 0 else None) == (e.code, e.index, e.joint)
    assert f"sample {e.index} " in str(e) and "t = " in str(e)
    assert e.t == pytest.approx(e.index * kw["ts"])
    return e


def test_unreachable_circle_names_the_sample():
    q0, kw = _circle_at(kinematics.TABLE3_DEG[6], radius=250.0, period=4.0, ts=5e-3)  # sweeps out of reach
    e = _same_failure(kw, q0, V6 * 1e6, A6 * 1e6, jump_max=10.0, cls=tr.PathUnreachable)
    assert e.code == tr.CODE["EIK"] and 0 < e.index < tr.Circle(**kw).n_periods


@pytest.mark.parametrize(
    "v, a, jump_max, code",
    [(np.full(6, 0.3), A6, tr.JUMP_MAX, "EVEL"), (V6, np.full(6, 1.0), tr.JUMP_MAX, "EACC"),
     (np.full(6, 0.3), A6, 1e-4, "EJUMP")],  # too fast and beyond jump_max: named a jump
    ids=["velocity", "acceleration", "jump"],
)
def test_limit_violations_name_the_sample_and_joint(v, a, jump_max, code):
    q0, kw = _circle_at(kinematics.TABLE3_DEG[6])
    e = _same_failure(kw, q0, v, a, jump_max)
    assert e.code == tr.CODE[code] and e.joint is not None


def test_real_branch_switch_is_a_jump_in_both():
    """Pattern 6's 40 mm circle drives joint 3 into its 170° limit at t = 0.929 s.

    That branch leaves the joint range, so the nearest solution left is the other
    shoulder branch (q1 − 180°, q3 − 180°): a real branch switch.
    """
    q0, kw = _circle_at(kinematics.TABLE3_DEG[5])
    e = _same_failure(kw, q0, np.full(6, 1e3), np.full(6, 1e6), cls=tr.JointJump)
    assert e.joint == 2 and "branch switch" in str(e)  # 0-based: joint 3


def test_branch_switch_is_a_jump(monkeypatch):
    """An IK that flips to another branch mid-path (as at a singular crossing) is caught."""
    q0, kw = _circle_at(kinematics.TABLE3_DEG[6], ts=5e-3)
    real = kinematics.ik_nearest
    calls = {"n": 0}

    def flipping(T, seed):
        calls["n"] += 1
        q = real(T, seed)
        if calls["n"] > 40:  # from sample 40 on, the other wrist branch
            alt = [s for s in kinematics.ik(T, seed) if np.abs(s - q).max() > 0.5]
            return alt[0] if alt else q
        return q

    monkeypatch.setattr(kinematics, "ik_nearest", flipping)
    with pytest.raises(tr.JointJump) as e:
        tr.Circle(**kw).to_joints(q0, V6, A6)
    assert e.value.index == 40 and "branch" in str(e.value)


def test_approach_then_path():
    q_path, kw = _circle_at(kinematics.TABLE3_DEG[6])
    q_now = q_path + np.radians([10, -5, 8, 0, 3, -12])
    path = tr.Circle(**kw)
    move = tr.approach(q_now, path, V6, A6)
    assert np.array_equal(move.q0, q_now)
    assert np.allclose(move.q1, q_path, atol=1e-9)
    s = path.to_joints(move.q1, V6, A6)  # continues where the approach ends
    assert np.allclose(s.q[0], move.q1, atol=1e-12)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(st.floats(-0.8, 0.8), min_size=6, max_size=6),  # fraction of each joint range
    st.floats(5.0, 60.0),
    st.lists(st.floats(-1, 1), min_size=3, max_size=3),
    st.floats(1.5, 4.0),
    st.floats(0.25, 1.0),
)
def test_random_circles_convert_fully_or_fail_cleanly_and_c_agrees(frac, radius, normal, period, turns):
    lim = kinematics.JOINT_LIMITS
    q0 = lim[:, 0] + (np.array(frac) + 1.0) / 2.0 * (lim[:, 1] - lim[:, 0])
    assume(np.linalg.norm(normal) > 0.1)
    T = kinematics.fk(q0)
    u, _ = tr._plane_from_normal(normal)
    kw = dict(centre=T[:3, 3] - radius * u, radius=radius, orientation=T[:3, :3], normal=normal,
              period=period, accel=300.0, turns=turns, ts=5e-3)
    v, a = np.full(6, 10.0), np.full(6, 400.0)
    try:
        s = tr.Circle(**kw).to_joints(q0, v, a)
    except tr.SampleError as e:  # a clean, named failure; C fails at the same sample
        assert 0 <= e.index <= tr.Circle(**kw).n_periods
        code, idx, joint = trc.c_path_check(trc.CPath.circle(**kw), q0, v, a)
        assert (code, idx) == (e.code, e.index)
        return
    F = kinematics.fk(s.q)
    assert np.abs(F - tr.Circle(**kw).pose(s.t)).max() <= 1e-9
    assert np.abs(np.diff(s.q, axis=0)).max() <= 10.0 * 5e-3 * (1 + 1e-9)
    c = trc.c_path_to_joints(trc.CPath.circle(**kw), q0, v, a)
    assert np.abs(c.q - s.q).max() <= 1e-12


@pytest.mark.parametrize(
    "change, code",
    [(dict(jump_max=-1.0), "ELIMIT"), (dict(v=[1, 1, 1, 0, 1, 1]), "ELIMIT"), (dict(a=[math.nan] * 6), "ELIMIT"),
     (dict(seed=[0, 0, math.inf, 0, 0, 0]), "EPOS"), (dict(ts=None), "ETS")],
    ids=["jump_max", "v", "a", "seed", "continuous path"],
)
def test_bad_conversion_input_same_error(change, code):
    q0, kw = _circle_at(kinematics.TABLE3_DEG[6], ts=change.pop("ts", 5e-3))
    args = dict(seed=q0, v=V6, a=A6, jump_max=0.0) | change  # jump_max 0 = the default, in both
    with pytest.raises(tr.TrajectoryError) as py:
        tr.Circle(**kw).to_joints(args["seed"], args["v"], args["a"], jump_max=args["jump_max"])
    rc, idx, _ = trc.c_path_check(trc.CPath.circle(**kw), args["seed"], args["v"], args["a"], args["jump_max"])
    assert py.value.code == rc == tr.CODE[code] and idx == -1
