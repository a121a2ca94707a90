"""Control law: C (ctypes, libbeearm.so) against the pure-Python integer reference, bit for
bit; the reference against exact arithmetic; the fractional operators' measured accuracy
against (jω)^±q; designs stable after quantisation; no floating point in the control path.

The six-joint closed loop lives in tests/control/test_ctrl_loop.py.
"""

from __future__ import annotations

import math
import re
import subprocess
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from beearm import fixedpoint as fx
from beearm.control import fopid, fracop
from beearm.native import ctrl as cn
from beearm.paths import ROOT

N_VECTORS = 100_000
I32 = st.integers(fx.INT32_MIN, fx.INT32_MAX)
I64 = st.integers(fx.INT64_MIN, fx.INT64_MAX)


def rng(seed: int) -> np.random.Generator:
    return np.random.default_rng(seed)


def spiky(r: np.random.Generator, n: int, lo: int, hi: int) -> np.ndarray:
    """Uniform in [lo, hi] with ~3 % of the entries at the extremes or next to them."""
    v = r.integers(lo, hi, size=n, endpoint=True, dtype=np.int64)
    k = r.random(n) < 0.03
    v[k] = r.choice(np.array([lo, lo + 1, hi - 1, hi, 0, -1, 1], dtype=np.int64), size=k.sum())
    return np.clip(v, lo, hi)


# ---- the reference against exact arithmetic (the model is right, not just equal to C) -

@given(I64, st.integers(1, 62))
def test_round_shr_is_round_half_up(v, s):
    exact = Fraction(v, 1 << s)
    assert fx.round_shr(v, s) == math.floor(exact + Fraction(1, 2))
    assert fx.shr_floor(v, s) == math.floor(exact)


@given(st.integers(-(1 << 61), 1 << 61), st.integers(1, 1 << 61))
def test_div_round_is_round_half_up(n, d):
    assert fx.div_round(n, d) == math.floor(Fraction(n, d) + Fraction(1, 2))


@given(I32, I32)
def test_mul_q16_exact_then_saturated(a, b):
    exact = math.floor(Fraction(a * b, 1 << 16) + Fraction(1, 2))
    assert fx.mul_q16(a, b) == min(max(exact, fx.INT32_MIN), fx.INT32_MAX)


def test_python_and_numpy_forms_agree():
    r = rng(7)
    v = spiky(r, 2000, fx.INT64_MIN, fx.INT64_MAX)
    s = r.integers(1, 63, size=2000)
    want = [fx.round_shr(int(a), int(b)) for a, b in zip(v, s)]
    assert np.array_equal(fx.round_shr(v, s), np.array(want, dtype=np.int64))


# ---- primitives: C == Python on 10^5 random vectors each ----------------------------

def _prim_cases():
    r = rng(1)
    n = N_VECTORS
    i32 = lambda: spiky(r, n, fx.INT32_MIN, fx.INT32_MAX)  # noqa: E731
    i64 = spiky(r, n, fx.INT64_MIN, fx.INT64_MAX)
    return {
        "round_shr": (i64, r.integers(1, 63, size=n), lambda a, b: fx.round_shr(a, b)),
        "shr_floor": (i64, r.integers(0, 63, size=n), lambda a, b: fx.shr_floor(a, b)),
        "sat32": (i64, np.zeros(n, np.int64), lambda a, b: fx.sat32(a)),
        "mul_q16": (i32(), i32(), fx.mul_q16),
        "mul_q30": (i32(), i32(), fx.mul_q30),
        "add_sat32": (i32(), i32(), fx.add_sat32),
        "sub_sat32": (i32(), i32(), fx.sub_sat32),
        "neg_sat32": (i32(), np.zeros(n, np.int64), lambda a, b: fx.neg_sat32(a)),
        "shl_sat32": (i32(), r.integers(0, 32, size=n), lambda a, b: fx.shl_sat32(a, b)),
        "div_round": (spiky(r, n, -(1 << 61), 1 << 61), spiky(r, n, 1, 1 << 61), fx.div_round),
    }


@pytest.mark.parametrize("name", cn.PRIMS)
def test_primitive_bit_exact(name):
    a, b, ref = _prim_cases()[name]
    c_out = cn.prim(cn.PRIMS.index(name), a, b)
    py_out = ref(a, b)
    bad = np.flatnonzero(c_out != py_out)
    assert bad.size == 0, f"{name}: {bad.size} mismatches, first a={a[bad[0]]} b={b[bad[0]]}"


def test_unknown_primitive_is_rejected():
    with pytest.raises(ValueError):
        cn.prim(len(cn.PRIMS), np.zeros(3))


