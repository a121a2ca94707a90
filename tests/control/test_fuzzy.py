"""TS fuzzy gain scheduler: C (fw/src/fuzzy.c via ctypes) against the Python reference
(beearm.control.fuzzy) bit for bit on random vectors and random valid schedulers; the reference
against eq. 7–8 in double precision; the validation rules (hypothesis) with C and Python
giving the same verdict; at most two active sets per input; fallback; convexity."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beearm import tables as T
from beearm.control import fuzzy as fz
from beearm.native import fuzzy as fc

ONE = fz.ONE


def random_sets(rng: np.random.Generator) -> tuple[list[int], list[int]]:
    """A random valid set of 7 MFs (rejection sampling with the reference as oracle)."""
    while True:
        gaps = rng.uniform(0.5, 1.5, 6)
        c = np.concatenate([[0.0], np.cumsum(gaps)])
        c = -1.0 + 2.0 * c / c[-1]
        c[0] += rng.uniform(0, 0.1)
        c[-1] -= rng.uniform(0, 0.1)
        g = np.diff(c)
        near = np.minimum(np.concatenate([[g[0]], g]), np.concatenate([g, [g[-1]]]))
        w = near * rng.uniform(0.55, 1.0, 7)
        ci = [fz.fx.to_q30(x) for x in c]
        wi = [fz.fx.to_q30(x) for x in w]
        try:
            fz._validate_sets(ci, wi, "t", "")
            return ci, wi
        except fz.FuzzyError:
            continue


def random_fuzzy(rng: np.random.Generator, density: float = 1.0) -> fz.Fuzzy:
    ce, we = random_sets(rng)
    cd, wd = random_sets(rng)
    rules = {}
    for i in range(fz.N_SETS):
        for j in range(fz.N_SETS):
            if rng.random() < density:
                rules[(i, j)] = tuple(int(v) for v in rng.integers(0, 1 << 31, 3))
    if not rules:
        rules[(3, 3)] = (1, 2, 3)
    f = fz.Fuzzy(
        scale_e=int(rng.integers(1 << 14, 1 << 20)), scale_de=int(rng.integers(1 << 12, 1 << 18)),
        c_e=ce, w_e=we, c_de=cd, w_de=wd, rules=rules,
        fallback=tuple(int(v) for v in rng.integers(0, 1 << 31, 3)),
    )
    return fz.validate(f)


def vectors(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Mix: full int32 range (saturation), in-range signals, and small signals near 0."""
    parts_e, parts_d = [], []
    for lo, hi in ((-(1 << 31), 1 << 31), (-(1 << 18), 1 << 18), (-(1 << 12), 1 << 12)):
        parts_e.append(rng.integers(lo, hi, n // 3))
        parts_d.append(rng.integers(lo, hi, n // 3))
    return np.concatenate(parts_e).astype(np.int32), np.concatenate(parts_d).astype(np.int32)


def test_c_matches_reference_bit_for_bit():
    """≥ 10⁵ random vectors per scheduler, over dense, sparse and default schedulers."""
    rng = np.random.default_rng(20261213)
    total = 0
    schedulers = [random_fuzzy(rng, d) for d in (1.0, 0.5, 0.15, 0.03)]
    schedulers.append(T.parse(T.default_image("fopid")).fuzzy(0))
    for f in schedulers:
        fz.validate(f)
        nat = fc.NativeFuzzy(f)
        assert nat.status == 0
        e, de = vectors(rng, 120_000)
        got, want = nat.schedule(e, de), fz.schedule(f, e, de)
        bad = np.flatnonzero((got != want).any(axis=1))
        assert bad.size == 0, f"first mismatch e={e[bad[0]]} de={de[bad[0]]}: C {got[bad[0]]} ref {want[bad[0]]}"
        total += e.size
    assert total >= 5 * 10**5


def test_scalar_path_matches_vectorised():
    rng = np.random.default_rng(17)
    for d in (1.0, 0.2):
        f = random_fuzzy(rng, d)
        e, de = vectors(rng, 6000)
        vec = fz.schedule(f, e, de)
        one = np.array([fz.schedule_one(f, int(a), int(b)) for a, b in zip(e, de)])
        assert np.array_equal(vec, one)


def test_breakpoints_bit_for_bit():
    """Inputs exactly at, and one LSB either side of, every centre and support edge."""
    rng = np.random.default_rng(7)
    f = random_fuzzy(rng, 0.6)
    f.scale_e = f.scale_de = 4  # normalised x == raw signal (x = round(v·4/4))
    pts = []
    for c, w in zip(f.c_e + f.c_de, f.w_e + f.w_de):
        for p in (c, c - w, c + w):
            pts += [p - 1, p, p + 1]
    pts = np.clip(np.array(pts + [-ONE, ONE]), -(1 << 31), (1 << 31) - 1)
    e, de = np.meshgrid(pts, pts)
    e, de = e.ravel().astype(np.int32), de.ravel().astype(np.int32)
    assert np.array_equal(fc.NativeFuzzy(f).schedule(e, de), fz.schedule(f, e, de))


def test_normalise_matches():
    rng = np.random.default_rng(3)
    L = fc.lib()
    v = rng.integers(-(1 << 31), 1 << 31, 2000)
    k = rng.integers(1, 1 << 31, 2000)
    got = [L.bk_fuzzy_normalise(int(a), int(b)) for a, b in zip(v, k)]
    want = [int(fz.normalise(np.array([a]), int(b))[0]) for a, b in zip(v, k)]
    assert got == want


def test_reference_close_to_real_eq_7_8():
    """Integer pipeline vs eq. 7–8 in double precision: within 1 LSB + max K·2^-28/Σα
    (the bound documented in beearm.control.fuzzy)."""
    rng = np.random.default_rng(11)
    for _ in range(3):
        f = random_fuzzy(rng, 0.7)
        e, de = vectors(rng, 3000)
        got = fz.schedule(f, e, de)
        for k in range(e.size):
            res = fz.schedule_real(f, int(e[k]), int(de[k]))
            if res is None:
                assert tuple(got[k]) == f.fallback
                continue
            ref, den = res
            kmax = max(max(v) for v in f.rules.values())
            for g in range(3):
                assert abs(got[k, g] - ref[g]) <= 1.0 + kmax * 2**-28 / den, (k, g, got[k], ref, den)


def test_at_most_two_sets_active_and_covered():
    rng = np.random.default_rng(5)
    for _ in range(20):
        c, w = random_sets(rng)
        r = [(1 << fz.RECIP_SHIFT) // wi for wi in w]
        for x in rng.integers(-ONE, ONE + 1, 400):
            mus = [fz.mu_scalar(int(x), c[i], w[i], r[i]) for i in range(7)]
            active = [i for i, m in enumerate(mus) if m > 0]
            assert 1 <= len(active) <= 2 and (len(active) == 1 or active[1] == active[0] + 1)
            assert sum(mus) >= fz.COVER_MIN - 8


def test_fallback_and_convexity():
    rng = np.random.default_rng(9)
    f = random_fuzzy(rng, 0.1)
    e, de = vectors(rng, 30_000)
    out = fc.NativeFuzzy(f).schedule(e, de)
    cons = np.array(list(f.rules.values()))
    fb = np.array(f.fallback)
    is_fb = (out == fb).all(axis=1)
    # never above the largest consequent (β truncated: Σβ ≤ 2^30); below the smallest by
    # at most the truncation bias
    tol = 2 + cons.max() * 2.0**-28
    inside = ((out >= cons.min(axis=0) - tol) & (out <= cons.max(axis=0))).all(axis=1)
    assert (is_fb | inside).all()
    assert is_fb.any() and (~is_fb).any(), "the sparse rule base should both fire and miss"


# ---- validation rules: hypothesis, C and Python agree -----------------------------------

_q30 = st.integers(-ONE - (ONE >> 3), ONE + (ONE >> 3))


@st.composite
def perturbed_fuzzy(draw):
    """A valid scheduler with a few random fields replaced (often invalid)."""
    seed = draw(st.integers(0, 2**32 - 1))
    f = random_fuzzy(np.random.default_rng(seed), 0.3)
    for _ in range(draw(st.integers(0, 3))):
        what = draw(st.sampled_from(["c_e", "w_e", "c_de", "w_de", "scale_e", "rule", "fallback"]))
        if what in ("c_e", "c_de"):
            getattr(f, what)[draw(st.integers(0, 6))] = draw(_q30)
        elif what in ("w_e", "w_de"):
            getattr(f, what)[draw(st.integers(0, 6))] = draw(st.integers(-10, ONE + 10))
        elif what == "scale_e":
            f.scale_e = draw(st.integers(-5, 5))
        elif what == "rule" and f.rules:
            key = sorted(f.rules)[draw(st.integers(0, len(f.rules) - 1))]
            f.rules[key] = (draw(st.integers(-(1 << 31), (1 << 31) - 1)), 0, 0)
        else:
            f.fallback = (draw(st.integers(-3, 3)), 0, 0)
    return f


def _py_reason(f: fz.Fuzzy) -> str:
    try:
        fz.validate(f)
        return "OK"
    except fz.FuzzyError as exc:
        return exc.reason


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(perturbed_fuzzy())
def test_validation_c_and_python_agree(f):
    reason = _py_reason(f)
    assert fc.init_status(fc.params_of(f)) == T.REASON_CODE[reason]


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=7, max_size=7, unique=True),
       st.lists(st.floats(1 / 64, 1), min_size=7, max_size=7))
def test_valid_sets_satisfy_the_documented_rules(cs, ws):
    """Whatever passes validation really is ordered, overlapping, 2-active and covering."""
    c = [fz.fx.to_q30(x) for x in sorted(cs)]
    w = [fz.fx.to_q30(x) for x in ws]
    try:
        r = fz._validate_sets(c, w, "p", "")
    except fz.FuzzyError as exc:
        assert exc.reason in {"MF_ORDER", "MF_NO_OVERLAP", "MF_OVERLAP3", "MF_COVERAGE", "MF_WIDTH_RANGE"}
        return
    lo = [ci - wi for ci, wi in zip(c, w)]
    hi = [ci + wi for ci, wi in zip(c, w)]
    assert all(c[i] < c[i + 1] and lo[i] < lo[i + 1] and hi[i] < hi[i + 1] and hi[i] > lo[i + 1] for i in range(6))
    assert all(hi[i] <= lo[i + 2] for i in range(5))
    xs = np.linspace(-ONE, ONE, 997).astype(np.int64)
    assert all(sum(fz.mu_scalar(int(x), c[i], w[i], r[i]) for i in range(7)) >= fz.COVER_MIN - 8 for x in xs)


@pytest.mark.parametrize("reason,mutate", [
    ("MF_CENTRE_RANGE", lambda f: f.c_e.__setitem__(0, -ONE - 1)),
    ("MF_WIDTH_RANGE", lambda f: f.w_de.__setitem__(4, fz.W_MIN - 1)),
    ("MF_ORDER", lambda f: f.c_de.__setitem__(4, f.c_de[3])),
    ("SCALE_RANGE", lambda f: setattr(f, "scale_de", 0)),
    ("RULE_EMPTY", lambda f: f.rules.clear()),
    ("GAIN_RANGE", lambda f: setattr(f, "fallback", (0, -1, 0))),
])
def test_each_reason_in_both(reason, mutate):
    f = random_fuzzy(np.random.default_rng(1), 0.5)
    mutate(f)
    assert _py_reason(f) == reason
    assert fc.init_status(fc.params_of(f)) == T.REASON_CODE[reason]


# ---- no floating point (the scheduler runs every tick; the parser at load time) -------

_INT_HELPERS = {"__aeabi_uldivmod", "__aeabi_ldivmod", "__aeabi_uidiv", "__aeabi_uidivmod",
                "__aeabi_idiv", "__aeabi_idivmod", "__aeabi_llsl", "__aeabi_llsr", "__aeabi_lasr",
                "__aeabi_lmul", "memset", "memcpy", "memcmp"}


@pytest.mark.parametrize("name", ["fuzzy.c", "tables.c"])
def test_no_floating_point(name, tmp_path):
    """Soft-float, -mgeneral-regs-only Cortex-A9 build: only integer helpers and bk_*."""
    import subprocess

    from support import ROOT, require_tool

    cc, nm = require_tool("arm-none-eabi-gcc"), require_tool("arm-none-eabi-nm")
    obj = tmp_path / "x.o"
    proc = subprocess.run(
        [cc, "-std=c11", "-O2", "-mcpu=cortex-a9", "-mfloat-abi=soft", "-mgeneral-regs-only",
         "-ffreestanding", "-Wall", "-Wextra", "-Werror", "-I", str(ROOT / "fw" / "include"),
         "-c", str(ROOT / "fw" / "src" / name), "-o", str(obj)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    undef = subprocess.run([nm, "-u", str(obj)], capture_output=True, text=True, check=True).stdout.split()
    foreign = [s for s in undef if s != "U" and not s.startswith("bk_") and s not in _INT_HELPERS]
    assert not foreign, f"{name} references {foreign}"
