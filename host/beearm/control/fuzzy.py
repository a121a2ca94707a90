"""Takagi–Sugeno fuzzy gain scheduler: the bit-exact reference of ``fw/src/fuzzy.c``.

Math (paper §II-B, eqs. 6–8)
----------------------------
Inputs are the joint error e and its rate ė.  Each is scaled to the normalised range and
saturated:  x_e = sat(k_e·e),  x_ė = sat(k_ė·ė),  sat = clamp to [-1, 1].
Seven triangular sets NL NM NS AZ PS PM PL per input, set i with centre c_i and
half-width (support radius) w_i:  μ_i(x) = max(0, 1 − |x − c_i| / w_i).
A rule base of L cells out of the 7×7 grid (row = e set, column = ė set), each a
*zero-order* TS rule  R_k: IF x_e is A_i AND x_ė is B_j THEN (Kp, Ki, Kd) = (p_k, i_k, d_k).
Firing strength is the product (eq. 7) α_k = μ_Ai(x_e)·μ_Bj(x_ė) and the output is the
weighted average (eq. 8)  K = Σ α_k K_k / Σ α_k.

Why zero order: the paper's ABC agent {λ, μ, c_i, w_i, L} carries no consequent
coefficients, so g() in eq. 6 is a constant per rule.  A constant consequent also makes
the scheduled gain a convex combination of the rule gains: it cannot exceed the largest
rule gain (nor fall below the smallest by more than the truncation bias below) — no
input can schedule a gain the tuner did not put in the table.

Validation (``validate``; the C ``bk_fuzzy_init`` applies the same integer rules):
centres in [-1, 1] and strictly increasing; widths in [1/64, 1]; lower edges c_i − w_i
and upper edges c_i + w_i strictly increasing; adjacent supports overlap
(c_i + w_i > c_{i+1} − w_{i+1}); set i and set i+2 do not overlap
(c_i + w_i ≤ c_{i+2} − w_{i+2}), so at most TWO sets per input are non-zero at any x and
at most FOUR rules fire; the membership sum is ≥ 1/256 everywhere on [-1, 1] (checked at
every breakpoint of the piecewise-linear sum, where its minimum lies).  Only the (at
most) two sets whose support contains x are evaluated.  When none of the ≤ 4 candidate
cells holds a rule (Σα = 0) the output is the *fallback* gains (the joint's base gains
from the table): a sparse rule base then degrades to the fixed-gain controller.

Fixed point (all integers; numpy int64 here, C int32/uint64 in fuzzy.c)
-----------------------------------------------------------------------
  e, ė            signal format Q16.16 (rad, rad/s)       — beearm.fixedpoint signals
  k_e, k_ė        Q16.16 (1/rad, s/rad), in (0, 32768)
  x, c_i, w_i     Q2.30 normalised (ONE = 2^30)
  R_i = ⌊2^62 / w_i⌋ (uint64, precomputed once): reciprocal width, rel. error < 2^-32
  μ               Q2.30 in [0, ONE]:  d = |x − c|;  μ = 0 if d ≥ w
                                       else ONE − ((d·R + 2^31) >> 32)   (d·R < 2^62)
  α               Q2.30: (μ_e·μ_ė + 2^29) >> 30          (≤ 2^30 each, Σα ≤ 2^32)
  r               ⌊2^62 / Σα⌋;  β_k = (α_k·r) >> 32     (Q2.30, α·r ≤ 2^62, Σβ ≤ 2^30)
  K               round(Σ β_k·K_k / 2^30)               (gain format, unchanged)
Scaling: x = sat(round(e·k / 4)) (Q32.32 → Q2.30).  round = round half up (fixed.h).  Every intermediate is
bounded above (Σβ ≤ 2^30, so |Σβ·K| ≤ 2^61), so nothing overflows; signed shifts
use fixed.h's round-half-up (floor shift + bit), the same in C and numpy.
Accuracy against exact eq. 8: every μ and α is within ~2^-30 of its real value, so the
scheduled gain is within 1 LSB + max K·2^-28 / Σα_real of it (Σα_real ≥ 2^-16 by the
coverage rule when a rule fires; for a full rule base Σα_real ≳ 0.25).  β is truncated
so that Σβ ≤ 2^30: the output never leaves [0, max K_k] (for Q16.16 gains ≤ 128 the
truncation bias is < 0.1 LSB).  Fields changed after ``validate`` need a new
``validate`` (it caches the reciprocal widths and the consequent table).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from beearm import fixedpoint as fx

SET_NAMES = ("NL", "NM", "NS", "AZ", "PS", "PM", "PL")
N_SETS = len(SET_NAMES)
N_CELLS = N_SETS * N_SETS

NORM_FRAC = 30
ONE = 1 << NORM_FRAC  # 1.0 in Q2.30
SIGNAL_FRAC = fx.SIG_FRAC  # e, ė: Q16.16 signals
SCALE_FRAC = fx.SIG_FRAC  # k_e, k_ė: Q16.16
SCALE_SHIFT = SIGNAL_FRAC + SCALE_FRAC - NORM_FRAC  # 2
SCALE_MIN = 1  # raw: > 0
SCALE_MAX = (1 << 31) - 1

W_MIN = ONE >> 6  # 1/64: keeps R_i ≤ 2^38 and the membership resolvable
W_MAX = ONE  # 1.0
COVER_MIN = ONE >> 8  # membership sum ≥ 1/256 on [-1, 1]
RECIP_SHIFT = 62  # R_i = 2^62 / w_i
MU_SHIFT = 32  # μ = ONE − (d·R) >> 32
ALPHA_SHIFT = 30  # α = μe·μė >> 30  → Q2.30
BETA_NUM_SHIFT = 62  # r = 2^62 / Σα
BETA_SHIFT = 32  # β = α·r >> 32     → Q2.30
OUT_SHIFT = 30

GAIN_LIMIT = fx.INT32_MAX  # consequents: Q16.16 gains (the FOPID's gain format), ≥ 0


class FuzzyError(ValueError):
    """Invalid fuzzy parameters: ``reason`` is a beearm.tables reason name, ``path`` the field."""

    def __init__(self, reason: str, path: str, message: str):
        super().__init__(f"{path}: {message} [{reason}]")
        self.reason = reason
        self.path = path


@dataclass
class Fuzzy:
    """One joint's scheduler in integer form (what the table carries).

    ``rules`` maps a grid cell (i_e, i_ė) (set indices 0..6, NL..PL) to the integer
    consequent (Kp, Ki, Kd) in the gain format; ``fallback`` is used when no rule fires.
    """

    scale_e: int
    scale_de: int
    c_e: list[int]
    w_e: list[int]
    c_de: list[int]
    w_de: list[int]
    rules: dict[tuple[int, int], tuple[int, int, int]]
    fallback: tuple[int, int, int]
    # derived by validate()
    r_e: list[int] = field(default_factory=list, repr=False, compare=False)
    r_de: list[int] = field(default_factory=list, repr=False, compare=False)
    _cons: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def rule_mask(self) -> int:
        m = 0
        for ie, ide in self.rules:
            m |= 1 << (ie * N_SETS + ide)
        return m


def mu_scalar(x: int, c: int, w: int, r: int) -> int:
    """Triangular membership of normalised x (Q2.30) in Q2.30, exactly as in C."""
    d = abs(x - c)
    if d >= w:
        return 0
    return ONE - ((d * r + (1 << (MU_SHIFT - 1))) >> MU_SHIFT)


# Sets already found valid → their reciprocal widths.  A table's sets are checked once per
# joint and again by validate_table/encode (18 times per tuning candidate, the coverage
# scan ~10 % of an evaluation's CPU); the check is a pure function of (c, w), and only a
# pass is remembered (a failure raises with its path every time).
_VALID: dict[tuple, tuple] = {}
_VALID_MAX = 4096


def _validate_sets(c: list[int], w: list[int], path: str, sfx: str) -> list[int]:
    key = (tuple(c), tuple(w))
    hit = _VALID.get(key)
    if hit is not None:
        return list(hit)
    r = _check_sets(c, w, path, sfx)
    if len(_VALID) >= _VALID_MAX:
        _VALID.clear()
    _VALID[key] = tuple(r)
    return r


def _check_sets(c: list[int], w: list[int], path: str, sfx: str) -> list[int]:
    if len(c) != N_SETS or len(w) != N_SETS:
        raise FuzzyError("FUZZY_SET_COUNT", path, f"need exactly {N_SETS} centres and widths")
    for i in range(N_SETS):
        if not -ONE <= c[i] <= ONE:
            raise FuzzyError("MF_CENTRE_RANGE", f"{path}.centres{sfx}[{i}]", "centre outside [-1, 1]")
        if not W_MIN <= w[i] <= W_MAX:
            raise FuzzyError("MF_WIDTH_RANGE", f"{path}.widths{sfx}[{i}]", "width outside [1/64, 1]")
    lo = [c[i] - w[i] for i in range(N_SETS)]
    hi = [c[i] + w[i] for i in range(N_SETS)]
    for i in range(N_SETS - 1):
        if not (c[i] < c[i + 1] and lo[i] < lo[i + 1] and hi[i] < hi[i + 1]):
            raise FuzzyError(
                "MF_ORDER", f"{path}.centres{sfx}[{i + 1}]",
                f"set {SET_NAMES[i + 1]} must lie right of {SET_NAMES[i]} (centres and both support edges strictly increasing)",
            )
        if not hi[i] > lo[i + 1]:
            raise FuzzyError(
                "MF_NO_OVERLAP", f"{path}.widths{sfx}[{i}]",
                f"sets {SET_NAMES[i]} and {SET_NAMES[i + 1]} do not overlap",
            )
    for i in range(N_SETS - 2):
        if hi[i] > lo[i + 2]:
            raise FuzzyError(
                "MF_OVERLAP3", f"{path}.widths{sfx}[{i}]",
                f"sets {SET_NAMES[i]} and {SET_NAMES[i + 2]} overlap (at most two sets may be active at once)",
            )
    r = [(1 << RECIP_SHIFT) // wi for wi in w]
    pts = {-ONE, ONE}
    for v in (*c, *lo, *hi):
        if -ONE <= v <= ONE:
            pts.add(v)
    for x in sorted(pts):
        s = sum(mu_scalar(x, c[i], w[i], r[i]) for i in range(N_SETS))
        if s < COVER_MIN:
            raise FuzzyError(
                "MF_COVERAGE", f"{path}.widths{sfx}",
                f"membership sum {s / ONE:.6f} < 1/256 at normalised x = {x / ONE:.6f}: the sets do not cover [-1, 1]",
            )
    return r


def validate(f: Fuzzy, path: str = "fuzzy") -> Fuzzy:
    """Check every rule above (raises FuzzyError) and fill in the reciprocal widths."""
    for name in ("scale_e", "scale_de"):
        v = getattr(f, name)
        if not SCALE_MIN <= v <= SCALE_MAX:
            raise FuzzyError("SCALE_RANGE", f"{path}.{name}", "input scale must be > 0 and < 32768")
    f.r_e = _validate_sets(f.c_e, f.w_e, path, "_e")
    f.r_de = _validate_sets(f.c_de, f.w_de, path, "_de")
    if not f.rules:
        raise FuzzyError("RULE_EMPTY", f"{path}.rules", "the rule base needs at least one rule")
    for ie, ide in f.rules:
        if not (0 <= ie < N_SETS and 0 <= ide < N_SETS):
            raise FuzzyError("RULE_MASK", f"{path}.rules", f"cell ({ie}, {ide}) is outside the 7×7 grid")
    for (ie, ide), k in sorted(f.rules.items()):
        for g, v in zip(("kp", "ki", "kd"), k):
            if not 0 <= v <= GAIN_LIMIT:
                raise FuzzyError(
                    "GAIN_RANGE", f"{path}.rules[{SET_NAMES[ie]},{SET_NAMES[ide]}].{g}",
                    "consequent gain must be ≥ 0 and fit the gain format",
                )
    for g, v in zip(("kp", "ki", "kd"), f.fallback):
        if not 0 <= v <= GAIN_LIMIT:
            raise FuzzyError("GAIN_RANGE", f"{path}.fallback.{g}", "fallback gain must be ≥ 0 and fit the gain format")
    # consequent table padded with one never-present cell (index N_CELLS + N_SETS) that the
    # vectorised evaluator uses for candidates beyond PL; column 3 = "a rule is here"
    cons = np.zeros((N_CELLS + N_SETS + 1, 4), dtype=np.int64)
    for (ie, ide), k in f.rules.items():
        cons[ie * N_SETS + ide] = (*k, 1)
    f._cons = cons
    return f


# --- evaluation (vectorised, exact int64) -------------------------------------------------


def normalise(v: np.ndarray, scale: int) -> np.ndarray:
    """sat((v·k + 2) >> 2): Q16.16 signal × Q16.16 scale → Q2.30, clamped to [-ONE, ONE]."""
    p = np.asarray(v, dtype=np.int64) * np.int64(scale)
    return np.clip(fx.round_shr(p, SCALE_SHIFT), -ONE, ONE)


def _active(x: np.ndarray, c: list[int], w: list[int], r: list[int]):
    """Index j of the first set whose upper edge lies above x, and μ_j, μ_{j+1}."""
    c_a = np.asarray(c, dtype=np.int64)
    w_a = np.asarray(w, dtype=np.int64)
    r_a = np.asarray(r, dtype=np.int64)
    hi = c_a + w_a
    # first j with hi[j] > x (x ≤ ONE < hi[6] by coverage, so j ≤ 6)
    j = np.minimum(np.searchsorted(hi, x, side="right"), N_SETS - 1)

    def mu(idx):
        d = np.abs(x - c_a[idx])
        inside = d < w_a[idx]
        dd = np.where(inside, d, 0)  # d·R only where d < w (< 2^62; no int64 overflow)
        m = np.int64(ONE) - ((dd * r_a[idx] + np.int64(1 << (MU_SHIFT - 1))) >> np.int64(MU_SHIFT))
        return np.where(inside, m, np.int64(0))

    j1 = np.minimum(j + 1, N_SETS - 1)
    mu0 = mu(j)
    mu1 = np.where(j + 1 < N_SETS, mu(j1), np.int64(0))
    return j, mu0, mu1


def schedule(f: Fuzzy, e, de) -> np.ndarray:
    """Scheduled gains for signals e, ė (Q16.16 int arrays): int64 array (..., 3) Kp Ki Kd."""
    if f._cons is None:
        validate(f)
    e = np.asarray(e, dtype=np.int64)
    de = np.asarray(de, dtype=np.int64)
    xe = normalise(e, f.scale_e)
    xd = normalise(de, f.scale_de)
    je, me0, me1 = _active(xe, f.c_e, f.w_e, f.r_e)
    jd, md0, md1 = _active(xd, f.c_de, f.w_de, f.r_de)

    present = f._cons[:, 3] != 0
    cons = f._cons[:, :3]

    alphas = []
    cells = []
    for oe, me in ((0, me0), (1, me1)):
        for od, md in ((0, md0), (1, md1)):
            ie = je + oe
            idd = jd + od
            ok = (ie < N_SETS) & (idd < N_SETS)
            cell = np.where(ok, ie * N_SETS + idd, N_CELLS + N_SETS)
            a = (me * md + np.int64(1 << (ALPHA_SHIFT - 1))) >> np.int64(ALPHA_SHIFT)
            a = np.where(present[cell], a, np.int64(0))
            alphas.append(a)
            cells.append(cell)
    den = alphas[0] + alphas[1] + alphas[2] + alphas[3]
    safe = np.where(den > 0, den, np.int64(1))
    r = np.int64(1 << BETA_NUM_SHIFT) // safe
    acc = np.zeros(e.shape + (3,), dtype=np.int64)
    for a, cell in zip(alphas, cells):
        beta = (a * r) >> np.int64(BETA_SHIFT)
        acc += beta[..., None] * cons[cell]
    out = fx.round_shr(acc, OUT_SHIFT)
    fb = np.asarray(f.fallback, dtype=np.int64)
    return np.where((den > 0)[..., None], out, fb)


def schedule_one(f: Fuzzy, e: int, de: int) -> tuple[int, int, int]:
    """One sample in plain Python ints (the per-tick path of host models): the same
    integer recipe as ``schedule`` and fuzzy.c, ~10x faster than numpy on one sample."""
    if f._cons is None:
        validate(f)

    def side(v, scale, c, w, r):
        p = v * scale
        x = min(ONE, max(-ONE, (p >> SCALE_SHIFT) + ((p >> (SCALE_SHIFT - 1)) & 1)))
        j = 0
        while j < N_SETS - 1 and c[j] + w[j] <= x:
            j += 1
        m0 = mu_scalar(x, c[j], w[j], r[j])
        m1 = mu_scalar(x, c[j + 1], w[j + 1], r[j + 1]) if j + 1 < N_SETS else 0
        return j, m0, m1

    je, me0, me1 = side(int(e), f.scale_e, f.c_e, f.w_e, f.r_e)
    jd, md0, md1 = side(int(de), f.scale_de, f.c_de, f.w_de, f.r_de)
    fired = []
    for ie, me in ((je, me0), (je + 1, me1)):
        for idd, md in ((jd, md0), (jd + 1, md1)):
            if me and md and ie < N_SETS and idd < N_SETS:
                k = f.rules.get((ie, idd))
                a = (me * md + (1 << (ALPHA_SHIFT - 1))) >> ALPHA_SHIFT
                if k is not None and a:
                    fired.append((a, k))
    den = sum(a for a, _ in fired)
    if den == 0:
        return tuple(f.fallback)
    r = (1 << BETA_NUM_SHIFT) // den
    acc = [0, 0, 0]
    for a, k in fired:
        beta = (a * r) >> BETA_SHIFT
        for g in range(3):
            acc[g] += beta * k[g]
    return tuple(fx.round_shr(v, OUT_SHIFT) for v in acc)


def schedule_real(f: Fuzzy, e: float, de: float) -> tuple[tuple[float, float, float], float] | None:
    """Eq. 7–8 in double precision on raw Q16.16 e, ė (accuracy tests): ((Kp, Ki, Kd), Σα),
    or None when no rule fires."""
    def mus(x, c, w):
        return [max(0.0, 1.0 - abs(x - ci / ONE) / (wi / ONE)) for ci, wi in zip(c, w)]

    xe = min(1.0, max(-1.0, e * f.scale_e / 2.0 ** (SIGNAL_FRAC + SCALE_FRAC)))
    xd = min(1.0, max(-1.0, de * f.scale_de / 2.0 ** (SIGNAL_FRAC + SCALE_FRAC)))
    me, md = mus(xe, f.c_e, f.w_e), mus(xd, f.c_de, f.w_de)
    num = [0.0, 0.0, 0.0]
    den = 0.0
    for (ie, ide), k in f.rules.items():
        a = me[ie] * md[ide]
        den += a
        for g in range(3):
            num[g] += a * k[g]
    if den == 0.0:
        return None
    return tuple(n / den for n in num), den