# ---- design: stable after quantisation, validated identically in C and Python --------

def _random_designs(seed: int, count: int) -> list[fracop.FracopCoef]:
    r = rng(seed)
    out = []
    while len(out) < count:
        kind = int(r.choice([fracop.INTEGRAL, fracop.DERIVATIVE]))
        q = float(r.uniform(0.05, 1.95)) if r.random() > 0.1 else 1.0
        ts = float(r.choice([1e-3, 1e-4])) if r.random() < 0.6 else float(r.uniform(1e-4, 2e-3))
        n = int(r.integers(1, fracop.MAX_SECTIONS + 1))
        out.append(fracop.design(q, ts, kind, n_sections=n))
    return out


def test_designs_stable_and_valid_for_many_orders():
    coefs = _random_designs(2, 400)
    coefs += [fracop.design(q, ts, k) for q in np.linspace(0.05, 1.95, 39)
              for ts in (1e-3, 1e-4) for k in (fracop.INTEGRAL, fracop.DERIVATIVE)]
    for c in coefs:
        for i in range(c.n_sections):
            assert abs(c.a1[i]) < fx.ONE_COEF          # pole -a1 inside the unit circle
            assert abs(c.b0[i]) <= fx.ONE_COEF and abs(c.b1[i]) <= fx.ONE_COEF
        assert fopid.validate_coef(c, c.kind) == fopid.OK
        assert cn.lib().bk_fracop_validate(cn.coef_to_c(c), c.kind) == fopid.OK


@pytest.mark.parametrize("bad", [
    dict(q=0.01, ts=1e-3, kind=fracop.INTEGRAL),
    dict(q=2.5, ts=1e-3, kind=fracop.DERIVATIVE),
    dict(q=0.5, ts=1e-3, kind=0),
    dict(q=0.5, ts=0.5, kind=fracop.DERIVATIVE),
    dict(q=0.5, ts=1e-3, kind=fracop.DERIVATIVE, n_sections=9),
    dict(q=0.5, ts=1e-3, kind=fracop.DERIVATIVE, wh=4000.0),
])
def test_design_rejects_bad_arguments(bad):
    with pytest.raises(ValueError):
        fracop.design(**bad)


def test_validation_codes_agree_c_vs_python():
    """Random single-field corruptions of valid parameters: same verdict in C and Python."""
    r = rng(3)
    base = fopid.design(0.7, 1.3, 1e-3, 5.0, 2.0, 0.1, tf=0.005)
    fields = ["kp", "ki", "kd", "d_alpha", "d_source", "i_band", "u_min", "u_max"]
    seen = set()
    for _ in range(600):
        p = fopid.FopidParams(**{k: getattr(base, k) for k in base.__dataclass_fields__})
        p.integral = fracop.FracopCoef(**base.integral.as_dict())
        p.derivative = fracop.FracopCoef(**base.derivative.as_dict())
        target = r.integers(0, 3)
        if target == 0:
            setattr(p, str(r.choice(fields)), int(spiky(r, 1, fx.INT32_MIN, fx.INT32_MAX)[0]))
        else:
            c = p.integral if target == 1 else p.derivative
            name = str(r.choice(["kind", "order", "n_sections", "gain_m", "gain_shift", "b0", "b1", "a1"]))
            if name in ("b0", "b1", "a1"):
                getattr(c, name)[int(r.integers(0, fracop.MAX_SECTIONS))] = int(
                    r.choice([0, fx.ONE_COEF, fx.ONE_COEF + 1, -fx.ONE_COEF, fx.ONE_COEF - 1]))
            else:
                setattr(c, name, int(r.choice([-1, 0, 1, 2, 8, 9, 62, 63, fx.ONE_SIG, 3277, 3276])))
        py = fopid.validate(p)
        seen.add(py)
        assert cn.validate(p) == py
    assert len(seen) >= 8  # the corruptions exercised most reason codes


# ---- fractional operators: C == Python on 10^5 random samples -------------------------

def _operator_inputs(r: np.random.Generator, b: int, t: int) -> np.ndarray:
    """Mix per row: smooth sinusoids, white noise, steps, and full-range spikes (Q16.16)."""
    x = np.empty((b, t), dtype=np.int64)
    k = np.arange(t)
    for i in range(b):
        mode = i % 4
        if mode == 0:
            amp, w = r.uniform(0.01, 100.0), r.uniform(0.001, 1.0)
            x[i] = np.round(amp * np.sin(w * k) * fx.ONE_SIG)
        elif mode == 1:
            x[i] = r.integers(-(1 << 22), 1 << 22, size=t)
        elif mode == 2:
            x[i] = np.where(k >= r.integers(0, t), r.integers(-(1 << 23), 1 << 23), 0)
        else:
            x[i] = spiky(r, t, fx.INT32_MIN, fx.INT32_MAX)
    return x


