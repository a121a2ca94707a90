"""The controller table image: ONE binary schema, produced here, parsed by fw/src/tables.c.

A table image carries a whole tuned controller (all joints) to the firmware:

    header (32 B) | joint record × joint_count | CRC-32 (4 B)

all little-endian, every field at a fixed offset given by the schema below (the C layout
``fw/include/beearm/gen/table_layout.h`` and the field table of ``docs/tables.md`` are
GENERATED from it).  The CRC-32 (zlib / IEEE) covers every byte before it.  A joint
record is kind-specific:

    PID        controller block (bk_fopid_params_t: both operators at integer order,
               fixed gains, derivative filter, output limits) + limits block
    FUZZY_PID  the same + fuzzy block (bk_fuzzy_params_t: input scaling, 7+7 MFs, rules)
    FOPID      the same as FUZZY_PID with fractional orders λ, μ (ABC-fuzzy FOPID)

The fractional operators travel as their QUANTISED coefficients from
``beearm.control.fracop.design`` (so the firmware runs exactly what the host designed and
verified), with λ, μ stored for information and checks.  The design depends on the
sample period, which the header records (``ts_ns``, kept in ``bk_table_t``) so that the
runtime can refuse a table designed for another tick.

Validation is the same in Python (``parse``) and C (``bk_table_parse``), check by check,
with the reason codes of ``REASONS`` (the C enum ``bk_table_status_t`` is generated from
it): framing first (length, magic, version, CRC), then the header, then each joint's
blocks.  Every single-bit flip and every truncation of a valid image fails the framing
checks (CRC-32 detects all 1-bit errors; the length field pins the size).

Parameter files (TOML via tomllib, or JSON; ``host/beearm/data/default_*.toml`` are the
committed defaults) are validated by ``from_params`` with messages naming the field path
and the reason; see ``docs/tables.md`` for the file format.
"""

from __future__ import annotations

import json
import math
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from beearm import fixedpoint as fx
from beearm import schema
from beearm.arm import dh
from beearm.arm.dh import N_JOINTS
from beearm.control import fracop
from beearm.control import fuzzy as fz

MAGIC = int.from_bytes(b"BKTB", "little")
VERSION = 3  # 2: d_source (replaces d_on_measurement), feedforward and gravity blocks (issue 13);
             # 3: i_band, the controller block's integral-separation band (issue 13)
HEADER_SIZE = 32
CRC_SIZE = 4

KINDS = {"pid": 1, "fuzzy_pid": 2, "fopid": 3}
KIND_NAMES = {v: k for k, v in KINDS.items()}
FUZZY_KINDS = (KINDS["fuzzy_pid"], KINDS["fopid"])

TS_NS_MIN, TS_NS_MAX = 10_000, 10_000_000  # 100 kHz .. 100 Hz (fracop.design's range)

DATA = Path(__file__).resolve().parent / "data"
DEFAULT_FILES = {k: DATA / f"default_{k}.toml" for k in KINDS}
# Tables produced by `beearm tune` (each file's header records the command, method, seed and
# budget).  They are what `make demo` downloads; the firmware's compiled-in defaults stay
# the conservative hand-picked DEFAULT_FILES: a table tuned on a simulated plant is not
# what a real arm should power up with.
TUNED_FILES = {k: DATA / f"tuned_{k}.toml" for k in KINDS}

# ---- reason codes (C: enum bk_table_status_t, generated) ------------------------------

REASONS: list[tuple[str, str]] = [
    ("OK", "valid"),
    ("TOO_SHORT", "fewer bytes than an empty image (header + CRC)"),
    ("BAD_MAGIC", "magic is not 'BKTB'"),
    ("BAD_VERSION", "schema version not supported by this firmware"),
    ("BAD_HEADER_SIZE", "header_size differs from this version's header"),
    ("BAD_LENGTH", "total_length differs from the bytes received, or from header + joints + CRC"),
    ("BAD_CRC", "CRC-32 over the image does not match"),
    ("BAD_KIND", "controller kind is not PID / FUZZY_PID / FOPID"),
    ("BAD_JOINT_COUNT", "joint_count differs from the firmware's joint count"),
    ("BAD_JOINT_SIZE", "joint_size differs from the record size of this kind"),
    ("RESERVED_NONZERO", "a reserved header field or flag bit is not zero"),
    ("BAD_TS", "sample period outside [10 µs, 10 ms]"),
    ("FRAC_KIND", "operator kind field wrong (integral -1, derivative +1)"),
    ("FRAC_ORDER", "λ/μ outside [0.05, 1.95], or n_sections inconsistent with an integer order"),
    ("FRAC_SECTIONS", "n_sections outside 0..8"),
    ("FRAC_COEF", "a section coefficient |b| > 1.0, or an unused section slot not zero"),
    ("FRAC_UNSTABLE", "a section pole on or outside the unit circle (|a1| ≥ 1.0)"),
    ("FRAC_GAIN", "operator gain mantissa ≤ 0 or shift outside [1, 62]"),
    ("GAIN_RANGE", "a gain (fixed, consequent or fallback) is negative"),
    ("D_ALPHA", "derivative low-pass α outside (0, 1.0]"),
    ("D_SOURCE", "d_source is not 0 (error), 1 (measurement) or 2 (velocity error)"),
    ("OUTPUT_LIMITS", "output limits not -1.0 ≤ u_min < u_max ≤ 1.0"),
    ("KIND_ORDER", "a PID / FUZZY_PID table carries a fractional order (λ, μ must be 1)"),
    ("JOINT_LIMITS", "joint limits not pos_min < pos_max, vel_max > 0, err_max > 0"),
    ("SCALE_RANGE", "fuzzy input scale ≤ 0"),
    ("MF_CENTRE_RANGE", "a membership-function centre outside [-1, 1]"),
    ("MF_WIDTH_RANGE", "a membership-function half-width outside [1/64, 1]"),
    ("MF_ORDER", "sets not ordered (centres and both support edges strictly increasing)"),
    ("MF_NO_OVERLAP", "two adjacent sets do not overlap"),
    ("MF_OVERLAP3", "set i overlaps set i+2 (more than two sets active at once)"),
    ("MF_COVERAGE", "membership sum < 1/256 somewhere in [-1, 1]"),
    ("RULE_EMPTY", "the rule base has no rule"),
    ("RULE_MASK", "rule_mask has bits beyond the 49 cells of the 7×7 grid"),
    ("RULE_UNUSED_NONZERO", "a consequent of a cell without a rule is not zero"),
    ("FF_RANGE", "a per-joint feedforward parameter outside its range (feedforward block)"),
    ("GRAVITY_RANGE", "a gravity parameter (m, h of a link) outside ±100"),
    ("I_BAND", "integral-separation band i_band outside [0, 2] rad (0 = integrate always)"),
]
REASON_CODE = {name: i for i, (name, _) in enumerate(REASONS)}
REASON_NAME = {i: name for i, (name, _) in enumerate(REASONS)}

# bk_fopid_status_t (fopid.h) → our reason
FOPID_STATUS = {
    "FRAC_KIND": 1, "FRAC_ORDER": 2, "FRAC_SECTIONS": 3, "FRAC_COEF": 4, "FRAC_UNSTABLE": 5,
    "FRAC_GAIN": 6, "D_ALPHA": 7, "D_SOURCE": 8, "OUTPUT_LIMITS": 9, "GAIN_RANGE": 10, "I_BAND": 11,
}


class TableError(ValueError):
    """An image (or parameter set) is rejected: ``reason`` names a REASONS entry."""

    def __init__(self, reason: str, path: str, message: str = ""):
        self.reason = reason
        self.code = REASON_CODE[reason]
        self.path = path
        super().__init__(f"{path}: {message or dict(REASONS)[reason]} [{reason}]")


class ParamError(ValueError):
    """A parameter file is invalid: ``path`` is the field (e.g. ``joint[2].fuzzy.rules[4]``)."""

    def __init__(self, path: str, message: str, reason: str | None = None):
        self.path = path
        self.reason = reason
        super().__init__(f"{path}: {message}" + (f" [{reason}]" if reason else ""))


