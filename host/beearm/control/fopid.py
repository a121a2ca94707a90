"""FOPID (PI^λ D^μ, paper eq. 12) / PID joint controller: parameters, host-side design and
the bit-exact integer reference of ``fw/src/fopid.c``.

Math (per joint, per tick; all values Q16.16 unless stated)

    e  = sat(target − measured)                               rad
    e_i = e if i_band = 0 or |e| ≤ i_band, else 0 (integral separation)   rad
    I  = D^-λ e_i          (beearm.control.fracop, with anti-windup)   rad·s^λ
    D  = LP(D^μ v),  v = e (d_source 0), or −measured (1); 2: sat(D^μ(−measured) + q̇_ref)
    u* += u_ff (the feedforward, Q16.16 duty) before the clamp
    LP : F ← F + α (D − y),  y ← round(F) (Q16.16, kept),  F in Q16.46, α ∈ (0, 1] (Q2.30)
    u* = round(Kp e) + round(Ki I) + round(Kd D);   u = clamp(u*, u_min, u_max)

u is the duty command, ±1.0 = full PWM duty (the HAL maps it onto the DUTY register's
−PERIOD..+PERIOD).  Kp, Ki, Kd arrive every sample (fuzzy-scheduled, or the fixed gains):
they multiply the operator outputs, so a gain change never touches a state (bumpless in
the sense that scheduling cannot reset or corrupt the operators).
Anti-windup: conditional integration — while the previous output was clamped high (low),
an integrator increment that would push Ki·I further up (down) is dropped
(block = sat · sign(Ki), see ``fracop.step``).
Integral separation (``i_band``, Q16.16 rad in [0, 2 rad], table version 3): outside the
band |e| ≤ i_band the integrator's input is 0, so the large error of a set-point step
does not charge I while the joint is still on its way (docs/control.md "Integral
separation"); i_band = 0 integrates always — the paper's structure and exactly the
behaviour of tables before version 3.  The clamp-based anti-windup stays.  The PID baseline is this same code with
λ = μ = 1: zero sections, an exact Tustin integrator and a low-passed BDF2 derivative.

Limits: |target|, |measured| ≤ 128 rad (operator input range); u within [u_min, u_max] ⊆
[−1, 1]; every intermediate bound is stated in fw/src/fopid.c.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from beearm import fixedpoint as fx
from beearm.control import fracop

# Derivative source (bk_fopid_params_t.d_source, BK_D_SOURCE_*).
D_SOURCE_ERROR, D_SOURCE_MEASUREMENT, D_SOURCE_VELOCITY = 0, 1, 2

# Validation results (bk_fopid_status_t).
OK, E_KIND, E_ORDER, E_SECTIONS, E_COEF, E_UNSTABLE, E_GAIN, E_ALPHA, E_FLAG, E_LIMITS, \
    E_FIXED_GAIN, E_I_BAND = range(12)
STATUS_NAMES = ["OK", "E_KIND", "E_ORDER", "E_SECTIONS", "E_COEF", "E_UNSTABLE", "E_GAIN",
                "E_ALPHA", "E_FLAG", "E_LIMITS", "E_FIXED_GAIN", "E_I_BAND"]
I_BAND_MAX = 2 * fx.ONE_SIG  # BK_I_BAND_MAX: i_band ≤ 2 rad (Q16.16)


@dataclass
class FopidParams:
    """One joint's controller parameters (mirrors ``bk_fopid_params_t``, raw integers)."""

    integral: fracop.FracopCoef
    derivative: fracop.FracopCoef
    kp: int = 0
    ki: int = 0
    kd: int = 0
    d_alpha: int = fx.ONE_COEF
    d_source: int = 0  # D_SOURCE_*: 0 error, 1 −measured, 2 −measured + q̇_ref
    u_min: int = -fx.DUTY_FULL
    u_max: int = fx.DUTY_FULL
    i_band: int = 0  # integral separation, Q16.16 rad in [0, I_BAND_MAX]; 0 = integrate always