def test_fracop_bit_exact_random():
    r = rng(4)
    b, t = 1000, N_VECTORS // 1000
    coefs = _random_designs(5, b)
    x = _operator_inputs(r, b, t)
    block = r.integers(-1, 2, size=(b, t))
    c_out = cn.fracop_run(coefs, x, block)
    py_out = fracop.run(coefs, x, block)
    bad = np.argwhere(c_out != py_out)
    assert bad.size == 0, f"{len(bad)} mismatches, first at (op, t) = {tuple(bad[0])}"


def test_fracop_bit_exact_long_runs():
    """Few operators, many samples: states deep into their range (slow poles, integrator)."""
    r = rng(6)
    coefs = [fracop.design(q, 1e-3, k) for q in (0.05, 0.5, 1.5, 1.95)
             for k in (fracop.INTEGRAL, fracop.DERIVATIVE)]
    x = _operator_inputs(r, len(coefs), 5_000)
    assert np.array_equal(cn.fracop_run(coefs, x), fracop.run(coefs, x))


# ---- accuracy of the integer operators vs (jω)^±q ----------------------------------

def _doc_table() -> dict[tuple[float, int], tuple[float, float]]:
    text = (ROOT / "docs" / "control.md").read_text()
    m = re.search(r"<!-- fracop-accuracy:begin -->(.*?)<!-- fracop-accuracy:end -->", text, re.S)
    assert m, "docs/control.md lacks the fracop accuracy table (run: beearm fracop table --write)"
    rows = {}
    for line in m.group(1).splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 5 and re.fullmatch(r"\d\.\d", cells[0]):
            q = float(cells[0])
            rows[(q, fracop.INTEGRAL)] = (float(cells[1]), float(cells[2]))
            rows[(q, fracop.DERIVATIVE)] = (float(cells[3]), float(cells[4]))
    return rows


def test_fracop_accuracy_table_within_bounds_and_documented():
    rows = fracop.accuracy_table(ts=1e-3, runner=cn.fracop_run)
    doc = _doc_table()
    assert len(rows) == 38
    for q, kind, db, deg in rows:
        lim_db, lim_deg = fracop.ACCURACY_BOUND
        assert db <= lim_db and deg <= lim_deg, f"q={q} kind={kind}: {db:.3f} dB {deg:.2f} deg"
        d_db, d_deg = doc[(q, kind)]
        assert abs(d_db - db) <= 0.011 and abs(d_deg - deg) <= 0.011, (
            f"docs/control.md table stale at q={q} kind={kind} (beearm fracop table --write)")


def test_measured_response_matches_linear_model_and_python_runner():
    """The sinusoid fit measures what the quantised linear model predicts (so the table
    measures the operator, not the fit), and the pure-Python operator gives the same."""
    coef = fracop.design(0.6, 1e-3, fracop.INTEGRAL)
    for w in (3.0, 60.0):
        h_c = fracop.measure_response(coef, w, cn.fracop_run)
        model = complex(fracop.response(coef, [w])[0])
        assert abs(h_c / model - 1) < 2e-3
    h_py = fracop.measure_response(coef, 60.0)
    assert h_py == fracop.measure_response(coef, 60.0, cn.fracop_run)


def test_accuracy_at_100us():
    """Ts = 0.1 ms is usable: same bounds on a coarse grid."""
    rows = fracop.accuracy_table(ts=1e-4, runner=cn.fracop_run, orders=[0.1, 0.5, 1.0, 1.5, 1.9],
                                 freqs=np.geomspace(1.0, 100.0, 5))
    for q, kind, db, deg in rows:
        assert db <= 1.0 and deg <= 5.0, (q, kind, db, deg)


# ---- FOPID controller: C == Python on 10^5 random samples ----------------------------

def _random_params(r: np.random.Generator, count: int) -> list[fopid.FopidParams]:
    ps = []
    for i in range(count):
        ts = float(r.choice([1e-3, 1e-4]))
        integer = i % 5 == 0
        lam = 1.0 if integer else float(r.uniform(0.05, 1.95))
        mu = 1.0 if integer else float(r.uniform(0.05, 1.95))
        p = fopid.design(lam, mu, ts, kp=float(r.uniform(0, 50)), ki=float(r.uniform(0, 50)),
                         kd=float(r.uniform(0, 2)), tf=float(r.choice([0.0, r.uniform(1e-4, 0.05)])),
                         d_on_measurement=bool(r.integers(0, 2)), u_limit=float(r.uniform(0.05, 1.0)),
                         n_sections=int(r.integers(1, fracop.MAX_SECTIONS + 1)))
        if r.random() < 0.2:   # asymmetric limits
            p.u_min = int(r.integers(-fx.DUTY_FULL, p.u_max))
        ps.append(p)
    return ps


