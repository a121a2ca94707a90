"""Fractional operators s^q: design (double precision → quantised) and the bit-exact
integer reference of ``fw/src/fracop.c``.

Math
----
For q ∈ [0.05, 1.95] (λ of the integral D^-λ, μ of the derivative D^μ, paper eq. 12)

    D^μ  ≈ K · BDF2 ∘ H_f,     f = μ − 1,   BDF2   = (3 − 4z⁻¹ + z⁻²) / (2Ts)
    D^-λ ≈ K · TUSTIN ∘ H_f,   f = 1 − λ,   TUSTIN = (Ts/2)(1 + z⁻¹)/(1 − z⁻¹)

so |f| ≤ 0.95 and the integer part carries the operator's DC behaviour exactly: D^-λ keeps a
true integrator (zero steady-state error, like the ideal s^-λ), D^μ a true zero at DC.
H_f(s) = Π_k (s + ωz_k)/(s + ωp_k) is Oustaloup's approximation of s^f on [ωb, ωh]:

    ωz_k = ωb (ωh/ωb)^((2k − 1 − f)/(2N)),   ωp_k = ωb (ωh/ωb)^((2k − 1 + f)/(2N)),  k = 1..N

Each pair is discretised by the bilinear transform (c = 2/Ts)

    b0 = (c + ωz)/(c + ωp),  b1 = (ωz − c)/(c + ωp),  a1 = (ωp − c)/(c + ωp)

and, when ωz > ωp (DC gain ωz/ωp > 1), its numerator is scaled by ωp/ωz: every section has
peak gain 1 (|H| is monotone between DC and Nyquist), so signals inside the cascade never
grow past the input's spectrum peak and |b0|, |b1| ≤ 1, |a1| < 1 fit Q2.30.  K is then fixed
on the *quantised* discrete response so that the magnitude error over the match band
(default [1, 100] rad/s) is centred; K with 1/(2Ts) (or Ts/2) and the format change is the
single gain ``m · 2^-shift``.  BDF2 rather than the backward difference: at Ts = 1 ms the
backward difference alone lags 2.9° at 100 rad/s; BDF2's error there is < 0.02°.

Defaults: ωb = 0.05 rad/s, ωh = 2/Ts (kept below Nyquist π/Ts), and one section per
1.2 decades of band, N = ceil(log10(ωh/ωb)/1.2): N = 4 at Ts = 1 ms, 5 at 0.1 ms — the
fewest that meet ±1 dB / ±5° on [1, 100] rad/s with margin (measured, docs/control.md;
N = 4 at 0.1 ms misses by 1°), because every section costs ~27 instructions per sample
and there are two operators per joint.  ωb = 0.05 rather than 0.1: with ωb = 0.1 the Oustaloup band-edge phase
droop at 1 rad/s for |f| = 0.9 is 5.1°, just outside the ±5° target (docs/control.md).

Units and limits: input x in Q16.16 joint units; output Q16.16 in joint units · s^-q.
Section states are Q8.24 (inputs beyond ±128 saturate); outputs saturate to Q16.16.
See ``fw/src/fracop.c`` for the per-sample integer recipe (mirrored in ``step``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from beearm import fixedpoint as fx

MAX_SECTIONS = 8
ORDER_MIN, ORDER_MAX = 0.05, 1.95
ORDER_MIN_Q16, ORDER_MAX_Q16 = 3277, 127795   # BK_ORDER_MIN/MAX in fopid.h
INTEGRAL, DERIVATIVE = -1, 1
SHIFT_MIN, SHIFT_MAX = 1, 62
SECTIONS_PER_DECADE = 1 / 1.2
DEFAULT_SECTIONS = 4     # default_sections(1e-3); kept for callers that want one number
DEFAULT_WB = 0.05
# Accuracy target over [1, 100] rad/s at Ts = 1 ms (|dB|, |deg|); every q on the grid
# 0.1..1.9 meets it (docs/control.md has the measured table).
ACCURACY_BOUND = (1.0, 5.0)
ACC_MAX = fx.INT32_MAX * (1 << (fx.INTEG_FRAC - fx.SIG_FRAC))


@dataclass
class FracopCoef:
    """One operator's quantised coefficients (mirrors ``bk_fracop_coef_t``)."""

    kind: int
    order: int                      # Q16.16
    n_sections: int
    gain_m: int
    gain_shift: int
    b0: list[int] = field(default_factory=lambda: [0] * MAX_SECTIONS)
    b1: list[int] = field(default_factory=lambda: [0] * MAX_SECTIONS)
    a1: list[int] = field(default_factory=lambda: [0] * MAX_SECTIONS)
    # design record (host only, not in the table)
    ts: float = 0.0
    band: tuple[float, float] = (0.0, 0.0)

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in ("kind", "order", "n_sections", "gain_m",
                                              "gain_shift", "b0", "b1", "a1")}