def design(lam: float, mu: float, ts: float, kp: float, ki: float, kd: float,
           tf: float = 0.0, d_on_measurement: bool = True, u_limit: float = 1.0, d_source: int | None = None,
           i_band: float = 0.0,
           **fracop_kw) -> FopidParams:
    """Quantised parameters from real-valued orders, gains (duty per rad·s^…) and the
    derivative filter time constant tf (s; 0 = no filter)."""
    if tf < 0:
        raise ValueError(f"derivative filter time constant {tf} must be >= 0")
    if not (0 < u_limit <= 1.0):
        raise ValueError(f"output limit {u_limit} must be in (0, 1]")
    for name, g in (("kp", kp), ("ki", ki), ("kd", kd)):
        if not (0 <= g < 32768):
            raise ValueError(f"{name} = {g} outside [0, 32768) (Q16.16)")
    alpha = ts / (tf + ts)
    lim = fx.to_q16(u_limit)
    return FopidParams(
        integral=fracop.design(lam, ts, fracop.INTEGRAL, **fracop_kw),
        derivative=fracop.design(mu, ts, fracop.DERIVATIVE, **fracop_kw),
        kp=fx.to_q16(kp), ki=fx.to_q16(ki), kd=fx.to_q16(kd),
        d_alpha=max(1, fx.to_q30(alpha)),
        d_source=int(bool(d_on_measurement)) if d_source is None else int(d_source),
        i_band=fx.to_q16(i_band),
        u_min=-lim, u_max=lim)


def pid(ts: float, kp: float, ki: float, kd: float, tf: float = 0.0, **kw) -> FopidParams:
    """The integer-order baseline (λ = μ = 1) through the same code path."""
    return design(1.0, 1.0, ts, kp, ki, kd, tf, **kw)


def validate_coef(c: fracop.FracopCoef, kind: int) -> int:
    """Same rules, same order, as bk_fracop_validate."""
    if c.kind != kind or kind not in (fracop.INTEGRAL, fracop.DERIVATIVE):
        return E_KIND
    if not (0 <= c.n_sections <= fracop.MAX_SECTIONS):
        return E_SECTIONS
    if not (fracop.ORDER_MIN_Q16 <= c.order <= fracop.ORDER_MAX_Q16):
        return E_ORDER
    if (c.n_sections == 0) != (c.order == fx.ONE_SIG):
        return E_ORDER
    if c.gain_m <= 0 or not (fracop.SHIFT_MIN <= c.gain_shift <= fracop.SHIFT_MAX):
        return E_GAIN
    for i in range(fracop.MAX_SECTIONS):
        if i >= c.n_sections:
            if c.b0[i] or c.b1[i] or c.a1[i]:
                return E_COEF
            continue
        if abs(c.b0[i]) > fx.ONE_COEF or abs(c.b1[i]) > fx.ONE_COEF:
            return E_COEF
        if abs(c.a1[i]) > fx.ONE_COEF - 1:
            return E_UNSTABLE
    return OK


def validate(p: FopidParams) -> int:
    """Same rules, same order, as bk_fopid_validate (0 = valid)."""
    for c, kind in ((p.integral, fracop.INTEGRAL), (p.derivative, fracop.DERIVATIVE)):
        st = validate_coef(c, kind)
        if st != OK:
            return st
    if min(p.kp, p.ki, p.kd) < 0:
        return E_FIXED_GAIN
    if not (0 < p.d_alpha <= fx.ONE_COEF):
        return E_ALPHA
    if p.d_source not in (D_SOURCE_ERROR, D_SOURCE_MEASUREMENT, D_SOURCE_VELOCITY):
        return E_FLAG
    if not 0 <= p.i_band <= I_BAND_MAX:
        return E_I_BAND
    if p.u_min < -fx.DUTY_FULL or p.u_max > fx.DUTY_FULL or p.u_min >= p.u_max:
        return E_LIMITS
    return OK