# ---- the schema ------------------------------------------------------------------------


# Fields and blocks are the schema framework's (beearm.schema), shared with the protocol
# and the register map: a Field's unit is its Q-format, `valid` its validity rule; a
# Block(name, fields, cstruct) is a layout the firmware decodes into the C struct cstruct.
Field = schema.Field
Block = schema.Layout


S = fracop.MAX_SECTIONS


def _fracop_fields(op: str, sym: str, kind: int) -> tuple[Field, ...]:
    return (
        Field(f"{op}.kind", "i32", "int", f"operator kind ({'integral D^-λ' if kind < 0 else 'derivative D^μ'})", valid=f"= {kind}"),
        Field(f"{op}.order", "i32", "Q16.16", f"{sym} (information and check; realised by the coefficients)", valid="[0.05, 1.95]; = 1.0 ⇔ n_sections = 0"),
        Field(f"{op}.n_sections", "i32", "int", "Oustaloup sections in use (0: integer order)", valid=f"0..{S}"),
        Field(f"{op}.gain_m", "i32", "int", "output gain mantissa (gain = m·2^-shift)", valid="> 0"),
        Field(f"{op}.gain_shift", "i32", "int", "output gain shift", valid="[1, 62]"),
        Field(f"{op}.b0", "i32", "Q2.30", "section numerator b0", count=S, valid="|b0| ≤ 1.0; 0 beyond n_sections"),
        Field(f"{op}.b1", "i32", "Q2.30", "section numerator b1", count=S, valid="|b1| ≤ 1.0; 0 beyond n_sections"),
        Field(f"{op}.a1", "i32", "Q2.30", "section pole: y = b0·x + b1·x₁ − a1·y₁", count=S, valid="|a1| < 1.0; 0 beyond n_sections"),
    )


HEADER = Block("header", (
    Field("magic", "u32", "bytes", "identifies a beearm table image", valid="'BKTB' = 0x%08X" % MAGIC),
    Field("version", "u16", "int", "schema version", valid=f"= {VERSION}"),
    Field("header_size", "u16", "bytes", "offset of the first joint record", valid=f"= {HEADER_SIZE}"),
    Field("total_length", "u32", "bytes", "image length including the CRC", valid="= bytes received = header + joints + 4"),
    Field("joint_count", "u16", "int", "joint records that follow", valid=f"= {N_JOINTS}"),
    Field("kind", "u16", "enum", "controller kind (selects the record layout)", valid="1 PID, 2 FUZZY_PID, 3 FOPID"),
    Field("joint_size", "u32", "bytes", "bytes per joint record", valid="= record size of kind"),
    Field("ts_ns", "u32", "ns", "sample period the operators were designed for", valid=f"[{TS_NS_MIN}, {TS_NS_MAX}]"),
    Field("flags", "u32", "bits", "reserved flag bits", valid="= 0"),
    Field("reserved", "u32", "", "reserved", valid="= 0"),
), "")

CONTROLLER = Block("controller", (
    *_fracop_fields("integral", "λ", fracop.INTEGRAL),
    *_fracop_fields("derivative", "μ", fracop.DERIVATIVE),
    Field("kp", "i32", "Q16.16 duty/rad", "base Kp (PID gain; fuzzy fallback)", valid="≥ 0"),
    Field("ki", "i32", "Q16.16 duty/(rad·s^λ)", "base Ki", valid="≥ 0"),
    Field("kd", "i32", "Q16.16 duty·s^μ/rad", "base Kd", valid="≥ 0"),
    Field("d_alpha", "i32", "Q2.30", "derivative low-pass y += α(x − y); 1.0 = none", valid="(0, 1.0]"),
    Field("d_source", "i32", "enum", "D acts on: 0 e = q_ref − q; 1 −q (no set-point kick); 2 q̇_ref − q̇ (the profile's q̇_ref)", valid="0, 1 or 2"),
    Field("i_band", "i32", "Q16.16 rad", "integral separation: the integrator's input is e while |e| ≤ i_band, 0 outside; 0 = integrate always", valid="[0, 2]"),
    Field("u_min", "i32", "Q16.16 duty", "output lower limit", valid="[-1.0, u_max)"),
    Field("u_max", "i32", "Q16.16 duty", "output upper limit", valid="(u_min, 1.0]"),
), "bk_fopid_params_t")

LIMITS = Block("limits", (
    Field("pos_min", "i32", "Q16.16 rad", "soft position limit (supervisor)", valid="< pos_max"),
    Field("pos_max", "i32", "Q16.16 rad", "soft position limit (supervisor)", valid="> pos_min"),
    Field("vel_max", "i32", "Q16.16 rad/s", "speed limit (supervisor)", valid="> 0"),
    Field("err_max", "i32", "Q16.16 rad", "following-error limit (supervisor)", valid="> 0"),
), "bk_joint_limits_t")

FUZZY = Block("fuzzy", (
    Field("scale_e", "i32", "Q16.16 1/rad", "input scaling k_e: x_e = sat(k_e·e)", valid="> 0"),
    Field("scale_de", "i32", "Q16.16 s/rad", "input scaling k_ė: x_ė = sat(k_ė·ė)", valid="> 0"),
    Field("c_e", "i32", "Q2.30", "centres of e's sets NL..PL", count=fz.N_SETS, valid="[-1, 1], increasing"),
    Field("w_e", "i32", "Q2.30", "half-widths of e's sets", count=fz.N_SETS, valid="[1/64, 1]; see MF rules"),
    Field("c_de", "i32", "Q2.30", "centres of ė's sets NL..PL", count=fz.N_SETS, valid="[-1, 1], increasing"),
    Field("w_de", "i32", "Q2.30", "half-widths of ė's sets", count=fz.N_SETS, valid="[1/64, 1]; see MF rules"),
    Field("rule_mask", "u64", "bits", "bit 7·i_e + i_ė: that grid cell holds a rule (L = popcount)", valid="≠ 0, bits 0..48 only"),
    Field("rule_k", "i32", "Q16.16", "consequents (Kp, Ki, Kd) per cell, row-major (i_e, i_ė, gain)", count=3 * fz.N_CELLS, valid="≥ 0; 0 where no rule"),
), "bk_fuzzy_params_t")


# Feedforward (docs/control.md "Feedforward"): every value Q8.24 (±128,
# LSB 6·10⁻⁸), converted exactly to double by the firmware's feedforward (fw/src/feedforward.c).
FF_FRAC = 24
FF_ONE = 1 << FF_FRAC
FF_LIMITS = {  # name: (lo, hi) in physical units, inclusive; the raw bounds are these × 2^24
    "ff_tau": (-64.0, 64.0),
    "ff_v": (-64.0, 64.0),
    "ff_c": (-1.0, 1.0),
    "ff_c_vel": (1.0 / 1024, 64.0),
    "ff_a": (-64.0, 64.0),
}
FF_C_VEL_DEFAULT = 0.01  # rad/s: the Coulomb ramp's half-width when a file does not say
GRAVITY_MAX = 100.0      # |m| kg, |h| kg·m (a min-norm least-squares θ_g may be negative)
FF_RAW = {k: (int(round(lo * FF_ONE)), int(round(hi * FF_ONE))) for k, (lo, hi) in FF_LIMITS.items()}
GRAVITY_RAW = int(round(GRAVITY_MAX * FF_ONE))

# Integral separation (docs/control.md "Integral separation"): the controller block's
# i_band, Q16.16 rad.  0 = the integrator sees e always (the paper's structure, tables
# before version 3); > 0: it sees e while |e| ≤ i_band and 0 outside.  2 rad bounds any
# useful band (a joint's travel) and keeps −i_band far from int32's edge.
I_BAND_MAX = 2.0
I_BAND_RAW = int(round(I_BAND_MAX * fx.ONE_SIG))