def oustaloup(f: float, wb: float, wh: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Zero and pole frequencies (rad/s) of Oustaloup's N-pair approximation of s^f."""
    k = np.arange(1, n + 1)
    r = wh / wb
    return wb * r ** ((2 * k - 1 - f) / (2 * n)), wb * r ** ((2 * k - 1 + f) / (2 * n))


def _split_gain(g: float) -> tuple[int, int]:
    """g = m · 2^-shift with m ∈ [2^30, 2^31) (31 significant bits)."""
    if not (g > 0 and math.isfinite(g)):
        raise ValueError(f"operator gain {g!r} must be positive and finite")
    shift = 30 - math.floor(math.log2(g))
    m = int(math.floor(g * 2.0 ** shift + 0.5))
    if m >= 1 << 31:
        shift -= 1
        m = int(math.floor(g * 2.0 ** shift + 0.5))
    if not (SHIFT_MIN <= shift <= SHIFT_MAX):
        raise ValueError(f"operator gain {g:.3g} needs shift {shift}, outside "
                         f"[{SHIFT_MIN}, {SHIFT_MAX}]")
    return m, shift


def default_sections(ts: float, wb: float = DEFAULT_WB, wh: float | None = None) -> int:
    """N = ceil(decades of [wb, wh] / 1.2), within 1..MAX_SECTIONS."""
    wh = 2.0 / ts if wh is None else wh
    return max(1, min(MAX_SECTIONS, math.ceil(math.log10(wh / wb) * SECTIONS_PER_DECADE - 1e-9)))


# Finished designs by their arguments: a table's six joints share λ and μ, so a tuning
# candidate asked for the same two designs six times each (≈ 0.11 ms apiece).  Only
# successful designs are kept; each call gets its own copy (the lists are mutable).
_DESIGNS: dict[tuple, FracopCoef] = {}
_DESIGNS_MAX = 4096


def design(q: float, ts: float, kind: int, n_sections: int | None = None,
           wb: float = DEFAULT_WB, wh: float | None = None,
           match_band: tuple[float, float] = (1.0, 100.0)) -> FracopCoef:
    """Quantised coefficients of D^q (kind=DERIVATIVE) or D^-q (kind=INTEGRAL).

    ``q`` is the order (μ or λ, > 0); it is first quantised to Q16.16 and the design uses
    that value, so the table's ``order`` field is exactly what was realised.  Raises
    ValueError on bad arguments; asserts every quantised section is stable."""
    key = (q, ts, kind, n_sections, wb, wh, tuple(match_band))
    c = _DESIGNS.get(key)
    if c is None:
        c = _design(q, ts, kind, n_sections, wb, wh, match_band)
        if len(_DESIGNS) >= _DESIGNS_MAX:
            _DESIGNS.clear()
        _DESIGNS[key] = c
    return FracopCoef(c.kind, c.order, c.n_sections, c.gain_m, c.gain_shift, list(c.b0), list(c.b1), list(c.a1),
                      c.ts, c.band)


def _design(q, ts, kind, n_sections, wb, wh, match_band) -> FracopCoef:
    if kind not in (INTEGRAL, DERIVATIVE):
        raise ValueError(f"kind must be INTEGRAL (-1) or DERIVATIVE (+1), not {kind!r}")
    if not (ORDER_MIN <= q <= ORDER_MAX):
        raise ValueError(f"order {q!r} outside [{ORDER_MIN}, {ORDER_MAX}]")
    if not (1e-5 <= ts <= 0.01):
        raise ValueError(f"sample period {ts!r} s outside [1e-5, 0.01]")
    wh = 2.0 / ts if wh is None else wh
    if not (0 < wb < wh < math.pi / ts):
        raise ValueError(f"band [{wb}, {wh}] rad/s must satisfy 0 < wb < wh < pi/Ts")
    if n_sections is None:
        n_sections = default_sections(ts, wb, wh)
    if not (0 <= n_sections <= MAX_SECTIONS):
        raise ValueError(f"n_sections {n_sections} outside 0..{MAX_SECTIONS}")
    order = min(max(fx.to_q16(q), ORDER_MIN_Q16), ORDER_MAX_Q16)
    qv = order / fx.ONE_SIG
    f = (qv - 1.0) if kind == DERIVATIVE else (1.0 - qv)
    if order == fx.ONE_SIG:
        n_sections = 0
    elif n_sections == 0:
        raise ValueError("a fractional order needs at least one section")
    c = 2.0 / ts
    b0 = [0] * MAX_SECTIONS
    b1 = [0] * MAX_SECTIONS
    a1 = [0] * MAX_SECTIONS
    if n_sections:
        wz, wp = oustaloup(f, wb, wh, n_sections)
        for i, (z, p) in enumerate(zip(wz, wp)):
            scale = p / z if z > p else 1.0
            b0[i] = fx.to_q30(scale * (c + z) / (c + p))
            b1[i] = fx.to_q30(scale * (z - c) / (c + p))
            a1[i] = fx.to_q30((p - c) / (c + p))
            assert abs(b0[i]) <= fx.ONE_COEF and abs(b1[i]) <= fx.ONE_COEF
            # Stability after quantisation: the pole -a1 strictly inside the unit circle.
            assert abs(a1[i]) < fx.ONE_COEF, f"section {i} unstable after quantisation"
    coef = FracopCoef(kind, order, n_sections, 1, 1, b0, b1, a1, ts, (wb, wh))
    # K: centre the magnitude error of the quantised realisation over match_band.
    w = np.geomspace(match_band[0], match_band[1], 64)
    ratio = np.abs(response(coef, w, k=1.0)) / w ** (kind * qv)
    # Integer orders keep K = 1: the PID's textbook Tustin integrator / BDF2 derivative.
    k = 1.0 / math.sqrt(ratio.min() * ratio.max()) if n_sections else 1.0
    if kind == DERIVATIVE:
        g = k / (2.0 * ts) * 2.0 ** (fx.SIG_FRAC - fx.SEC_FRAC)
    else:
        g = k * ts / 2.0 * 2.0 ** (fx.INTEG_FRAC - fx.SEC_FRAC)
    coef.gain_m, coef.gain_shift = _split_gain(g)
    return coef


def effective_k(coef: FracopCoef) -> float:
    """The K the quantised (m, shift) realises."""
    g = coef.gain_m * 2.0 ** -coef.gain_shift
    if coef.kind == DERIVATIVE:
        return g * 2.0 * coef.ts / 2.0 ** (fx.SIG_FRAC - fx.SEC_FRAC)
    return g * 2.0 / coef.ts / 2.0 ** (fx.INTEG_FRAC - fx.SEC_FRAC)


def response(coef: FracopCoef, w, k: float | None = None) -> np.ndarray:
    """Frequency response of the quantised linear realisation at w (rad/s) — the model
    of the integer operator without rounding noise (``measure_response`` measures that)."""
    w = np.asarray(w, dtype=float)
    ts = coef.ts
    zi = np.exp(-1j * w * ts)
    h = np.ones_like(zi)
    for i in range(coef.n_sections):
        b0, b1, a1 = (v / fx.ONE_COEF for v in (coef.b0[i], coef.b1[i], coef.a1[i]))
        h *= (b0 + b1 * zi) / (1 + a1 * zi)
    if coef.kind == DERIVATIVE:
        h *= (3 - 4 * zi + zi ** 2) / (2 * ts)
    else:
        h *= ts / 2 * (1 + zi) / (1 - zi)
    return h * (effective_k(coef) if k is None else k)


# ---- the integer reference (vectorised over a batch of independent operators) --------

@dataclass
class FracopState:
    """States of B operators (mirrors ``bk_fracop_state_t``), int64 arrays."""

    z: np.ndarray      # (B, MAX_SECTIONS + 1)
    r: np.ndarray      # (B, MAX_SECTIONS)
    v2: np.ndarray     # (B,)
    acc: np.ndarray    # (B,)

    @classmethod
    def zeros(cls, batch: int) -> "FracopState":
        z = np.zeros
        return cls(z((batch, MAX_SECTIONS + 1), np.int64), z((batch, MAX_SECTIONS), np.int64),
                   z(batch, np.int64), z(batch, np.int64))


@dataclass
class CoefArrays:
    """B operators' coefficients as int64 arrays (rows = operators)."""

    kind: np.ndarray
    n: np.ndarray
    m: np.ndarray
    shift: np.ndarray
    b0: np.ndarray
    b1: np.ndarray
    a1: np.ndarray

    @classmethod
    def of(cls, coefs: list[FracopCoef]) -> "CoefArrays":
        a = lambda xs: np.array(xs, dtype=np.int64)  # noqa: E731
        return cls(a([c.kind for c in coefs]), a([c.n_sections for c in coefs]),
                   a([c.gain_m for c in coefs]), a([c.gain_shift for c in coefs]),
                   a([c.b0 for c in coefs]), a([c.b1 for c in coefs]), a([c.a1 for c in coefs]))


def _round_shr_var(v: np.ndarray, s: np.ndarray) -> np.ndarray:
    """round_shr with a per-element shift (1..62)."""
    return (v >> s) + ((v >> (s - 1)) & 1)


def step(st: FracopState, c: CoefArrays, x: np.ndarray, block: np.ndarray) -> np.ndarray:
    """One sample of B operators: x (B,) Q16.16 → (B,) Q16.16; updates st in place."""
    v = fx.shl_sat32(np.asarray(x, dtype=np.int64), fx.SEC_FRAC - fx.SIG_FRAC)
    n_max = int(c.n.max(initial=0))
    uniform = bool((c.n == n_max).all())
    half = 1 << (fx.COEF_FRAC - 1)
    for i in range(n_max):
        acc = c.b0[:, i] * v + c.b1[:, i] * st.z[:, i] - c.a1[:, i] * st.z[:, i + 1] + st.r[:, i]
        y = (acc >> fx.COEF_FRAC) + ((acc >> (fx.COEF_FRAC - 1)) & 1)      # round half up
        ys = np.minimum(np.maximum(y, fx.INT32_MIN), fx.INT32_MAX)
        r = acc - (y << fx.COEF_FRAC)          # in [-2^29, 2^29) (no overflow: |y| < 2^33)
        r = np.where(ys == y, r, 0)
        if uniform:
            st.r[:, i] = r
            st.z[:, i] = v
            v = ys
        else:
            on = i < c.n
            st.r[:, i] = np.where(on, r, st.r[:, i])
            st.z[:, i] = np.where(on, v, st.z[:, i])
            v = np.where(on, ys, v)
    del half
    if uniform:
        v1 = st.z[:, n_max].copy()
        st.z[:, n_max] = v
    else:
        rows = np.arange(len(v))
        v1 = st.z[rows, c.n].copy()
        st.z[rows, c.n] = v
    deriv = c.kind == DERIVATIVE
    d = fx.sat32(3 * v - 4 * v1 + st.v2)
    out_d = fx.sat32(_round_shr_var(d * c.m, c.shift))
    st.v2 = np.where(deriv, v1, st.v2)
    inc = _round_shr_var((v + v1) * c.m, c.shift)
    free = (block == 0) | (np.sign(inc) != block)
    new_acc = fx.sat(st.acc + inc, -ACC_MAX, ACC_MAX)
    st.acc = np.where(~deriv & free, new_acc, st.acc)
    out_i = fx.sat32(fx.round_shr(st.acc, fx.INTEG_FRAC - fx.SIG_FRAC))
    return np.where(deriv, out_d, out_i)


def run(coefs: list[FracopCoef], x: np.ndarray, block: np.ndarray | None = None) -> np.ndarray:
    """Run B operators from rest over x (B, T) Q16.16; returns (B, T) outputs."""
    x = np.asarray(x, dtype=np.int64)
    block = np.zeros_like(x) if block is None else np.asarray(block, dtype=np.int64)
    st = FracopState.zeros(x.shape[0])
    c = CoefArrays.of(coefs)
    out = np.empty_like(x)
    for t in range(x.shape[1]):
        out[:, t] = step(st, c, x[:, t], block[:, t])
    return out


# ---- accuracy measurement ------------------------------------------------------------

def fit_sinusoid(y: np.ndarray, w: float, ts: float, k0: int) -> complex:
    """Complex amplitude of the e^{jωt} component of y[k0:] (least squares with a cubic
    polynomial for the slow transients of the low band-edge poles and the integrator)."""
    t = np.arange(len(y))[k0:] * ts
    tn = (t - t.mean()) / (t.max() - t.min())
    a = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t), tn, tn ** 2, tn ** 3])
    sol, *_ = np.linalg.lstsq(a, y[k0:].astype(float), rcond=None)
    # y ≈ s sin + c cos = Im(A e^{jωt}) with A = s + j c
    return complex(sol[0], sol[1])


