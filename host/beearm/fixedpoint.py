"""The control law's fixed-point formats and primitives — single source of truth.

Formats (``Qm.n``: m integer bits including sign, n fraction bits; value = raw · 2^-n):

============  ==========  ===============================================================
name          storage     holds
============  ==========  ===============================================================
Q16.16        int32       signals in joint units (rad, rad/s, ...), gains Kp/Ki/Kd, duty
                          (±1.0 = ±65536 = full PWM duty), range ±32768, LSB 1.5e-5
Q2.30         int32       filter coefficients and the derivative low-pass α, range [-2, 2)
Q8.24         int32       states inside the fractional-operator sections (range ±128 so
                          in-band signals keep 24 fraction bits; LSB 6e-8)
Q23.40        int64       the fractional integrator's running integral (range ±8.4e6)
wide          int64       every product and sum before it is narrowed; every bound is
                          stated where the product is formed, so no 64-bit sum can overflow
============  ==========  ===============================================================

Rounding rule: every right shift that drops bits rounds **half up** (towards +inf on a
tie): ``round_shr(v, s) = floor((v + 2^(s-1)) / 2^s)``, computed without the add as
``floor(v / 2^s) + bit_(s-1)(v)`` so it cannot overflow.  Narrowing to 32 bits
**saturates**.  Division (``div_round``) also rounds half up.

The C side (``fw/include/beearm/fixed.h``) implements the same functions without
undefined behaviour: no signed overflow (bounds documented at each product), no left
shift of a negative value (scaling by 2^s is a multiplication in int64 on a value whose
range is known), no shift by >= the width, and right shifts of negative values are
written as ``~(~v >> s)`` (defined, and equal to floor division).  Python's ``>>`` on
ints and numpy's on int64 are floor shifts, so the functions below work unchanged on
Python ints *and* on numpy int64 arrays (used by the vectorised reference models); none
of them relies on wrap-around.

``generated_files()`` writes ``fw/include/beearm/gen/qformat.h`` from the constants here.
"""

from __future__ import annotations

import numpy as np

# ---- formats (the single source of truth; fw/include/beearm/gen/qformat.h is generated)
SIG_FRAC = 16        # Q16.16 signals and gains
COEF_FRAC = 30       # Q2.30 coefficients
SEC_FRAC = 24        # Q8.24 fractional-operator section states
INTEG_FRAC = 40      # Q23.40 fractional integrator accumulator (int64)

INT32_MIN, INT32_MAX = -(1 << 31), (1 << 31) - 1
INT64_MIN, INT64_MAX = -(1 << 63), (1 << 63) - 1

ONE_SIG = 1 << SIG_FRAC      # 1.0 in Q16.16
ONE_COEF = 1 << COEF_FRAC    # 1.0 in Q2.30
ONE_SEC = 1 << SEC_FRAC      # 1.0 in Q8.24

# Full PWM duty as a controller output: the HAL maps u ∈ [-1, 1] (Q16.16) linearly onto the
# PWM DUTY register's -PERIOD..+PERIOD cycles (hw/regmap.py).
DUTY_FULL = ONE_SIG


def _is_array(v) -> bool:
    return isinstance(v, np.ndarray)


def sat(v, lo: int, hi: int):
    """Clamp to [lo, hi] (ints or int64 arrays)."""
    if _is_array(v):
        return np.minimum(np.maximum(v, lo), hi)   # (np.clip is several times slower)
    return lo if v < lo else hi if v > hi else v


def sat32(v):
    """Saturating narrow to int32."""
    return sat(v, INT32_MIN, INT32_MAX)


def shr_floor(v, s: int):
    """floor(v / 2^s), 0 <= s <= 62."""
    return v >> s


def round_shr(v, s: int):
    """Round half up of v / 2^s, 1 <= s <= 62 (no intermediate can overflow)."""
    return (v >> s) + ((v >> (s - 1)) & 1)


def add_sat32(a, b):
    return sat32(a + b)


def sub_sat32(a, b):
    return sat32(a - b)


def neg_sat32(a):
    return sat32(-a)


def mul_q16(a, b):
    """Q16.16 × Q16.16 → Q16.16, rounded half up, saturated."""
    return sat32(round_shr(_wide(a) * b, SIG_FRAC))


def mul_q30(x, c):
    """Signal (any Qm.n, int32) × Q2.30 coefficient → same format, rounded, saturated."""
    return sat32(round_shr(_wide(x) * c, COEF_FRAC))


def shl_sat32(v, s: int):
    """v · 2^s saturated to int32 (v int32, 0 <= s <= 31): the defined form of v << s."""
    return sat32(_wide(v) * (1 << s))


def div_round(n, d):
    """Round half up of n / d for d > 0, |n| <= 2^61 (C: bk_div_round_s64)."""
    return (2 * _wide(n) + d) // (2 * _wide(d))


def sign(v):
    if _is_array(v):
        return np.sign(v).astype(np.int64)
    return (v > 0) - (v < 0)


def _wide(v):
    if _is_array(v):
        return v.astype(np.int64)
    return int(v)


# ---- host-side conversions (never used in the control path) -------------------------

def to_fixed(x: float, frac: int, bits: int = 32) -> int:
    """Nearest representable raw value (ties up) of real x, saturated to a signed ``bits``."""
    lo, hi = -(1 << (bits - 1)), (1 << (bits - 1)) - 1
    raw = int(np.floor(x * (1 << frac) + 0.5))
    return sat(raw, lo, hi)


def to_q16(x: float) -> int:
    return to_fixed(x, SIG_FRAC)


def to_q30(x: float) -> int:
    return to_fixed(x, COEF_FRAC)


def from_fixed(raw, frac: int):
    return np.asarray(raw, dtype=np.float64) / (1 << frac) if _is_array(raw) else raw / (1 << frac)


def from_q16(raw):
    return from_fixed(raw, SIG_FRAC)


# ---- generated C header -------------------------------------------------------------

def generated_files() -> dict[str, str]:
    defs = [
        ("BK_SIG_FRAC", SIG_FRAC, "Q16.16 signals, gains, duty"),
        ("BK_COEF_FRAC", COEF_FRAC, "Q2.30 coefficients"),
        ("BK_SEC_FRAC", SEC_FRAC, "Q8.24 fractional-operator section states"),
        ("BK_INTEG_FRAC", INTEG_FRAC, "Q23.40 fractional integrator (int64)"),
    ]
    lines = [
        "/* GENERATED by `make generate` from host/beearm/fixedpoint.py -- do not edit.",
        " * The control law's Q-formats (value = raw * 2^-FRAC); see fw/include/beearm/fixed.h",
        " * for the rounding rule and the primitives. */",
        "#ifndef BEEARM_GEN_QFORMAT_H",
        "#define BEEARM_GEN_QFORMAT_H",
        "",
    ]
    for name, val, doc in defs:
        lines.append(f"#define {name} {val} /* {doc} */")
    lines += [
        "",
        "#define BK_ONE_SIG ((int32_t)1 << BK_SIG_FRAC)   /* 1.0 in Q16.16 */",
        "#define BK_ONE_COEF ((int32_t)1 << BK_COEF_FRAC) /* 1.0 in Q2.30 */",
        "#define BK_ONE_SEC ((int32_t)1 << BK_SEC_FRAC)   /* 1.0 in Q8.24 */",
        f"#define BK_DUTY_FULL {DUTY_FULL} /* |u| = 1.0 (Q16.16): full PWM duty */",
        "",
        "#endif",
        "",
    ]
    return {"fw/include/beearm/gen/qformat.h": "\n".join(lines)}
