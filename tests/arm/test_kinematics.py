"""Kinematics: Python reference and C firmware solver (issue 2 acceptance).

* Table 3 (paper): all ten patterns FK→IK→FK within 1e-9 mm / 1e-9 rad, the pattern among
  the solutions, the seeded nearest solution equal to the pattern (9: elbow straight).
* FK against an independent product of the paper's elementary transforms (eq. 14).
* Property test (hypothesis + numpy batches, ≥ 10⁴ in-limit joint vectors): random and
  singular neighbourhoods (θ4 ≈ 0, q2 ≈ ±90°, q5 ≈ ±90°, axis 6 through the shoulder,
  combinations): every solution reproduces the pose, is in limits, sorted by distance;
  the seeded nearest solution is the original wherever a single singularity is involved.
* C (libbeearm via ctypes) vs Python on shared vectors: FK and IK to ≤ 1e-12.
* The Cortex-A9 build (qemu-arm) prints the same FK/IK as the x86-64 build and Python.
* Errors: Unreachable / OutsideLimits / BadArgument and the C codes behind them.
"""

from __future__ import annotations

import math
import re
import subprocess

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from beearm import cli
from beearm.arm import dh
from beearm.arm import kinematics as K
from beearm.native import kinematics as KC
from support import ROOT, fw_build, require_tool

LO, HI = K.JOINT_LIMITS[:, 0], K.JOINT_LIMITS[:, 1]
THROUGH = math.acos(-K.L2 / K.L1)  # q4 with axis 6 able to pass through the shoulder
FAMILIES = ("random", "elbow", "shoulder", "wrist", "through", "elbow+shoulder", "all")


def family_batch(rng: np.random.Generator, n: int, family: str) -> np.ndarray:
    """n in-limit joint vectors; singular families exactly on or 10^-16..10^-3 rad off."""
    q = rng.uniform(LO, HI, (n, 6))

    def near(centre):
        off = 10.0 ** rng.uniform(-16, -3, n) * rng.choice([-1.0, 1.0], n)
        off[rng.random(n) < 0.3] = 0.0
        return centre + off

    sign = lambda: rng.choice([-1.0, 1.0], n)  # noqa: E731
    if family in ("elbow", "elbow+shoulder", "all"):
        q[:, 3] = near(0.0)
    if family in ("shoulder", "elbow+shoulder", "all"):
        q[:, 1] = near(sign() * math.pi / 2)
    if family in ("wrist", "through", "all"):
        q[:, 4] = near(sign() * math.pi / 2)
    if family == "through":
        q[:, 3] = near(sign() * THROUGH)
    return np.clip(q, LO, HI)