FEEDFORWARD = Block("feedforward", (
    Field("ff_tau", "i32", "Q8.24 duty/(N·m)", "gravity: u += ff_tau·g_j(q_ref) (= R/(Kt·G·V_bus))", valid="[-64, 64]"),
    Field("ff_v", "i32", "Q8.24 duty·s/rad", "back-EMF + viscous: u += ff_v·q̇_ref", valid="[-64, 64]"),
    Field("ff_c", "i32", "Q8.24 duty", "Coulomb: u += ff_c·sat(q̇_ref/ff_c_vel, ±1)", valid="[-1, 1]"),
    Field("ff_c_vel", "i32", "Q8.24 rad/s", "Coulomb ramp half-width", valid="[1/1024, 64]"),
    Field("ff_a", "i32", "Q8.24 duty·s²/rad", "inertia (diagonal): u += ff_a·q̈_ref", valid="[-64, 64]"),
), "bk_ff_joint_t")

GRAVITY = Block("gravity", (
    Field("theta", "i32", "Q8.24 kg, kg·m", "θ_g: per link i = 1..6 [m_i, h_i,x, h_i,y, h_i,z], h_i = m_i·c_i in D-H frame i (metres)",
          count=4 * N_JOINTS, valid="|·| ≤ 100"),
), "")


def joint_blocks(kind: int) -> tuple[Block, ...]:
    return (CONTROLLER, LIMITS, FEEDFORWARD, FUZZY) if kind in FUZZY_KINDS else (CONTROLLER, LIMITS, FEEDFORWARD)


def joint_size(kind: int) -> int:
    return sum(b.size for b in joint_blocks(kind))


def image_size(kind: int, joints: int = N_JOINTS) -> int:
    return HEADER_SIZE + joints * joint_size(kind) + GRAVITY.size + CRC_SIZE


assert HEADER.size == HEADER_SIZE


# ---- the integer table (what the image holds) ------------------------------------------


@dataclass
class Table:
    """A decoded / to-be-encoded image: ``joints[j][block][field]`` → int or list[int]."""

    kind: int
    ts_ns: int
    joints: list[dict[str, dict[str, int | list[int]]]] = field(default_factory=list)
    gravity: list[int] = field(default_factory=lambda: [0] * (4 * N_JOINTS))  # θ_g, Q8.24

    @property
    def has_ff(self) -> bool:
        """Any feedforward term non-zero (the firmware skips the feedforward otherwise)."""
        return any(self.gravity) or any(jt["feedforward"][k] for jt in self.joints
                                        for k in ("ff_tau", "ff_v", "ff_c", "ff_a"))

    def fuzzy(self, j: int) -> fz.Fuzzy | None:
        """Joint j's scheduler in the reference model's form (None for PID)."""
        if self.kind not in FUZZY_KINDS:
            return None
        return fuzzy_from_block(self.joints[j]["fuzzy"], self.joints[j]["controller"])