# ---- integer reference, vectorised over B controllers --------------------------------

@dataclass
class ParamArrays:
    integral: fracop.CoefArrays
    derivative: fracop.CoefArrays
    d_alpha: np.ndarray
    d_source: np.ndarray
    u_min: np.ndarray
    u_max: np.ndarray
    i_band: np.ndarray

    @classmethod
    def of(cls, ps: list[FopidParams]) -> "ParamArrays":
        a = lambda name: np.array([getattr(p, name) for p in ps], dtype=np.int64)  # noqa: E731
        return cls(fracop.CoefArrays.of([p.integral for p in ps]),
                   fracop.CoefArrays.of([p.derivative for p in ps]),
                   a("d_alpha"), a("d_source"), a("u_min"), a("u_max"), a("i_band"))


@dataclass
class FopidState:
    integral: fracop.FracopState
    derivative: fracop.FracopState
    d_filt: np.ndarray = field(default=None)
    sat: np.ndarray = field(default=None)
    d_prev: np.ndarray = field(default=None)

    @classmethod
    def zeros(cls, batch: int) -> "FopidState":
        return cls(fracop.FracopState.zeros(batch), fracop.FracopState.zeros(batch),
                   np.zeros(batch, np.int64), np.zeros(batch, np.int64), np.zeros(batch, np.int64))


def step(st: FopidState, p: ParamArrays, target, measured, gains, dq_ref=None, u_ff=None) -> np.ndarray:
    """One sample of B controllers. gains (B, 3) = Kp, Ki, Kd (Q16.16); dq_ref (d_source
    VELOCITY's set-point velocity) and u_ff (feedforward duty), (B,) Q16.16 or None = 0.
    Returns u (B,)."""
    target = np.asarray(target, dtype=np.int64)
    measured = np.asarray(measured, dtype=np.int64)
    gains = np.asarray(gains, dtype=np.int64)
    kp, ki, kd = gains[:, 0], gains[:, 1], gains[:, 2]
    e = fx.sub_sat32(target, measured)
    block = st.sat * np.sign(ki)
    e_i = np.where((p.i_band != 0) & ((e > p.i_band) | (e < -p.i_band)), 0, e)  # integral separation
    i_out = fracop.step(st.integral, p.integral, e_i, block)
    v = np.where(p.d_source != D_SOURCE_ERROR, fx.neg_sat32(measured), e)
    d_raw = fracop.step(st.derivative, p.derivative, v, np.zeros_like(v))
    if dq_ref is not None:
        d_raw = np.where(p.d_source == D_SOURCE_VELOCITY,
                         fx.add_sat32(d_raw, np.asarray(dq_ref, dtype=np.int64)), d_raw)
    st.d_filt = st.d_filt + p.d_alpha * (d_raw - st.d_prev)
    d_out = st.d_prev = fx.sat32(fx.round_shr(st.d_filt, fx.COEF_FRAC))
    u = (fx.round_shr(kp * e, fx.SIG_FRAC) + fx.round_shr(ki * i_out, fx.SIG_FRAC)
         + fx.round_shr(kd * d_out, fx.SIG_FRAC))
    if u_ff is not None:
        u = u + np.asarray(u_ff, dtype=np.int64)
    st.sat = np.where(u > p.u_max, 1, np.where(u < p.u_min, -1, 0))
    return np.clip(u, p.u_min, p.u_max)


def run(ps: list[FopidParams], target, measured, gains) -> np.ndarray:
    """B controllers from rest over T samples: target/measured (B, T), gains (B, T, 3)."""
    target = np.asarray(target, dtype=np.int64)
    measured = np.asarray(measured, dtype=np.int64)
    gains = np.asarray(gains, dtype=np.int64)
    st = FopidState.zeros(len(ps))
    pa = ParamArrays.of(ps)
    u = np.empty_like(target)
    for t in range(target.shape[1]):
        u[:, t] = step(st, pa, target[:, t], measured[:, t], gains[:, t, :])
    return u