def pose_errors(T_a: np.ndarray, T_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Batched position (mm) and orientation (rad) errors."""
    dp = np.linalg.norm(T_a[..., :3, 3] - T_b[..., :3, 3], axis=-1)
    D = np.swapaxes(T_a[..., :3, :3], -1, -2) @ T_b[..., :3, :3]
    s = 0.5 * np.sqrt((D[..., 2, 1] - D[..., 1, 2]) ** 2 + (D[..., 0, 2] - D[..., 2, 0]) ** 2
                      + (D[..., 1, 0] - D[..., 0, 1]) ** 2)
    c = 0.5 * (np.trace(D, axis1=-2, axis2=-1) - 1.0)
    return dp, np.arctan2(s, c)


# --------------------------------------------------------------------------- geometry

def test_limits_contain_table3_and_singular_families():
    q = K.table3_rad()
    assert K.within_limits(q).all()
    assert np.all(LO > -math.pi) and np.all(HI < math.pi)
    assert HI[1] > math.pi / 2 and HI[4] > math.pi / 2 and HI[3] > THROUGH


def test_fk_matches_the_papers_elementary_transforms():
    """FK = Π Rot_z(θ) Trans_z(d) Trans_x(a) Rot_x(α) (eq. 14), built independently."""

    def rz(t):
        c, s = math.cos(t), math.sin(t)
        return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])

    def rx(t):
        c, s = math.cos(t), math.sin(t)
        return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])

    def tr(x, z):
        m = np.eye(4)
        m[0, 3], m[2, 3] = x, z
        return m

    rng = np.random.default_rng(11)
    qs = rng.uniform(LO, HI, (50, 6))
    Tb = K.fk(qs)
    for q, T in zip(qs, Tb):
        M = np.eye(4)
        for qi, row in zip(q, dh.DH_TABLE):
            M = M @ rz(qi + row.offset) @ tr(0.0, row.d) @ tr(row.a, 0.0) @ rx(row.alpha)
        assert np.max(np.abs(M - T)) < 1e-12
        assert np.max(np.abs(K.fk(q) - T)) == 0.0  # batched == single
    # shoulder centre: the wrist point of any pose is at most L1 + L2 from (0, 0, L0)
    W = Tb[:, :3, 3] - K.L3 * Tb[:, :3, 0]
    assert np.all(np.linalg.norm(W - [0, 0, K.L0], axis=1) <= K.L1 + K.L2 + 1e-9)


# --------------------------------------------------------------------------- Table 3

@pytest.mark.parametrize("solver", ["python", "c"])
def test_table3_round_trip(solver):
    ik = K.ik if solver == "python" else KC.c_ik
    for k, q in enumerate(K.table3_rad()):
        T = K.fk(q)
        for seed in (q, None):
            sols = ik(T, seed)
            assert sols, f"pattern {k + 1}"
            dp, dr = pose_errors(K.fk(np.array(sols)), T)
            assert dp.max() <= 1e-9 and dr.max() <= 1e-9, f"pattern {k + 1}"
            if seed is not None:
                assert np.max(np.abs(sols[0] - q)) <= 1e-9, f"pattern {k + 1}: nearest != pattern"
            elif k != 8:  # pattern 9 is a continuum (θ5 free): unseeded gives a member
                assert min(np.max(np.abs(s - q)) for s in sols) <= 1e-9, f"pattern {k + 1}"
    # pattern 9 unseeded: the free θ5 comes from the zero seed, the pose still matches
    q9 = K.table3_rad()[8]
    s9 = K.ik(K.fk(q9))[0]
    assert s9[3] == 0.0 and s9[4] == 0.0


# --------------------------------------------------------------------------- properties

SINGULAR_MARGIN = 0.01  # rad


def clear_of_singularities(q: np.ndarray) -> bool:
    """Farther than SINGULAR_MARGIN from every singular set family_batch aims at.  A uniform
    draw can land next to one by chance (q4 = -4.8e-6 rad: the unseeded solve then recovers
    the original only to 5e-5 rad — conditioning ~ eps / distance), which is the singular
    families' business, not the random family's."""
    return (abs(q[3]) > SINGULAR_MARGIN and abs(abs(q[1]) - math.pi / 2) > SINGULAR_MARGIN
            and abs(abs(q[4]) - math.pi / 2) > SINGULAR_MARGIN and abs(abs(q[3]) - THROUGH) > SINGULAR_MARGIN)


def check_batch(q: np.ndarray, family: str, stacked: bool) -> int:
    T = K.fk(q)
    all_sols, owners, nearest = [], [], []
    refused = 0
    for i in range(len(q)):
        seed = q[i] if i % 4 else None  # every 4th solve unseeded
        try:
            sols = K.ik(T[i], seed)
        except K.OutsideLimits:
            # Known limitation (docs/kinematics.md): with two singularities stacked and
            # no seed, the noise-determined member can sit past a limit.  Never seeded.
            if not (stacked and seed is None):
                raise
            refused += 1
            continue
        s = np.zeros(6) if seed is None else seed
        d = [float(np.sum((x - s) ** 2)) for x in sols]
        assert d == sorted(d)
        all_sols += sols
        owners += [i] * len(sols)
        if seed is not None:
            nearest.append((i, sols[0]))
        elif family == "random" and clear_of_singularities(q[i]):  # the original is a solution
            assert min(np.max(np.abs(x - q[i])) for x in sols) <= 1e-7
    S = np.array(all_sols)
    assert K.within_limits(S).all()
    dp, dr = pose_errors(K.fk(S), T[owners])
    assert dp.max() <= 1e-9, f"{family}: position error {dp.max():.3g} mm"
    assert dr.max() <= 1e-9, f"{family}: orientation error {dr.max():.3g} rad"
    if not stacked:
        worst = max(np.max(np.abs(x - q[i])) for i, x in nearest)
        assert worst <= 1e-8, f"{family}: seeded nearest {worst:.3g} rad from the original"
    assert refused <= 0.02 * len(q) / 4, f"{family}: {refused} unseeded solves refused"
    return len(q)


@settings(max_examples=30, deadline=None, derandomize=False)
@given(seed=st.integers(0, 2**63 - 1), family=st.sampled_from(FAMILIES))
@example(seed=208_045_038_779_943_104, family="random")  # a draw 4.8 µrad from the elbow singularity
def test_property_round_trip(seed, family):
    """30 examples × 400 vectors = 12 000 joint vectors per run (random and singular)."""
    q = family_batch(np.random.default_rng(seed), 400, family)
    # a single singularity (or none) leaves the pose enough to recover the seeded original;
    # stacked ones (elbow+shoulder, all) are only held to the pose
    check_batch(q, family, stacked=family in ("elbow+shoulder", "all"))


# --------------------------------------------------------------------------- C vs Python

def shared_vectors(n_per_family: int = 300) -> np.ndarray:
    rng = np.random.default_rng(2026)
    return np.vstack([family_batch(rng, n_per_family, f) for f in FAMILIES] + [K.table3_rad()])


def test_c_matches_python_fk_and_ik():
    qs = shared_vectors()
    Tp = K.fk(qs)
    Tc = np.array([KC.c_fk(q) for q in qs])
    assert np.max(np.abs(Tc - Tp)) <= 1e-12
    worst = 0.0
    for q, T in zip(qs, Tp):
        for seed in (q, None):
            sp, sc = K.ik(T, seed), KC.c_ik(T, seed)
            assert len(sp) == len(sc)
            worst = max(worst, float(np.max(np.abs(np.array(sp) - np.array(sc)))))
    assert worst <= 1e-12
    qn, status = KC.c_ik_nearest_batch(Tp, qs)
    assert np.all(status == 0)
    assert np.max(np.abs(qn - np.array([K.ik_nearest(T, q) for q, T in zip(qs, Tp)]))) <= 1e-12


def _driver_input(qs: np.ndarray, Ts: np.ndarray) -> str:
    return "".join(
        " ".join(float(x).hex() for x in np.concatenate([q, T.ravel()])) + "\n" for q, T in zip(qs, Ts)
    )


def _parse_driver(out: str):
    fk, ik = [], []
    for line in out.splitlines():
        parts = line.split()
        if parts and parts[0] == "fk":
            assert parts[1] == "0"
            fk.append([float.fromhex(x) for x in parts[2:]])
        elif parts and parts[0] == "ik":
            n = int(parts[1])
            ik.append(np.array([float.fromhex(x) for x in parts[2:]]).reshape(max(n, 0), 6))
    return np.array(fk), ik


def test_armhf_build_agrees_with_x86_64_and_python():
    require_tool("arm-linux-gnueabihf-gcc")
    qemu = require_tool("qemu-arm-static")
    qs = shared_vectors(60)
    Ts = K.fk(qs)
    text = _driver_input(qs, Ts)
    outs = {}
    for variant, runner in (("host", []), ("armhf", [qemu])):
        binary = fw_build(variant) / "tests" / "test_kinematics"
        proc = subprocess.run([*runner, str(binary), "--vectors"], input=text, capture_output=True,
                              text=True, timeout=300)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        outs[variant] = _parse_driver(proc.stdout)
    (fk_x86, ik_x86), (fk_arm, ik_arm) = outs["host"], outs["armhf"]
    assert len(ik_x86) == len(ik_arm) == len(qs)
    assert np.max(np.abs(fk_arm - fk_x86)) <= 1e-12
    assert np.max(np.abs(fk_arm - Ts.reshape(-1, 16))) <= 1e-12
    for q, T, a, b in zip(qs, Ts, ik_x86, ik_arm):
        p = np.array(K.ik(T, q))
        assert a.shape == b.shape == p.shape
        assert np.max(np.abs(a - b)) <= 1e-12 and np.max(np.abs(b - p)) <= 1e-12


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**63 - 1))
def test_arbitrary_poses_solved_or_refused_alike(seed):
    """Poses not made by FK (random rotation, position in a 1.4 m box; and elbow-straight
    FK poses pushed radially in or out of reach by 1e-12..1e-6 mm): solved exactly or
    refused with Unreachable — and the C solver gives the same answer."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    n = 200
    R = Rotation.random(n, random_state=rng).as_matrix()
    p = rng.uniform(-700.0, 700.0, (n, 3))
    edge = rng.random(n) < 1 / 3
    q = rng.uniform(LO, HI, (n, 6))
    q[:, 3] = 0.0
    Te = K.fk(q)
    w = Te[:, :3, 3] - K.L3 * Te[:, :3, 0] - [0.0, 0.0, K.L0]
    push = rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-12, -6, n)
    R[edge] = Te[edge, :3, :3]
    p[edge] = (Te[:, :3, 3] + w / np.linalg.norm(w, axis=1)[:, None] * push[:, None])[edge]
    solved = 0
    for i in range(n):
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R[i], p[i]
        try:
            sols = K.ik(T)
        except K.Unreachable as exc:
            with pytest.raises(type(exc)):
                KC.c_ik(T)
            continue
        solved += 1
        dp, dr = pose_errors(K.fk(np.array(sols)), T)
        assert dp.max() <= 1e-9 and dr.max() <= 1e-9
        assert np.max(np.abs(np.array(KC.c_ik(T)) - np.array(sols))) <= 1e-12
    assert solved > 0