def fuzzy_from_block(fb: dict, cb: dict) -> fz.Fuzzy:
    rk = fb["rule_k"]
    rules = {}
    for k in range(fz.N_CELLS):
        if (fb["rule_mask"] >> k) & 1:
            rules[(k // fz.N_SETS, k % fz.N_SETS)] = tuple(rk[3 * k: 3 * k + 3])
    return fz.Fuzzy(
        scale_e=fb["scale_e"], scale_de=fb["scale_de"],
        c_e=list(fb["c_e"]), w_e=list(fb["w_e"]), c_de=list(fb["c_de"]), w_de=list(fb["w_de"]),
        rules=rules, fallback=(cb["kp"], cb["ki"], cb["kd"]),
    )


def encode(t: Table, *, check: bool = True) -> bytes:
    """The image of ``t``; ``check=False`` skips validation (tests build bad images)."""
    if check:
        validate_table(t)
    body = bytearray()
    for j in t.joints:
        for b in joint_blocks(t.kind):
            body += b.pack(j[b.name])
    body += GRAVITY.pack({"theta": t.gravity})
    js = joint_size(t.kind) if t.kind in KIND_NAMES else ((len(body) - GRAVITY.size) // max(1, len(t.joints)))
    total = HEADER_SIZE + len(body) + CRC_SIZE
    head = HEADER.pack(dict(
        magic=MAGIC, version=VERSION, header_size=HEADER_SIZE, total_length=total,
        joint_count=len(t.joints), kind=t.kind, joint_size=js, ts_ns=t.ts_ns, flags=0, reserved=0,
    ))
    img = head + bytes(body)
    return img + struct.pack("<I", zlib.crc32(img))


def reseal(img: bytes | bytearray) -> bytes:
    """Recompute the trailing CRC (tests: a corrupted field behind a valid CRC)."""
    img = bytes(img[:-CRC_SIZE])
    return img + struct.pack("<I", zlib.crc32(img))


def parse(img: bytes) -> Table:
    """Decode and validate an image exactly as the firmware does (raises TableError)."""
    n = len(img)
    if n < HEADER_SIZE + CRC_SIZE:
        raise TableError("TOO_SHORT", "image", f"{n} bytes")
    h = HEADER.unpack(img, 0)
    if h["magic"] != MAGIC:
        raise TableError("BAD_MAGIC", "header.magic")
    if h["version"] != VERSION:
        raise TableError("BAD_VERSION", "header.version", f"version {h['version']}, firmware reads {VERSION}")
    if h["header_size"] != HEADER_SIZE:
        raise TableError("BAD_HEADER_SIZE", "header.header_size")
    if h["total_length"] != n:
        raise TableError("BAD_LENGTH", "header.total_length", f"says {h['total_length']}, got {n} bytes")
    (crc,) = struct.unpack_from("<I", img, n - CRC_SIZE)
    if zlib.crc32(img[: n - CRC_SIZE]) != crc:
        raise TableError("BAD_CRC", "crc32")
    kind = h["kind"]
    if kind not in KIND_NAMES:
        raise TableError("BAD_KIND", "header.kind", f"kind {kind}")
    if h["joint_count"] != N_JOINTS:
        raise TableError("BAD_JOINT_COUNT", "header.joint_count", f"{h['joint_count']} joints, firmware has {N_JOINTS}")
    if h["joint_size"] != joint_size(kind):
        raise TableError("BAD_JOINT_SIZE", "header.joint_size")
    if n != image_size(kind):
        raise TableError("BAD_LENGTH", "header.total_length", f"{n} bytes, kind {KIND_NAMES[kind]} needs {image_size(kind)}")
    if h["flags"] != 0 or h["reserved"] != 0:
        raise TableError("RESERVED_NONZERO", "header.flags")
    if not TS_NS_MIN <= h["ts_ns"] <= TS_NS_MAX:
        raise TableError("BAD_TS", "header.ts_ns", f"{h['ts_ns']} ns")
    t = Table(kind=kind, ts_ns=h["ts_ns"])
    off = HEADER_SIZE
    for _ in range(N_JOINTS):
        j = {}
        for b in joint_blocks(kind):
            j[b.name] = b.unpack(img, off)
            off += b.size
        t.joints.append(j)
    t.gravity = GRAVITY.unpack(img, off)["theta"]
    validate_table(t)
    return t


# ---- semantic validation (mirrors bk_fopid_validate, bk_fuzzy_init, tables.c) ----------


def _check_fracop(c: dict, kind: int, path: str) -> None:
    if c["kind"] != kind:
        raise TableError("FRAC_KIND", f"{path}.kind")
    if not 0 <= c["n_sections"] <= S:
        raise TableError("FRAC_SECTIONS", f"{path}.n_sections")
    if not fracop.ORDER_MIN_Q16 <= c["order"] <= fracop.ORDER_MAX_Q16:
        raise TableError("FRAC_ORDER", f"{path}.order")
    if (c["n_sections"] == 0) != (c["order"] == fx.ONE_SIG):
        raise TableError("FRAC_ORDER", f"{path}.order", "integer order ⇔ no sections")
    if c["gain_m"] <= 0 or not fracop.SHIFT_MIN <= c["gain_shift"] <= fracop.SHIFT_MAX:
        raise TableError("FRAC_GAIN", f"{path}.gain_m")
    for i in range(S):
        b0, b1, a1 = c["b0"][i], c["b1"][i], c["a1"][i]
        if i >= c["n_sections"]:
            if b0 or b1 or a1:
                raise TableError("FRAC_COEF", f"{path}.b0[{i}]", "unused section slot not zero")
            continue
        if abs(b0) > fx.ONE_COEF or abs(b1) > fx.ONE_COEF:
            raise TableError("FRAC_COEF", f"{path}.b0[{i}]")
        if abs(a1) > fx.ONE_COEF - 1:
            raise TableError("FRAC_UNSTABLE", f"{path}.a1[{i}]")


def _check_controller(c: dict, path: str) -> None:
    _check_fracop({k.split(".", 1)[1]: v for k, v in c.items() if k.startswith("integral.")},
                  fracop.INTEGRAL, f"{path}.integral")
    _check_fracop({k.split(".", 1)[1]: v for k, v in c.items() if k.startswith("derivative.")},
                  fracop.DERIVATIVE, f"{path}.derivative")
    for g in ("kp", "ki", "kd"):
        if c[g] < 0:
            raise TableError("GAIN_RANGE", f"{path}.{g}")
    if not 0 < c["d_alpha"] <= fx.ONE_COEF:
        raise TableError("D_ALPHA", f"{path}.d_alpha")
    if c["d_source"] not in (0, 1, 2):
        raise TableError("D_SOURCE", f"{path}.d_source")
    if not 0 <= c["i_band"] <= I_BAND_RAW:
        raise TableError("I_BAND", f"{path}.i_band")
    if not (-fx.DUTY_FULL <= c["u_min"] < c["u_max"] <= fx.DUTY_FULL):
        raise TableError("OUTPUT_LIMITS", f"{path}.u_min")


def _check_fuzzy(fb: dict, cb: dict, path: str) -> None:
    m = fb["rule_mask"]
    rk = fb["rule_k"]
    # same order as bk_fuzzy_init
    f = fz.Fuzzy(fb["scale_e"], fb["scale_de"], fb["c_e"], fb["w_e"], fb["c_de"], fb["w_de"],
                 rules={}, fallback=(cb["kp"], cb["ki"], cb["kd"]))
    try:
        for name in ("scale_e", "scale_de"):
            if getattr(f, name) <= 0:
                raise fz.FuzzyError("SCALE_RANGE", f"{path}.{name}", "input scale must be > 0")
        fz._validate_sets(f.c_e, f.w_e, path, "_e")
        fz._validate_sets(f.c_de, f.w_de, path, "_de")
    except fz.FuzzyError as exc:
        raise TableError(exc.reason, exc.path, str(exc).split(": ", 1)[1].rsplit(" [", 1)[0]) from None
    if m == 0:
        raise TableError("RULE_EMPTY", f"{path}.rule_mask")
    if m >> fz.N_CELLS:
        raise TableError("RULE_MASK", f"{path}.rule_mask")
    for k in range(fz.N_CELLS):
        present = (m >> k) & 1
        for g in range(3):
            v = rk[3 * k + g]
            if not present and v != 0:
                raise TableError("RULE_UNUSED_NONZERO", f"{path}.rule_k[{3 * k + g}]")
            if v < 0:
                raise TableError("GAIN_RANGE", f"{path}.rule_k[{3 * k + g}]")


def validate_table(t: Table) -> None:
    if t.kind not in KIND_NAMES:
        raise TableError("BAD_KIND", "kind")
    if len(t.joints) != N_JOINTS:
        raise TableError("BAD_JOINT_COUNT", "joints")
    if not TS_NS_MIN <= t.ts_ns <= TS_NS_MAX:
        raise TableError("BAD_TS", "ts_ns")
    for j, jt in enumerate(t.joints):
        c = jt["controller"]
        _check_controller(c, f"joint[{j}].controller")
        if t.kind != KINDS["fopid"] and (c["integral.order"] != fx.ONE_SIG or c["derivative.order"] != fx.ONE_SIG):
            raise TableError("KIND_ORDER", f"joint[{j}].controller.integral.order")
        lim = jt["limits"]
        if not (lim["pos_min"] < lim["pos_max"] and lim["vel_max"] > 0 and lim["err_max"] > 0):
            raise TableError("JOINT_LIMITS", f"joint[{j}].limits")
        _check_ff(jt["feedforward"], f"joint[{j}].feedforward")
        if t.kind in FUZZY_KINDS:
            _check_fuzzy(jt["fuzzy"], c, f"joint[{j}].fuzzy")
    for i, v in enumerate(t.gravity):
        if not -GRAVITY_RAW <= v <= GRAVITY_RAW:
            raise TableError("GRAVITY_RANGE", f"gravity.theta[{i}]")


def _check_ff(ff: dict, path: str) -> None:
    """Same order as fw/src/tables.c check_ff: the block's fields in schema order."""
    for f in FEEDFORWARD.fields:
        lo, hi = FF_RAW[f.name]
        if not lo <= ff[f.name] <= hi:
            raise TableError("FF_RANGE", f"{path}.{f.name}")


# ---- parameter files → Table -----------------------------------------------------------

# key: (type, required-for-kinds, doc) — the parameter file format (docs/tables.md)
JOINT_KEYS: dict[str, tuple[str, str]] = {
    "kp": ("number ≥ 0", "proportional gain, duty per rad"),
    "ki": ("number ≥ 0", "integral gain, duty per rad·s^λ"),
    "kd": ("number ≥ 0", "derivative gain, duty·s^μ per rad"),
    "lambda": ("number in [0.05, 1.95]", "integral order λ (FOPID; must be 1 or absent otherwise)"),
    "mu": ("number in [0.05, 1.95]", "derivative order μ (FOPID; must be 1 or absent otherwise)"),
    "n_sections": ("int 1..8", "Oustaloup sections per fractional operator (default 6)"),
    "d_cutoff_hz": ("number ≥ 0", "derivative low-pass cut-off; 0 = no filter"),
    "d_source": ('"error", "measurement" or "velocity"', "derivative on e, on −measured (no set-point kick; default), or on q̇_ref − q̇"),
    "d_on_measurement": ("bool", "schema version 1's form of d_source: true = measurement, false = error"),
    "i_band": (f"number in [0, {I_BAND_MAX:g}] (rad)", "integral separation: the integrator integrates e only while |e| ≤ i_band (0 outside); 0 = always (default)"),
    "u_min": ("number in [-1, 1]", "output lower limit, fraction of full duty"),
    "u_max": ("number in [-1, 1]", "output upper limit, fraction of full duty"),
    "pos_min": ("number (rad)", "soft position limit"),
    "pos_max": ("number (rad)", "soft position limit"),
    "vel_max": ("number > 0 (rad/s)", "speed limit"),
    "err_max": ("number > 0 (rad)", "following-error limit"),
    "fuzzy": ("table", "fuzzy scheduler (FUZZY_PID, FOPID)"),
    "name": ("string", "joint name (information only, [[joint]] entries)"),
}
D_SOURCE_ERROR, D_SOURCE_MEASUREMENT, D_SOURCE_VELOCITY = 0, 1, 2
D_SOURCES = {"error": D_SOURCE_ERROR, "measurement": D_SOURCE_MEASUREMENT, "velocity": D_SOURCE_VELOCITY}
FF_KEYS: dict[str, tuple[str, str]] = {
    "gravity": ("6 rows [m, hx, hy, hz], each in [-100, 100]", "θ_g: link i's mass (kg) and first moment h_i = m_i·c_i (kg·m) in D-H frame i (metres)"),
    "ff_tau": ("6 numbers in [-64, 64]", "duty per N·m of joint torque (gravity term; = R/(Kt·G·V_bus))"),
    "ff_v": ("6 numbers in [-64, 64]", "duty·s/rad: back-EMF + viscous (≈ (Ke·G + R·b/(Kt·G))/V_bus)"),
    "ff_c": ("6 numbers in [-1, 1]", "duty: Coulomb (≈ ff_tau·τ_c)"),
    "ff_c_vel": ("6 numbers in [1/1024, 64]", f"rad/s: the Coulomb term's linear ramp below this speed (default {FF_C_VEL_DEFAULT})"),
    "ff_a": ("6 numbers in [-64, 64]", "duty·s²/rad: inertia (≈ ff_tau·(M_jj + J_rotor·G²))"),
}
FUZZY_KEYS: dict[str, tuple[str, str]] = {
    "scale_e": ("number > 0 (1/rad)", "e that maps to the normalised ±1 is 1/scale_e"),
    "scale_de": ("number > 0 (s/rad)", "ė that maps to ±1 is 1/scale_de"),
    "centres_e": ("7 numbers", "centres of NL..PL for e (normalised)"),
    "widths_e": ("7 numbers", "half-widths for e (normalised)"),
    "centres_de": ("7 numbers", "centres for ė"),
    "widths_de": ("7 numbers", "half-widths for ė"),
    "rules": ("list of [e_set, de_set, fkp, fki, fkd]", "rule (e_set, ė_set) → gains = factors × the joint's kp, ki, kd"),
}


def load_params(path: str | Path) -> dict:
    """Read a TOML or JSON parameter file (by suffix; TOML otherwise)."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ParamError(str(p), f"cannot read: {exc.strerror}") from None
    try:
        if p.suffix.lower() == ".json":
            return json.loads(raw)
        return tomllib.loads(raw.decode("utf-8"))
    except (ValueError, UnicodeDecodeError) as exc:  # JSONDecodeError, TOMLDecodeError
        raise ParamError(str(p), f"not valid {'JSON' if p.suffix.lower() == '.json' else 'TOML'}: {exc}") from None


def _num(d: dict, key: str, path: str, lo=None, hi=None, lo_open=False, default=None) -> float:
    if key not in d:
        if default is not None:
            return default
        raise ParamError(f"{path}.{key}", "missing")
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ParamError(f"{path}.{key}", f"must be a finite number, not {v!r}")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ParamError(f"{path}.{key}", f"{v} must be {'>' if lo_open else '≥'} {lo}")
    if hi is not None and v > hi:
        raise ParamError(f"{path}.{key}", f"{v} must be ≤ {hi}")
    return float(v)


def _q16_gain(v: float, path: str) -> int:
    raw = fx.to_q16(v)
    if v * fx.ONE_SIG > fx.INT32_MAX:
        raise ParamError(path, f"{v} does not fit Q16.16 (max {fx.INT32_MAX / fx.ONE_SIG:.2f})")
    return raw


def _vec(d: dict, key: str, path: str) -> list[int]:
    v = d.get(key)
    if not isinstance(v, list) or len(v) != fz.N_SETS:
        raise ParamError(f"{path}.{key}", f"must be a list of {fz.N_SETS} numbers")
    out = []
    for i, x in enumerate(v):
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or abs(x) > 2:
            raise ParamError(f"{path}.{key}[{i}]", f"must be a number in [-2, 2], not {x!r}")
        out.append(fx.to_q30(x))
    return out


def _fuzzy_block(d, path: str, kp: int, ki: int, kd: int) -> dict:
    if not isinstance(d, dict):
        raise ParamError(path, "missing (FUZZY_PID and FOPID need a fuzzy table)")
    for k in d:
        if k not in FUZZY_KEYS:
            raise ParamError(f"{path}.{k}", "unknown key")
    sc = {}
    for k in ("scale_e", "scale_de"):
        v = _num(d, k, path, lo=0, lo_open=True, hi=32767)
        sc[k] = fx.to_q16(v)
        if sc[k] <= 0:
            raise ParamError(f"{path}.{k}", f"{v} rounds to 0 in Q16.16")
    rules = d.get("rules")
    if not isinstance(rules, list) or not rules:
        raise ParamError(f"{path}.rules", "must be a non-empty list of [e_set, de_set, fkp, fki, fkd]", "RULE_EMPTY")
    mask = 0
    rk = [0] * (3 * fz.N_CELLS)
    for r, rule in enumerate(rules):
        rp = f"{path}.rules[{r}]"
        if not isinstance(rule, list) or len(rule) != 5:
            raise ParamError(rp, "must be [e_set, de_set, fkp, fki, fkd]")
        idx = []
        for s in rule[:2]:
            if s not in fz.SET_NAMES:
                raise ParamError(rp, f"set {s!r} is not one of {', '.join(fz.SET_NAMES)}")
            idx.append(fz.SET_NAMES.index(s))
        cell = idx[0] * fz.N_SETS + idx[1]
        if (mask >> cell) & 1:
            raise ParamError(rp, f"duplicate rule for cell ({rule[0]}, {rule[1]})")
        mask |= 1 << cell
        for g, (fac, base) in enumerate(zip(rule[2:], (kp, ki, kd))):
            if isinstance(fac, bool) or not isinstance(fac, (int, float)) or not math.isfinite(fac) or fac < 0:
                raise ParamError(rp, f"gain factor {fac!r} must be a number ≥ 0", "GAIN_RANGE")
            v = int(math.floor(base * fac + 0.5))
            if v > fx.INT32_MAX:
                raise ParamError(rp, "scheduled gain does not fit Q16.16", "GAIN_RANGE")
            rk[3 * cell + g] = v
    blk = dict(scale_e=sc["scale_e"], scale_de=sc["scale_de"],
               c_e=_vec(d, "centres_e", path), w_e=_vec(d, "widths_e", path),
               c_de=_vec(d, "centres_de", path), w_de=_vec(d, "widths_de", path),
               rule_mask=mask, rule_k=rk)
    try:
        _check_fuzzy(blk, dict(kp=kp, ki=ki, kd=kd), path)
    except TableError as exc:
        # name the parameter-file key (centres_e / widths_de ...) the check points at
        raise ParamError(exc.path, str(exc).split(": ", 1)[1].rsplit(" [", 1)[0], exc.reason) from None
    return blk


def _joint(d: dict, kind: int, ts: float, index: int, path: str, ff: dict) -> dict:
    for k in d:
        if k not in JOINT_KEYS:
            raise ParamError(f"{path}.{k}", "unknown key")
    kp = _q16_gain(_num(d, "kp", path, lo=0), f"{path}.kp")
    ki = _q16_gain(_num(d, "ki", path, lo=0), f"{path}.ki")
    kd = _q16_gain(_num(d, "kd", path, lo=0), f"{path}.kd")
    frac = kind == KINDS["fopid"]
    lam = _num(d, "lambda", path, default=1.0)
    mu = _num(d, "mu", path, default=1.0)
    if not frac and (lam != 1.0 or mu != 1.0):
        raise ParamError(f"{path}.lambda", f"{KIND_NAMES[kind]} tables have integer orders: λ = μ = 1", "KIND_ORDER")
    n = d.get("n_sections", fracop.DEFAULT_SECTIONS)
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= S:
        raise ParamError(f"{path}.n_sections", f"must be an integer 1..{S}")
    ops = {}
    for key, q, op_kind in (("lambda", lam, fracop.INTEGRAL), ("mu", mu, fracop.DERIVATIVE)):
        try:
            ops[key] = fracop.design(q, ts, op_kind, n_sections=n)
        except (ValueError, AssertionError) as exc:
            raise ParamError(f"{path}.{key}", str(exc), "FRAC_ORDER") from None
    fc = _num(d, "d_cutoff_hz", path, lo=0, default=0.0)
    alpha = fx.ONE_COEF if fc == 0 else min(fx.ONE_COEF, max(1, fx.to_q30(1.0 - math.exp(-2 * math.pi * fc * ts))))
    if "d_source" in d and "d_on_measurement" in d:
        raise ParamError(f"{path}.d_source", "give d_source or the older d_on_measurement, not both")
    if "d_on_measurement" in d:  # schema version 1's bool: true = measurement, false = error
        don = d["d_on_measurement"]
        if not isinstance(don, bool):
            raise ParamError(f"{path}.d_on_measurement", "must be true or false")
        dsrc = D_SOURCE_MEASUREMENT if don else D_SOURCE_ERROR
    else:
        dsrc = d.get("d_source", "measurement")
        if dsrc not in D_SOURCES:
            raise ParamError(f"{path}.d_source", f"must be one of {', '.join(D_SOURCES)}, not {dsrc!r}", "D_SOURCE")
        dsrc = D_SOURCES[dsrc]
    ib = d.get("i_band", 0.0)
    if isinstance(ib, bool) or not isinstance(ib, (int, float)) or not math.isfinite(ib) or not 0 <= ib <= I_BAND_MAX:
        raise ParamError(f"{path}.i_band", f"{ib!r} must be a number in [0, {I_BAND_MAX:g}] rad (0 = integrate always)", "I_BAND")
    i_band = fx.to_q16(float(ib))
    u_min = fx.to_q16(_num(d, "u_min", path, lo=-1, hi=1, default=-1.0))
    u_max = fx.to_q16(_num(d, "u_max", path, lo=-1, hi=1, default=1.0))
    if not u_min < u_max:
        raise ParamError(f"{path}.u_min", "u_min must be < u_max", "OUTPUT_LIMITS")
    ctrl = {}
    for op, c in (("integral", ops["lambda"]), ("derivative", ops["mu"])):
        for k, v in c.as_dict().items():
            ctrl[f"{op}.{k}"] = list(v) if isinstance(v, list) else v
    ctrl.update(kp=kp, ki=ki, kd=kd, d_alpha=alpha, d_source=dsrc, i_band=i_band, u_min=u_min, u_max=u_max)
    lim = {}
    geo = dh.JOINT_LIMITS_RAD[index]  # the geometry's limits unless the file narrows them
    for k, dflt in (("pos_min", geo[0]), ("pos_max", geo[1])):
        lim[k] = fx.to_q16(_num(d, k, path, lo=-32767, hi=32767, default=dflt))
    for k in ("vel_max", "err_max"):
        lim[k] = fx.to_q16(_num(d, k, path, lo=0, lo_open=True, hi=32767))
    if not lim["pos_min"] < lim["pos_max"]:
        raise ParamError(f"{path}.pos_min", "pos_min must be < pos_max", "JOINT_LIMITS")
    if lim["vel_max"] <= 0 or lim["err_max"] <= 0:
        raise ParamError(f"{path}.vel_max", "vel_max and err_max must be ≥ 1 LSB", "JOINT_LIMITS")
    j = {"controller": ctrl, "limits": lim, "feedforward": dict(ff)}
    if kind in FUZZY_KINDS:
        j["fuzzy"] = _fuzzy_block(d.get("fuzzy"), f"{path}.fuzzy", kp, ki, kd)
    elif "fuzzy" in d:
        raise ParamError(f"{path}.fuzzy", "a PID table has no fuzzy scheduler")
    return j


def _ff_value(v, path: str, lo: float, hi: float, reason: str) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ParamError(path, f"must be a finite number, not {v!r}", reason)
    if not lo <= v <= hi:
        raise ParamError(path, f"{v} outside [{lo:g}, {hi:g}]", reason)
    return fx.to_fixed(float(v), FF_FRAC)


def _feedforward(d) -> tuple[list[dict], list[int]]:
    """The [feedforward] section → six feedforward blocks and θ_g (Q8.24); absent → zero
    feedforward (ff_c_vel at its default, every term 0: the old behaviour)."""
    zero = {k: 0 for k in FF_LIMITS}
    zero["ff_c_vel"] = fx.to_fixed(FF_C_VEL_DEFAULT, FF_FRAC)
    joints = [dict(zero) for _ in range(N_JOINTS)]
    gravity = [0] * (4 * N_JOINTS)
    if d is None:
        return joints, gravity
    if not isinstance(d, dict):
        raise ParamError("feedforward", "must be a table")
    for k in d:
        if k not in FF_KEYS:
            raise ParamError(f"feedforward.{k}", f"unknown key (expected {', '.join(FF_KEYS)})")
    for k, (lo, hi) in FF_LIMITS.items():
        if k not in d:
            continue
        v = d[k]
        if not isinstance(v, list) or len(v) != N_JOINTS:
            raise ParamError(f"feedforward.{k}", f"must be a list of {N_JOINTS} numbers (one per joint)")
        for j, x in enumerate(v):
            joints[j][k] = _ff_value(x, f"feedforward.{k}[{j}]", lo, hi, "FF_RANGE")
    if "gravity" in d:
        g = d["gravity"]
        if not isinstance(g, list) or len(g) != N_JOINTS or not all(isinstance(r, list) and len(r) == 4 for r in g):
            raise ParamError("feedforward.gravity", f"must be {N_JOINTS} rows [m, hx, hy, hz] (kg, kg·m, D-H frame i)")
        for i, row in enumerate(g):
            for c, x in enumerate(row):
                gravity[4 * i + c] = _ff_value(x, f"feedforward.gravity[{i}][{c}]", -GRAVITY_MAX, GRAVITY_MAX,
                                               "GRAVITY_RANGE")
    return joints, gravity


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(base[k], v) if isinstance(v, dict) and isinstance(base.get(k), dict) else v
    return out


def from_params(p: dict) -> Table:
    """Quantise and validate a parameter set (as loaded from TOML/JSON) into a Table."""
    if not isinstance(p, dict):
        raise ParamError("<file>", "top level must be a table / object")
    for k in p:
        if k not in ("kind", "ts", "defaults", "joint", "feedforward"):
            raise ParamError(k, "unknown key (expected kind, ts, defaults, joint, feedforward)")
    kind_name = p.get("kind")
    if kind_name not in KINDS:
        raise ParamError("kind", f"must be one of {', '.join(KINDS)}, not {kind_name!r}", "BAD_KIND")
    kind = KINDS[kind_name]
    if "ts" not in p:
        raise ParamError("ts", "missing (sample period in s)", "BAD_TS")
    ts = p["ts"]
    if isinstance(ts, bool) or not isinstance(ts, (int, float)) or not TS_NS_MIN * 1e-9 <= ts <= TS_NS_MAX * 1e-9:
        raise ParamError("ts", f"{ts!r} must be a sample period in [1e-5, 0.01] s", "BAD_TS")
    ts_ns = int(round(ts * 1e9))
    ts = ts_ns * 1e-9
    defaults = p.get("defaults", {})
    if not isinstance(defaults, dict):
        raise ParamError("defaults", "must be a table")
    joints = p.get("joint", [{}] * N_JOINTS)
    if not isinstance(joints, list) or len(joints) != N_JOINTS or not all(isinstance(j, dict) for j in joints):
        raise ParamError("joint", f"must be exactly {N_JOINTS} [[joint]] tables (or absent)", "BAD_JOINT_COUNT")
    ff_joints, gravity = _feedforward(p.get("feedforward"))
    t = Table(kind=kind, ts_ns=ts_ns, gravity=gravity)
    for i, jo in enumerate(joints):
        t.joints.append(_joint(_merge(defaults, jo), kind, ts, i, f"joint[{i}]", ff_joints[i]))
    validate_table(t)  # the parser's own checks: a file that passes here loads on the board
    return t


def build(path: str | Path) -> bytes:
    """Parameter file → image (validated)."""
    return encode(from_params(load_params(path)))


def default_image(kind: str) -> bytes:
    return build(DEFAULT_FILES[kind])


def file_header(path: str | Path) -> str:
    """The leading comment block of a parameter file (a tuned file's provenance), unprefixed."""
    lines = []
    for line in Path(path).read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        lines.append(line[1:].strip())
    return "\n".join(lines).strip()


# ---- generated files: C layout, compiled-in defaults, docs/tables.md -------------------

_CT = {"i32": "I32", "u16": "U16", "u32": "U32", "u64": "U64"}


def _c_ident(name: str) -> str:
    return name.replace(".", "_").upper()


def _layout_header() -> str:
    L = [
        "/* GENERATED by `make generate` from host/beearm/tables.py (the table schema) -- do not edit.",
        " * Byte layout of the controller table image (little-endian), reason codes, and one",
        " * X-macro per joint block: X(member, offset, count, type) where `member` is the",
        " * field's path in the block's C struct, offset is from the block start.  The parser",
        " * and encoder in fw/src/tables.c are written against these, so the C layout cannot",
        " * drift from the Python schema.  Field meanings and ranges: docs/tables.md. */",
        "#ifndef BEEARM_GEN_TABLE_LAYOUT_H",
        "#define BEEARM_GEN_TABLE_LAYOUT_H",
        "",
        f"#define BK_TABLE_MAGIC 0x{MAGIC:08X}u /* 'BKTB' */",
        f"#define BK_TABLE_VERSION {VERSION}",
        f"#define BK_TABLE_HEADER_SIZE {HEADER_SIZE}",
        f"#define BK_TABLE_CRC_SIZE {CRC_SIZE}",
        f"#define BK_TABLE_JOINTS {N_JOINTS}",
        f"#define BK_TABLE_TS_NS_MIN {TS_NS_MIN}u",
        f"#define BK_TABLE_TS_NS_MAX {TS_NS_MAX}u",
        "",
        "/* controller kinds (header.kind) */",
    ]
    for name, v in KINDS.items():
        L.append(f"#define BK_TABLE_KIND_{name.upper()} {v}")
    L += ["", "/* header field offsets */"]
    for f, o in HEADER.offsets():
        L.append(f"#define BK_TABLE_H_{_c_ident(f.name)} {o} /* {f.kind} */")
    L += ["", "/* block sizes and per-kind record / image sizes */"]
    for b in (CONTROLLER, LIMITS, FEEDFORWARD, FUZZY, GRAVITY):
        L.append(f"#define BK_TABLE_{b.name.upper()}_SIZE {b.size}")
    for name, v in KINDS.items():
        L.append(f"#define BK_TABLE_JOINT_SIZE_{name.upper()} {joint_size(v)}")
        L.append(f"#define BK_TABLE_IMAGE_SIZE_{name.upper()} {image_size(v)}")
    L.append(f"#define BK_TABLE_IMAGE_SIZE_MAX {max(image_size(v) for v in KINDS.values())}")
    L += ["", "/* feedforward (Q8.24) raw bounds, inclusive */", f"#define BK_TABLE_FF_FRAC {FF_FRAC}"]
    for k, (lo, hi) in FF_RAW.items():
        L.append(f"#define BK_TABLE_{k.upper()}_MIN ({lo})")
        L.append(f"#define BK_TABLE_{k.upper()}_MAX ({hi})")
    L.append(f"#define BK_TABLE_GRAVITY_MAX ({GRAVITY_RAW})")
    L.append(f"#define BK_TABLE_GRAVITY_COUNT {4 * N_JOINTS}")
    L += ["", "/* integral-separation band (controller.i_band, Q16.16 rad) raw bound, inclusive */",
          f"#define BK_TABLE_I_BAND_MAX ({I_BAND_RAW})"]
    for b in (CONTROLLER, LIMITS, FEEDFORWARD, FUZZY):
        L += ["", f"/* {b.name} block ({b.cstruct}) */", f"#define BK_TABLE_{b.name.upper()}_FIELDS(X) \\"]
        items = [f"    X({f.name}, {o}, {f.count}, {_CT[f.kind]})" for f, o in b.offsets()]
        L.append(" \\\n".join(items))
    L += ["", "/* reason codes (host/beearm/tables.py REASONS) */", "typedef enum {"]
    for i, (name, doc) in enumerate(REASONS):
        c = "BK_TABLE_OK" if name == "OK" else f"BK_TABLE_E_{name}"
        L.append(f"    {c} = {i}, /* {doc} */")
    L += ["} bk_table_status_t;", f"#define BK_TABLE_N_STATUS {len(REASONS)}", "", "#endif", ""]
    return "\n".join(L)


def c_array(symbol: str, img: bytes) -> list[str]:
    """``static const uint8_t symbol[n] = {...};`` lines of an image."""
    L = [f"static const uint8_t {symbol}[{len(img)}] = {{"]
    for i in range(0, len(img), 16):
        L.append("    " + ", ".join(f"0x{b:02x}" for b in img[i:i + 16]) + ",")
    return L + ["};"]


def image_header(img: bytes, symbol: str, source: str) -> str:
    """A standalone C header holding one image (``beearm export --header``)."""
    guard = f"BEEARM_TABLE_{symbol.upper()}_H"
    return "\n".join([
        f"/* GENERATED by `beearm export` from {source} -- do not edit.",
        f" * {KIND_NAMES[struct.unpack_from('<H', img, 14)[0]]} table image, {len(img)} bytes, schema "
        f"version {VERSION}; pass it to bk_table_parse(). */",
        f"#ifndef {guard}", f"#define {guard}", "", "#include <stdint.h>", "",
        f"#define {symbol.upper()}_LEN {len(img)}", *c_array(symbol, img), "", "#endif", "",
    ])


def describe(t: Table) -> str:
    """Human summary of a table (``beearm table-info``)."""
    L = [f"kind {KIND_NAMES[t.kind]}, Ts {t.ts_ns / 1e6:g} ms, {len(t.joints)} joints"]
    for j, jt in enumerate(t.joints):
        c = jt["controller"]
        s = (f"  joint {j}: Kp {c['kp'] / fx.ONE_SIG:.4g} Ki {c['ki'] / fx.ONE_SIG:.4g} "
             f"Kd {c['kd'] / fx.ONE_SIG:.4g}  λ {c['integral.order'] / fx.ONE_SIG:.4g} "
             f"μ {c['derivative.order'] / fx.ONE_SIG:.4g}  u [{c['u_min'] / fx.ONE_SIG:g}, {c['u_max'] / fx.ONE_SIG:g}]")
        if "fuzzy" in jt:
            s += f"  rules {bin(jt['fuzzy']['rule_mask']).count('1')}"
        s += f"  D on {[k for k, v in D_SOURCES.items() if v == c['d_source']][0] if c['d_source'] in D_SOURCES.values() else c['d_source']}"
        if c.get("i_band"):
            s += f"  I band {c['i_band'] / fx.ONE_SIG:.4g} rad"
        ff = jt.get("feedforward", {})
        if any(ff.get(k) for k in ("ff_tau", "ff_v", "ff_c", "ff_a")):
            s += "  ff " + " ".join(f"{k[3:]} {ff[k] / FF_ONE:.4g}" for k in ("ff_tau", "ff_v", "ff_c", "ff_c_vel", "ff_a"))
        L.append(s)
    if any(t.gravity):
        L.append("  gravity θ_g (m kg, h kg·m per link): " + ", ".join(
            "[" + " ".join(f"{v / FF_ONE:.4g}" for v in t.gravity[4 * i: 4 * i + 4]) + "]" for i in range(len(t.gravity) // 4)))
    return "\n".join(L)


def _defaults_header() -> str:
    L = [
        "/* GENERATED by `make generate` from host/beearm/data/default_*.toml via host/beearm/tables.py --",
        " * do not edit.  The compiled-in default table images (the firmware boots with one",
        " * and validates it like any downloaded image).  Include from fw/src/tables.c only. */",
        "#ifndef BEEARM_GEN_DEFAULT_TABLES_H",
        "#define BEEARM_GEN_DEFAULT_TABLES_H",
        "",
        "#include <stdint.h>",
        "",
    ]
    for name in KINDS:
        img = default_image(name)
        L.append(f"/* {DEFAULT_FILES[name].relative_to(DATA.parents[1]).as_posix()}: "
                 f"{len(img)} bytes, CRC-32 0x{zlib.crc32(img[:-4]):08X} */")
        L.append(f"#define BK_DEFAULT_TABLE_{name.upper()}_LEN {len(img)}")
        L += [*c_array(f"bk_default_table_{name}", img), ""]
    L += ["#endif", ""]
    return "\n".join(L)


def _field_rows(block: Block, base: str) -> list[str]:
    rows = ["| offset | field | type | format / unit | valid | meaning |", "| ---: | --- | --- | --- | --- | --- |"]
    for f, o in block.offsets():
        t = f.kind + (f"[{f.count}]" if f.count > 1 else "")
        rows.append(f"| {base}{o} | `{f.name}` | {t} | {f.unit} | {f.valid} | {f.doc} |")
    return rows


def _doc() -> str:
    sizes = "\n".join(
        f"| {n.upper()} | {v} | {' + '.join(b.name for b in joint_blocks(v))} | {joint_size(v)} | {image_size(v)} |"
        for n, v in KINDS.items())
    reasons = "\n".join(f"| {i} | `{'BK_TABLE_OK' if n == 'OK' else 'BK_TABLE_E_' + n}` | {d} |"
                        for i, (n, d) in enumerate(REASONS))
    jkeys = "\n".join(f"| `{k}` | {t} | {d} |" for k, (t, d) in JOINT_KEYS.items())
    fkeys = "\n".join(f"| `fuzzy.{k}` | {t} | {d} |" for k, (t, d) in FUZZY_KEYS.items())
    ffkeys = "\n".join(f"| `feedforward.{k}` | {t} | {d} |" for k, (t, d) in FF_KEYS.items())
    return "\n".join([
        "<!-- GENERATED by `make generate` from host/beearm/tables.py -- do not edit. -->",
        "# Controller table image",
        "",
        "One binary schema carries a tuned controller (all joints) from the host to the",
        "firmware.  It is defined once, in `host/beearm/tables.py`; this page, the C layout",
        "(`fw/include/beearm/gen/table_layout.h`) and the compiled-in defaults",
        "(`fw/include/beearm/gen/default_tables.h`) are generated from it.  The firmware",
        "parser is `fw/src/tables.c` (`bk_table_parse`), the host one `beearm.tables.parse`;",
        "both apply the same checks in the same order and return the reason codes below.",
        "",
        "## Framing",
        "",
        "    header (32 B) | joint record × joint_count | gravity (96 B) | CRC-32 (4 B)",
        "",
        "Little-endian throughout.  The CRC-32 is zlib's (IEEE 802.3, reflected 0xEDB88320,",
        "init/xorout 0xFFFFFFFF) over every byte before it.  A parser checks, in order:",
        "length ≥ 36, magic, version, header_size, total_length = bytes received, CRC, then",
        "kind, joint_count, joint_size, total length for the kind, reserved fields, ts_ns,",
        "and then each joint's blocks.  Because the CRC is checked before any payload field is",
        "interpreted and the length field must equal the received length, every single-bit",
        "flip and every truncation of a valid image is rejected (the tests try all of them on",
        "the default images, in C and in Python).",
        "",
        "| kind | code | joint record | record bytes | image bytes |",
        "| --- | ---: | --- | ---: | ---: |",
        sizes,
        "",
        "Joint j's record starts at `32 + j·joint_size`; its blocks follow each other in the",
        "order listed (controller, limits, feedforward, fuzzy).  The gravity block follows the",
        "last joint record.  Version 2 (issue 13) added the feedforward and gravity blocks and",
        "replaced the controller block's `d_on_measurement` by `d_source`; version 3 added the",
        "controller block's `i_band` (integral separation; 0 = integrate always, the behaviour",
        "of every earlier table).",
        "",
        "## Header",
        "",
        *_field_rows(HEADER, ""),
        "",
        "## Controller block (`bk_fopid_params_t`, every kind)",
        "",
        "The fractional operators are carried as the quantised coefficients",
        "`beearm.control.fracop.design` produced for `ts_ns` (docs/control.md); λ and μ (`order`)",
        "are stored for information and checked against them.  PID and FUZZY_PID tables",
        "must have integer orders (λ = μ = 1, no sections: the same code path runs the",
        "exact Tustin integrator and BDF2 derivative).",
        "",
        *_field_rows(CONTROLLER, "+"),
        "",
        "## Limits block (`bk_joint_limits_t`, every kind)",
        "",
        "Per-joint limits for the supervisor (issue 5).  The parameter file defaults the",
        "position limits to the geometry's (`beearm.arm.dh.JOINT_LIMITS_DEG`).",
        "",
        *_field_rows(LIMITS, f"+{CONTROLLER.size}+"),
        "",
        "## Feedforward block (`bk_ff_joint_t`, every kind)",
        "",
        "Per joint, added to the feedback duty before saturation and anti-windup",
        "(docs/control.md \"Feedforward\"): u_ff = ff_tau·g_j(q_ref) + ff_v·q̇_ref +",
        "ff_c·sat(q̇_ref/ff_c_vel, ±1) + ff_a·q̈_ref, evaluated in double precision from the",
        "Q8.24 values (exact) and quantised once to Q16.16 duty.  All zero = no feedforward",
        "(what a parameter file without `[feedforward]` builds).",
        "",
        *_field_rows(FEEDFORWARD, f"+{CONTROLLER.size + LIMITS.size}+"),
        "",
        "## Gravity block (table level, after the joint records)",
        "",
        "θ_g of the gravity model g(q) = Y_g(q)·θ_g shared by the joints: link i (the body",
        "moving with joint i) has mass m_i and first moment h_i = m_i·c_i, expressed in D-H",
        "frame i in metres; g0 = (0, 0, −9.81) m/s² in the base frame.",
        "",
        *_field_rows(GRAVITY, f"{HEADER_SIZE}+6·joint_size+"),
        "",
        "## Fuzzy block (`bk_fuzzy_params_t`, FUZZY_PID and FOPID)",
        "",
        "The Takagi–Sugeno scheduler of docs/control.md (\"Fuzzy gain scheduler\").  The",
        "fallback gains (no rule firing) are the controller block's kp, ki, kd.  MF rules:",
        "centres in [-1, 1] strictly increasing; half-widths in [1/64, 1]; both support",
        "edges c ± w strictly increasing; adjacent supports overlap; set i and set i+2 do",
        "not (at most two active sets per input, at most four rules per sample); membership",
        "sum ≥ 1/256 everywhere on [-1, 1].",
        "",
        *_field_rows(FUZZY, f"+{CONTROLLER.size + LIMITS.size + FEEDFORWARD.size}+"),
        "",
        "## Reason codes",
        "",
        "`bk_table_parse` returns one of these (and the joint index for joint-level",
        "reasons); `beearm.tables.TableError.reason` is the name, `.code` the number.",
        "",
        "| code | C name | meaning |",
        "| ---: | --- | --- |",
        reasons,
        "",
        "## Parameter files",
        "",
        "`beearm export PARAMS.toml -o IMAGE.bin [--header FILE.h]` builds an image from a",
        "TOML (or `.json`) parameter file.  Committed defaults: `host/beearm/data/default_pid.toml`,",
        "`default_fuzzy_pid.toml`, `default_fopid.toml`.  Top level: `kind` (`pid`,",
        "`fuzzy_pid`, `fopid`), `ts` (s), `[defaults]` (joint keys below), and optionally",
        f"exactly {N_JOINTS} `[[joint]]` tables, each starting from `[defaults]` and overriding",
        "the keys it names (nested `fuzzy` tables merge key by key).  Unknown keys are",
        "errors (a typo never silently falls back to a default).  Every error names the",
        "field path, e.g. `joint[3].fuzzy.widths_e[2]: ... [MF_OVERLAP3]`.",
        "",
        "| key | type | meaning |",
        "| --- | --- | --- |",
        jkeys,
        fkeys,
        "",
        "The optional top-level `[feedforward]` section (written by `beearm identify`, alone or",
        "merged into a parameter file) holds lists of 6 (one per joint) and the 6 × 4 gravity",
        "rows; a missing key is zero (`ff_c_vel`: its default), a missing section zero",
        "feedforward.",
        "",
        "| key | type | meaning |",
        "| --- | --- | --- |",
        ffkeys,
        "",
        "Exit codes of `beearm export`: 0 written; 1 invalid parameters or image (message",
        "on stderr names the field and reason); 2 usage error; 3 output not writable.",
        "",
    ])


def generated_files() -> dict[str, str]:
    return {
        "fw/include/beearm/gen/table_layout.h": _layout_header(),
        "fw/include/beearm/gen/default_tables.h": _defaults_header(),
        "docs/tables.md": _doc(),
    }