def sine_input(w: float, ts: float, amplitude: float = 1.0, periods: float = 3.0,
                settle_periods: float = 1.0, min_settle: int = 2000) -> tuple[np.ndarray, int]:
    """Q16.16 sinusoid A sin(ωt) and the index where the fit window starts."""
    per = 2 * math.pi / w / ts
    k0 = max(int(settle_periods * per), min_settle)
    n = k0 + int(math.ceil(periods * per))
    x = np.floor(amplitude * np.sin(w * ts * np.arange(n)) * fx.ONE_SIG + 0.5).astype(np.int64)
    return x, k0


def measure_response(coef: FracopCoef, w: float, runner=None, amplitude: float = 1.0) -> complex:
    """Measured complex gain of the integer operator at ω, by driving it with a sinusoid.
    ``runner(coefs, x) -> y`` defaults to the pure-Python ``run``; pass the C binding's
    (``beearm.native.ctrl.fracop_run``) for speed — the two are bit-identical."""
    runner = runner or run
    x, k0 = sine_input(w, coef.ts, amplitude)
    y = np.asarray(runner([coef], x[None, :]))[0] / fx.ONE_SIG
    return fit_sinusoid(y, w, coef.ts, k0) / amplitude


def accuracy_table(ts: float = 1e-3, orders=None, freqs=None, runner=None, **design_kw):
    """Worst-case |dB| and |deg| error vs (jω)^±q of the measured integer operators.

    Returns rows (q, kind, worst_db, worst_deg) over ``freqs`` (default 13 points log-spaced
    on [1, 100] rad/s)."""
    orders = orders if orders is not None else [round(0.1 * i, 1) for i in range(1, 20)]
    freqs = freqs if freqs is not None else np.geomspace(1.0, 100.0, 13)
    rows = []
    for kind in (INTEGRAL, DERIVATIVE):
        for q in orders:
            coef = design(q, ts, kind, **design_kw)
            db = deg = 0.0
            for w in freqs:
                h = measure_response(coef, float(w), runner)
                ideal = (1j * w) ** (kind * q)
                err = h / ideal
                db = max(db, abs(20 * math.log10(abs(err))))
                deg = max(deg, abs(math.degrees(np.angle(err))))
            rows.append((q, kind, db, deg))
    return rows