# --------------------------------------------------------------------------- errors

def test_status_codes_match_generated_header():
    text = (ROOT / "fw/include/beearm/gen/kinematics_consts.h").read_text()
    codes = {m.group(1): int(m.group(2)) for m in re.finditer(r"(BK_\w+) = (-?\d+)", text)}
    assert codes["BK_OK"] == 0
    for cls in K.ERRORS:
        assert codes[cls.c_name] == cls.code
        assert issubclass(cls, ValueError) and K.error_for_code(cls.code) is cls
    assert issubclass(K.OutsideLimits, K.Unreachable)


@pytest.mark.parametrize("solver", ["python", "c"])
def test_errors(solver):
    ik = K.ik if solver == "python" else KC.c_ik
    q = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    T = K.fk(q)
    far = T.copy()
    far[0, 3] += 1000.0
    with pytest.raises(K.Unreachable) as exc:
        ik(far)
    assert not isinstance(exc.value, K.OutsideLimits)
    # wrist point 400 mm above the shoulder, axis 6 along it: no elbow angle fits
    Tz = np.eye(4)
    Tz[:3, 3] = (K.L3, 0.0, K.L0 + 400.0)
    with pytest.raises(K.Unreachable):
        ik(Tz)
    beyond = q.copy()
    beyond[3] = math.radians(160.0)  # elbow past its 155° limit: both elbow branches are
    with pytest.raises(K.OutsideLimits):
        ik(K.fk(beyond))
    bad = T.copy()
    bad[0, 0] *= 1.001
    for arg in (bad, np.eye(3), np.full((4, 4), np.nan), np.diag([-1.0, 1.0, 1.0, 1.0])):
        with pytest.raises(K.BadArgument):
            ik(arg)
    with pytest.raises(K.BadArgument):
        ik(T, seed=[0.0] * 5)
    with pytest.raises(K.BadArgument):
        ik(T, seed=[0, 0, 0, np.inf, 0, 0])
    with pytest.raises(K.BadArgument):
        (K.ik_nearest if solver == "python" else KC.c_ik_nearest)(T, None)
    with pytest.raises(K.BadArgument):
        K.fk([0.0, np.nan, 0, 0, 0, 0])
    with pytest.raises(K.BadArgument):
        K.fk(np.zeros((2, 5)))