def test_fopid_bit_exact_random():
    r = rng(8)
    b, t = 1000, N_VECTORS // 1000
    ps = _random_params(r, b)
    target = _operator_inputs(r, b, t) // 64
    measured = _operator_inputs(r, b, t) // 64
    target[::7] = spiky(r, t, fx.INT32_MIN, fx.INT32_MAX)  # some rows full range
    gains = np.stack([spiky(r, b * t, -(1 << 22), 1 << 22).reshape(b, t) for _ in range(3)], axis=-1)
    gains[::3] = np.abs(gains[::3]) >> 4                     # plausible scheduled gains
    wild = np.arange(1, b, 11)                               # some rows: full-range gains
    gains[wild] = spiky(r, len(wild) * t * 3, fx.INT32_MIN, fx.INT32_MAX).reshape(len(wild), t, 3)
    c_u = cn.fopid_run(ps, target, measured, gains)
    py_u = fopid.run(ps, target, measured, gains)
    bad = np.argwhere(c_u != py_u)
    assert bad.size == 0, f"{len(bad)} mismatches, first at (ctrl, t) = {tuple(bad[0])}"
    # the sample covered saturation, both anti-windup directions and free running
    assert (c_u == np.array([p.u_max for p in ps])[:, None]).any()
    assert (c_u == np.array([p.u_min for p in ps])[:, None]).any()


def test_fopid_design_rejects_bad_arguments():
    with pytest.raises(ValueError):
        fopid.design(0.5, 0.5, 1e-3, kp=-1, ki=0, kd=0)
    with pytest.raises(ValueError):
        fopid.design(0.5, 0.5, 1e-3, kp=1, ki=0, kd=0, u_limit=1.5)
    with pytest.raises(ValueError):
        fopid.design(0.5, 0.5, 1e-3, kp=1, ki=0, kd=0, tf=-1)
    bad = fopid.pid(1e-3, 1, 1, 1)
    bad.u_min = bad.u_max
    with pytest.raises(ValueError, match="E_LIMITS"):
        cn.FopidBank([bad])


# ---- no floating point in the control path ------------------------------------------

CONTROL_SOURCES = ["fracop.c", "fopid.c", "ctrl.c"]
# Integer run-time helpers a soft-float AArch32 build may call; anything else (every
# __aeabi_f*/d* float helper, libm) means floating point crept into the control path.
INTEGER_HELPERS = {"__aeabi_ldivmod", "__aeabi_uldivmod", "__aeabi_idiv", "__aeabi_uidiv",
                   "__aeabi_idivmod", "__aeabi_uidivmod", "__aeabi_llsl", "__aeabi_llsr",
                   "__aeabi_lasr", "__aeabi_lmul", "memset", "memcpy"}


@pytest.mark.parametrize("name", CONTROL_SOURCES)
def test_control_path_has_no_floating_point(name, tmp_path):
    """Compiled soft-float with -mgeneral-regs-only, the control sources may reference only
    integer helpers and other bk_* functions: float arithmetic would show up as an
    undefined __aeabi_f*/__aeabi_d* helper (nm), float registers are not allowed."""
    from support import require_tool

    cc = require_tool("arm-none-eabi-gcc")
    nm = require_tool("arm-none-eabi-nm")
    src = ROOT / "fw" / "src" / name
    assert src.exists(), f"{src} missing"
    obj = tmp_path / (name + ".o")
    proc = subprocess.run(
        [cc, "-std=c11", "-O2", "-mcpu=cortex-a9", "-mfloat-abi=soft", "-mgeneral-regs-only",
         "-ffreestanding", "-Wall", "-Wextra", "-Werror", "-I", str(ROOT / "fw" / "include"),
         "-c", str(src), "-o", str(obj)], capture_output=True, text=True)
    assert proc.returncode == 0, f"{name}:\n{proc.stderr}"
    undefined = subprocess.run([nm, "-u", str(obj)], capture_output=True, text=True,
                               check=True).stdout.split()
    foreign = [s for s in undefined if s != "U" and not s.startswith("bk_") and s not in INTEGER_HELPERS]
    assert not foreign, f"{name} references non-integer helpers: {foreign}"