TABLE_BEGIN, TABLE_END = "<!-- fracop-accuracy:begin -->", "<!-- fracop-accuracy:end -->"


def accuracy_markdown(rows, ts: float = 1e-3) -> str:
    """The worst-case table as Markdown (q rows; integral and derivative columns)."""
    by = {(q, kind): (db, deg) for q, kind, db, deg in rows}
    qs = sorted({q for q, *_ in rows})
    lo, hi = ACCURACY_BOUND
    out = [f"Worst case over ω ∈ [1, 100] rad/s (13 log-spaced points), Ts = {ts * 1e3:g} ms, "
           f"{default_sections(ts)} sections, band [{DEFAULT_WB}, 2/Ts] rad/s, measured by driving the "
           f"integer operator with sinusoids; bound ±{lo:g} dB, ±{hi:g}°.",
           "",
           "| q | D^-q \\|dB\\| | D^-q \\|deg\\| | D^q \\|dB\\| | D^q \\|deg\\| |",
           "| --- | --- | --- | --- | --- |"]
    for q in qs:
        i_db, i_deg = by[(q, INTEGRAL)]
        d_db, d_deg = by[(q, DERIVATIVE)]
        out.append(f"| {q:.1f} | {i_db:.2f} | {i_deg:.2f} | {d_db:.2f} | {d_deg:.2f} |")
    return "\n".join(out) + "\n"


def write_accuracy_table(doc_path, rows, ts: float = 1e-3) -> bool:
    """Replace the table between the markers in doc_path; True when the text changed."""
    text = doc_path.read_text()
    if TABLE_BEGIN not in text or TABLE_END not in text:
        raise ValueError(f"{doc_path} lacks the {TABLE_BEGIN} ... {TABLE_END} markers")
    head, rest = text.split(TABLE_BEGIN, 1)
    _, tail = rest.split(TABLE_END, 1)
    new = f"{head}{TABLE_BEGIN}\n{accuracy_markdown(rows, ts)}{TABLE_END}{tail}"
    doc_path.write_text(new)
    return new != text