# --------------------------------------------------------------------------- CLI

def test_cli_table3(capsys):
    assert cli.main(["ik", "table3"]) == 0
    out = capsys.readouterr().out
    assert "Python reference" in out and "C firmware" in out
    assert out.count("all ten round trips within") == 2
    rows = [ln for ln in out.splitlines() if re.match(r"\s+9\s+10\.000\s+20\.000\s+-30\.000\s+0\.000", ln)]
    assert len(rows) == 3  # the Table 3 row and both solvers' (exact) pattern 9 results
    assert cli.main(["ik", "table3", "--solver", "python", "--no-seed"]) == 0


@pytest.mark.parametrize("solver", ["python", "c"])
def test_seed_on_the_nearly_straight_boundary_is_kept(solver):
    """θ4 = −1.2674e-6 rad sits at ELBOW_TILT_MAX: whether the pose counts as nearly
    straight is decided on |u| to its rounding, and the solver once moved θ5 (and θ3) by
    2.7e-4 rad along the family although the seed itself is an exact solution (found by
    test_property_round_trip: rng seed 76376, elbow family, vector 202)."""
    q = np.array([1.2348451540524668, -1.2215596548033896, 1.8163343797631759,
                  -1.2673713458549053e-06, 2.0552184108554794, 0.33308317425826584])
    ik = K.ik if solver == "python" else KC.c_ik
    sols = ik(K.fk(q), q)
    assert np.max(np.abs(sols[0] - q)) <= 1e-8
    dp, dr = pose_errors(K.fk(np.array(sols)), K.fk(q))
    assert dp.max() <= 1e-9 and dr.max() <= 1e-9
