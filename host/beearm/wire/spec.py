"""The wire protocol's message catalogue — the single source of truth.

Every frame on every beearm link (host ⇄ firmware over serial or TCP, plant ⇄ controller
in SIL/HIL) carries one message from this catalogue.  From it are generated, via
``beearm.codegen``, the C header ``fw/include/beearm/gen/protocol_ids.h`` (type ids, body
sizes, field offsets, C structs with pack/unpack, the field-range table the C validator
walks, enumerations) and the message tables in ``docs/protocol.md``.  The Python codec
(``beearm.wire.codec``) reads the catalogue directly.

Frame, before COBS (all multi-byte integers little-endian)::

    type u8 | flags u8 | seq u16 | body (0..MAX_BODY bytes) | crc16 u16

CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, xorout 0; check value
0x29B1 over ASCII "123456789") over type..body.  The frame is COBS-encoded and ends in a
single 0x00.  MAX_BODY = 260 bytes, sized for a 256-byte table chunk plus its 4-byte
offset; the largest fixed body (telemetry) is 160 bytes.

Fixed-point units on the wire (raw integers, never floats, so C and Python agree bit
for bit):

* joint angles: rad as Q16.16 in int32 (1 LSB = 2⁻¹⁶ rad ≈ 15.3 µrad, range ±32768 rad);
* Cartesian positions: mm as Q16.16 in int32 (1 LSB ≈ 15.3 nm, range ±32768 mm);
* orientations: roll/pitch/yaw (R = Rz(yaw)·Ry(pitch)·Rx(roll)), rad as Q16.16;
* PWM duties: signed fraction of full scale as Q1.15 in int16, limited to ±32767 so
  that the range is symmetric (−32768 is rejected);
* encoder counts: raw ×4 quadrature counts, int32 (wraps like the FPGA counter);
* times: ns in u32/u64 unless the field says ms.

Every field may carry an inclusive range ``lo..hi``; a body that violates one is a
valid *frame* but an invalid *message*: the receiver answers NAK OUT_OF_RANGE and does
not act on it.  Reserved fields have range 0..0.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from functools import cached_property

from beearm import schema
from beearm.paths import ROOT

PROTOCOL_VERSION = 1

#: Largest body (bytes): offset u32 + MAX_CHUNK data bytes of a table chunk.
MAX_CHUNK = 256
MAX_BODY = 4 + MAX_CHUNK
HEADER_SIZE = 4  # type, flags, seq
CRC_SIZE = 2
MIN_RAW = HEADER_SIZE + CRC_SIZE
MAX_RAW = HEADER_SIZE + MAX_BODY + CRC_SIZE


def wire_size(raw_len: int) -> int:
    """Largest number of bytes a decoded frame of ``raw_len`` bytes takes on the wire:
    COBS adds one code byte per started 254-byte block (at least one), then the 0x00
    delimiter.  Exact for raw_len < 254 (every frame but long table chunks)."""
    return raw_len + max(1, (raw_len + 253) // 254) + 1


#: COBS adds one byte per started 254-byte block; the frame then ends in 0x00.
MAX_WIRE = wire_size(MAX_RAW)
#: The serial link's rate and framing for the time figures in docs/protocol.md (8N1:
#: a start bit, 8 data bits, a stop bit per byte).
SERIAL_BAUD = 115200
SERIAL_BITS_PER_BYTE = 10

CRC16_NAME = "CRC-16/CCITT-FALSE"
CRC16_POLY, CRC16_INIT, CRC16_CHECK = 0x1021, 0xFFFF, 0x29B1
CRC32_NAME = "CRC-32/ISO-HDLC (zlib.crc32)"
CRC32_CHECK = 0xCBF43926

# The scalar kinds a field may have, Field and Enum: the one schema framework
# (beearm.schema), shared with the table image and the register map.
KINDS = schema.KINDS
Field = schema.Field
Enum = schema.Enum


@dataclass(frozen=True)
class Message:
    type_id: int
    name: str  # snake_case; C names are BK_MSG_<NAME>
    direction: str  # who sends it: "host→fw", "fw→host", "plant→fw", "any", ...
    doc: str
    fields: tuple[Field, ...] = ()
    tail_max: int = 0  # for a "bytes" tail: its largest length (smallest is 1)

    @cached_property
    def body(self) -> schema.Layout:
        """The body's layout (fixed fields, then an optional byte tail)."""
        return schema.Layout(self.name, self.fields)

    @cached_property
    def fixed_size(self) -> int:
        return self.body.size

    @property
    def min_len(self) -> int:
        return self.fixed_size + (1 if self.has_tail else 0)

    @property
    def max_len(self) -> int:
        return self.fixed_size + (self.tail_max if self.has_tail else 0)

    @property
    def has_tail(self) -> bool:
        return self.body.has_tail

    def offsets(self) -> list[tuple[Field, int]]:
        return self.body.offsets()

    @cached_property
    def struct_format(self) -> str:
        """``struct`` format of the fixed part (little-endian, no padding)."""
        return self.body.struct_format


# --------------------------------------------------------------------------- enums

FLAG_ACK_REQ = 0x01
FLAG_REPLY = 0x02
FLAGS_DOC = (
    ("ACK_REQ", FLAG_ACK_REQ, "sender asks for an ACK (or NAK) of this frame"),
    ("REPLY", FLAG_REPLY, "this frame answers the peer's frame with the same seq"),
)

ENUMS: dict[str, Enum] = {
    e.name: e
    for e in (
        Enum(
            "nak",
            "Why a frame was refused (NAK reason).  0 is never sent.",
            (
                ("NONE", 0, "not a refusal (never sent)"),
                ("UNKNOWN_TYPE", 1, "message type not handled by this receiver"),
                ("BAD_LENGTH", 2, "body length wrong for the type"),
                ("OUT_OF_RANGE", 3, "a field lies outside its documented range"),
                ("BAD_STATE", 4, "not allowed in the current supervisor state"),
                ("NOT_READY", 5, "arming preconditions not met (tables, plant, watchdog)"),
                ("FAULT_ACTIVE", 6, "a sticky fault must be cleared first"),
                ("TABLE_NO_BEGIN", 7, "table chunk/commit without a table begin"),
                ("TABLE_OFFSET", 8, "chunk not contiguous with the bytes received"),
                ("TABLE_SIZE", 9, "image larger than the table buffer or length mismatch"),
                ("TABLE_CRC", 10, "image CRC-32 does not match"),
                ("TABLE_VERSION", 11, "image schema version not supported"),
                ("TABLE_INVALID", 12, "image arrived intact but is not a valid table (header, own CRC, bounds)"),
                ("UNKNOWN_PARAM", 13, "no parameter with this id"),
                ("READ_ONLY", 14, "parameter cannot be written"),
                ("BUSY", 15, "resource busy (e.g. a table swap is pending)"),
                ("UNSUPPORTED", 16, "feature not built into this firmware"),
            ),
        ),
        Enum(
            "fault",
            "Sticky supervisor fault codes (first fault wins; PWM forced to zero; needs "
            "CLEAR_FAULT then ARM).",
            (
                ("NONE", 0, "no fault"),
                ("DEADLINE_MISS", 1, "control loop missed its deadline"),
                ("WATCHDOG_BITE", 2, "FPGA watchdog expired (loop stopped petting it)"),
                ("QUADRATURE", 3, "encoder quadrature error (illegal transition)"),
                ("FOLLOWING_ERROR", 4, "|target − measured| above the limit"),
                ("JOINT_LIMIT", 5, "measured joint angle outside its limits"),
                ("LINK_LOSS", 6, "plant/host link silent for too long"),
                ("INVALID_COMMAND", 7, "command that would be unsafe to act on"),
                ("ENCODER", 8, "encoder not following the drive: only reversing edges "
                 "within one count while the duty pushes (a stuck phase, docs/supervisor.md)"),
            ),
        ),
        Enum(
            "state",
            "Supervisor states.",
            (
                ("DISARMED", 0, "PWM zero, commands and table downloads accepted"),
                ("ARMED", 1, "closed loop running"),
                ("FAULT", 2, "sticky fault latched, PWM zero"),
            ),
        ),
        Enum(
            "role",
            "Who is speaking (HELLO).",
            (
                ("HOST", 0, "host tool (beearm CLI, HIL driver)"),
                ("FIRMWARE", 1, "controller firmware (board or fw-host)"),
                ("PLANT", 2, "plant server (MuJoCo or a test plant)"),
            ),
        ),
        Enum(
            "cap",
            "Capability bits (HELLO capabilities).",
            (
                ("HIL", 1 << 0, "speaks HIL sense/actuate"),
                ("TABLES", 1 << 1, "accepts table downloads"),
                ("CARTESIAN", 1 << 2, "accepts Cartesian targets (IK on board)"),
                ("TRAJECTORY", 1 << 3, "accepts trajectory segments"),
                ("TELEMETRY", 1 << 4, "streams telemetry"),
                ("PARAMS", 1 << 5, "get/set parameter"),
            ),
        ),
        Enum(
            "sense_flag",
            "Bits of hil_sense.flags.",
            (
                ("RESTARTED", 1 << 0, "first sense of a plant session: the plant's clock restarted "
                                      "(the SIL HAL restarts its watchdog interval in the new timebase)"),
            ),
        ),
        Enum(
            "not_ready",
            "Bits of a NAK NOT_READY's detail (answer to ARM): which arming preconditions are "
            "missing.",
            (
                ("TABLES", 1 << 0, "no valid controller table is active"),
                ("PLANT", 1 << 1, "no fresh encoder snapshot / hil_sense within LINK_TIMEOUT_TICKS"),
                ("WATCHDOG", 1 << 2, "FPGA watchdog not configured (read back) or it has bitten"),
                ("ENCODERS", 1 << 3, "a quadrature error is flagged on some joint"),
                ("IN_LIMITS", 1 << 4, "a measured joint angle is outside the active table's limits "
                                      "(or no snapshot yet)"),
                ("CONFIG", 1 << 5, "the supervisor refused its configuration (parameters/table limits)"),
            ),
        ),
        Enum(
            "plane",
            "Plane of a circular trajectory (base frame).",
            (
                ("XY", 0, "circle in a plane parallel to base XY"),
                ("YZ", 1, "parallel to base YZ"),
                ("ZX", 2, "parallel to base ZX"),
            ),
        ),
    )
}

#: What a NAK's ``detail`` holds, per reason, as the firmware (fw/runtime/runtime.c)
#: sends it.  The reason is the contract; detail is for diagnostics and tools.
NAK_DETAIL: dict[str, str] = {
    "NONE": "— (a NAK with reason 0 is malformed: its `reason` range is 1 … 16, so a "
            "validator refuses it as OUT_OF_RANGE)",
    "UNKNOWN_TYPE": "the refused type id (= `ref_type`)",
    "BAD_LENGTH": "0 (a wrong body length is normally dropped by the decoder, verdict "
                  "`bad_length`, and never answered)",
    "OUT_OF_RANGE": "failed body validation: the byte offset of the first offending field "
                    "element in the body · `set_param`: the parameter id · a motion command "
                    "the firmware cannot carry out: the joint index 0 … 5 outside its limits, a "
                    "negative planner/IK error code (int32), or for `traj_circle` the index of "
                    "the first path sample the IK cannot reach",
    "BAD_STATE": "`table_commit`: the supervisor state (STATE_*) · `set_param`: the "
                 "parameter id · motion commands: 0",
    "NOT_READY": "NOT_READY_* bits of the missing arming preconditions",
    "FAULT_ACTIVE": "0",
    "TABLE_NO_BEGIN": "0",
    "TABLE_OFFSET": "the offset expected next (bytes received so far)",
    "TABLE_SIZE": "`table_begin`: the largest image this firmware takes · `table_chunk`: the "
                  "announced total length · `table_commit`: the bytes received",
    "TABLE_CRC": "the CRC-32 of the bytes received, as the firmware computed it",
    "TABLE_VERSION": "the table schema version this firmware supports",
    "TABLE_INVALID": "joint << 8 | status: the image status code TABLE_E_* (docs/tables.md) in "
                     "bits 0–7, the joint 0 … 5 it concerns in bits 8–15 (0xFF: not joint-specific)",
    "UNKNOWN_PARAM": "the parameter id",
    "READ_ONLY": "the parameter id",
    "BUSY": "0",
    "UNSUPPORTED": "`hello`: the firmware's own `proto_version` · otherwise 0",
}

Q16 = "Q16.16"
RAD = f"rad, {Q16}"
MM = f"mm, {Q16}"
DUTY = "duty fraction, Q1.15"


def _res(name: str, kind: str = "u8") -> Field:
    return Field(name, kind, "—", "reserved, must be 0", lo=0, hi=0)


def _joints(name: str, unit: str, doc: str, kind: str = "i32", **kw) -> Field:
    return Field(name, kind, unit, doc, count=6, **kw)


_NAK_MAX = max(v for _, v, _ in ENUMS["nak"].values)
_FAULT_MAX = max(v for _, v, _ in ENUMS["fault"].values)
_STATE_MAX = max(v for _, v, _ in ENUMS["state"].values)
_CAP_ALL = sum(v for _, v, _ in ENUMS["cap"].values)
_SENSE_FLAGS_ALL = sum(v for _, v, _ in ENUMS["sense_flag"].values)
_PING = (
    Field("nonce", "u32", "—", "echoed unchanged"),
    Field("t_send_ns", "u64", "ns", "sender's monotonic clock at send, echoed"),
)

MESSAGES: tuple[Message, ...] = (
    # ---- link --------------------------------------------------------------------
    Message(0x01, "hello", "any",
            "Greeting: sent on connect by the end that accepted a TCP link (never on a serial "
            "line), and by either end at any time; answered by the receiver's own HELLO (REPLY).",
            (
                Field("proto_version", "u16", "—", f"protocol version ({PROTOCOL_VERSION})", lo=1),
                Field("role", "u8", "—", "who is speaking", enum="role"),
                _res("reserved0"),
                Field("sw_version", "u32", "—", "software version major<<16 | minor<<8 | patch"),
                Field("capabilities", "u32", "bitmask", "CAP_* bits", lo=0, hi=_CAP_ALL),
                Field("tick_hz", "u32", "Hz", "control tick rate (0: not a controller)", hi=100_000),
                Field("max_body", "u16", "bytes", "largest body this end accepts", lo=1, hi=MAX_BODY),
                _res("reserved1", "u16"),
            )),
    Message(0x02, "ping", "any", "Liveness and round-trip probe; answered by PONG.", _PING),
    Message(0x03, "pong", "any", "Answer to PING with its fields echoed.", _PING),
    Message(0x04, "ack", "any", "Positive acknowledgement of one frame.",
            (
                Field("ref_type", "u8", "—", "type of the acknowledged frame", lo=1),
                _res("reserved0"),
                Field("ref_seq", "u16", "—", "sequence of the acknowledged frame"),
            )),
    Message(0x05, "nak", "any", "Refusal of one frame, with the reason; nothing was done.",
            (
                Field("ref_type", "u8", "—", "type of the refused frame"),
                Field("reason", "u8", "—", "NAK_* reason", lo=1, hi=_NAK_MAX, enum="nak"),
                Field("ref_seq", "u16", "—", "sequence of the refused frame"),
                Field("detail", "u32", "—", "per reason: see the NAK_* table"),
            )),
    # ---- supervisor commands -------------------------------------------------------
    Message(0x10, "arm", "host→fw", "Request DISARMED → ARMED (ACK or NAK NOT_READY/FAULT_ACTIVE)."),
    Message(0x11, "disarm", "host→fw", "Request → DISARMED; PWM to zero.  Always accepted."),
    Message(0x12, "clear_fault", "host→fw", "Clear a sticky fault: FAULT → DISARMED."),
    Message(0x13, "get_param", "host→fw", "Read one parameter; answered by PARAM_VALUE or NAK.",
            (Field("param_id", "u16", "—", "parameter id"), _res("reserved0", "u16"))),
    Message(0x14, "set_param", "host→fw", "Write one parameter; answered by PARAM_VALUE or NAK.",
            (
                Field("param_id", "u16", "—", "parameter id"),
                _res("reserved0", "u16"),
                Field("value", "i32", "per parameter", "new value (parameter's own fixed-point unit)"),
            )),
    Message(0x15, "param_value", "fw→host", "Value of one parameter (after a get or set).",
            (
                Field("param_id", "u16", "—", "parameter id"),
                _res("reserved0", "u16"),
                Field("value", "i32", "per parameter", "current value"),
            )),
    # ---- targets ---------------------------------------------------------------------
    Message(0x20, "target_joint", "host→fw", "Joint-space set-point, taken at the next tick.",
            (_joints("q", RAD, "joint angles θ1..θ6"),)),
    Message(0x21, "target_pose", "host→fw",
            "Cartesian set-point of the tool frame; solved by the on-board IK.",
            (
                Field("pos", "i32", MM, "tool position x, y, z in the base frame", count=3),
                Field("rpy", "i32", RAD, "tool orientation roll, pitch, yaw", count=3),
                Field("branch", "u8", "—", "IK branch: 0 nearest to current, 1..8 solution 1+bits", hi=8),
                _res("reserved0"),
                _res("reserved1", "u16"),
            )),
    Message(0x22, "traj_joint_move", "host→fw",
            "Synchronised trapezoidal joint move from the current set-point to q_goal.",
            (
                _joints("q_goal", RAD, "goal joint angles"),
                Field("duration_ms", "u32", "ms", "move time; 0: as fast as the limits allow", hi=3_600_000),
            )),
    Message(0x23, "traj_circle", "host→fw",
            "Circular Cartesian path at constant tool orientation (paper Figs. 11–12).",
            (
                Field("centre", "i32", MM, "circle centre x, y, z", count=3),
                Field("radius", "i32", MM, "radius (> 0)", lo=1),
                Field("plane", "u8", "—", "PLANE_* of the circle", enum="plane"),
                _res("reserved0"),
                Field("turns", "u16", "—", "revolutions; 0: until the next target", ),
                Field("period_ms", "u32", "ms", "time per revolution", lo=1, hi=3_600_000),
                Field("rpy", "i32", RAD, "tool orientation held along the path", count=3),
            )),
    # ---- tables ----------------------------------------------------------------------
    Message(0x30, "table_begin", "host→fw",
            "Start a table download into the spare buffer (discards a partial one).",
            (
                Field("total_len", "u32", "bytes", "image length", lo=1),
                Field("crc32", "u32", "—", f"{CRC32_NAME} of the whole image"),
                Field("schema_version", "u16", "—", "table schema version of the image", lo=1),
                _res("reserved0", "u16"),
            )),
    Message(0x31, "table_chunk", "host→fw",
            "Image bytes at offset; chunks must arrive in order (offset = bytes so far).",
            (
                Field("offset", "u32", "bytes", "position of data[0] in the image"),
                Field("data", "bytes", "—", f"1..{MAX_CHUNK} image bytes"),
            ),
            tail_max=MAX_CHUNK),
    Message(0x32, "table_commit", "host→fw",
            "Validate the complete image (length, CRC-32, version, bounds) and swap it in "
            "at the next tick boundary while disarmed; NAK leaves the active tables as they were.",
            (
                Field("total_len", "u32", "bytes", "must equal table_begin's", lo=1),
                Field("crc32", "u32", "—", "must equal table_begin's"),
            )),
    Message(0x33, "table_abort", "host→fw", "Drop a partial download; active tables unchanged."),
    # ---- telemetry -------------------------------------------------------------------
    Message(0x40, "telemetry", "fw→host", "One control-loop record (every N ticks and at shutdown).",
            (
                Field("tick", "u32", "ticks", "control tick number (the FPGA's count at the tick's "
                      "snapshot; SIL/HIL: the hil_sense tick) — the same counter as fault.tick"),
                Field("state", "u8", "—", "STATE_*", enum="state"),
                Field("fault", "u8", "—", "sticky FAULT_* (0 none)", enum="fault"),
                Field("status", "u8", "bitmask",
                      "b0 tables valid, b1 plant live, b2 watchdog configured, b3 trajectory active",
                      hi=0x0F),
                _res("reserved0"),
                _joints("q_target", RAD, "joint targets after the trajectory generator"),
                _joints("q_measured", RAD, "joint angles from the encoder snapshot"),
                _joints("duty", DUTY, "PWM duties written this tick", kind="i16", lo=-32767, hi=32767),
                _joints("kp", Q16, "scheduled proportional gain (duty/rad)"),
                _joints("ki", Q16, "scheduled integral gain (duty/(rad·s^λ))"),
                _joints("kd", Q16, "scheduled derivative gain (duty·s^μ/rad)"),
                Field("exec_min_ns", "u32", "ns", "shortest loop execution since reset"),
                Field("exec_mean_ns", "u32", "ns", "mean loop execution"),
                Field("exec_max_ns", "u32", "ns", "longest loop execution"),
                Field("jitter_max_ns", "u32", "ns", "largest |start − scheduled start|"),
                Field("deadline_misses", "u32", "—", "ticks whose loop overran its period"),
            )),
    Message(0x41, "fault", "fw→host", "Sent once when a sticky fault latches.",
            (
                Field("code", "u8", "—", "FAULT_*", lo=1, hi=_FAULT_MAX, enum="fault"),
                Field("joint", "u8", "—", "joint index 0..5, 255: not joint-specific"),
                _res("reserved0", "u16"),
                Field("tick", "u32", "ticks", "number of the tick in which it latched (as telemetry.tick)"),
                Field("detail", "i32", "per code", "e.g. following error (rad Q16.16), overrun (ns)"),
            )),
    # ---- HIL -------------------------------------------------------------------------
    Message(0x50, "hil_sense", "plant→fw",
            "Plant state for one tick (in lockstep this message IS the tick).",
            (
                Field("tick", "u32", "ticks", "plant tick counter"),
                Field("sim_time_ns", "u64", "ns", "plant simulation time"),
                _joints("counts", "counts", "encoder counts, ×4 quadrature"),
                Field("qerr_mask", "u8", "bitmask", "bit j: quadrature error on joint j", hi=0x3F),
                Field("flags", "u8", "bitmask", "SENSE_FLAG_* bits: b0 RESTARTED", hi=_SENSE_FLAGS_ALL),
                _res("reserved0", "u16"),
            )),
    Message(0x51, "hil_actuate", "fw→plant", "Controller output for one tick.",
            (
                Field("tick", "u32", "ticks", "echo of the hil_sense tick this answers"),
                _joints("duty", DUTY, "PWM duties", kind="i16", lo=-32767, hi=32767),
                Field("enable", "u8", "bitmask", "bit j: drive j enabled (0 → duty ignored)", hi=0x3F),
                _res("reserved0"),
            )),
)

BY_ID: dict[int, Message] = {m.type_id: m for m in MESSAGES}
BY_NAME: dict[str, Message] = {m.name: m for m in MESSAGES}


def _check_catalogue() -> None:
    """Refuse an inconsistent catalogue at import time (ids, sizes, tails, enums)."""
    assert len(BY_ID) == len(MESSAGES) and len(BY_NAME) == len(MESSAGES), "duplicate id/name"
    for m in MESSAGES:
        assert 1 <= m.type_id <= 0xFF, m.name
        assert m.max_len <= MAX_BODY, m.name
        for i, f in enumerate(m.fields):
            if f.kind == "bytes":
                assert i == len(m.fields) - 1 and m.tail_max >= 1, m.name
            else:
                lo, hi = f.bounds
                _, _, _, kmin, kmax = KINDS[f.kind]
                assert kmin <= lo <= hi <= kmax, (m.name, f.name)
            if f.enum:
                assert f.enum in ENUMS, (m.name, f.name)
        # The fixed part must pack with struct exactly as the offsets say.
        assert struct.calcsize(m.struct_format) == m.fixed_size, m.name


_check_catalogue()
assert set(NAK_DETAIL) == {n for n, _, _ in ENUMS["nak"].values}, "NAK_DETAIL must cover every reason"


# --------------------------------------------------------------------------- codegen

def _c_ident(s: str) -> str:
    return s.upper()


def _c_header() -> str:
    L: list[str] = []
    w = L.append
    w("/* GENERATED by beearm.wire.spec (make generate) -- do not edit.")
    w(" *")
    w(" * Wire-protocol constants, message ids, body layouts (offsets in bytes, little-endian,")
    w(" * unpadded), C structs with pack/unpack, and the field-range table the validator in")
    w(" * protocol.c walks.  Units and ranges: docs/protocol.md. */")
    w("#ifndef BEEARM_GEN_PROTOCOL_IDS_H")
    w("#define BEEARM_GEN_PROTOCOL_IDS_H")
    w("")
    w("#include <stddef.h>")
    w("#include <stdint.h>")
    w("#include <string.h>")
    w("")
    w("/* Little-endian scalar access used by the pack/unpack functions below. */")
    w("static inline void bk_put_le(uint8_t *p, uint64_t v, unsigned n)")
    w("{")
    w("    for (unsigned i = 0; i < n; i++) p[i] = (uint8_t)(v >> (8u * i));")
    w("}")
    w("static inline uint64_t bk_get_le(const uint8_t *p, unsigned n)")
    w("{")
    w("    uint64_t v = 0;")
    w("    for (unsigned i = 0; i < n; i++) v |= (uint64_t)p[i] << (8u * i);")
    w("    return v;")
    w("}")
    w("/* Sign-extending read of an n-byte two's-complement value (well defined for all n). */")
    w("static inline int64_t bk_get_sle(const uint8_t *p, unsigned n)")
    w("{")
    w("    uint64_t v = bk_get_le(p, n);")
    w("    if (n < 8u) {")
    w("        uint64_t sign = (uint64_t)1 << (8u * n - 1u);")
    w("        return (int64_t)(v & (sign - 1u)) - (int64_t)(v & sign);")
    w("    }")
    w("    return v > (uint64_t)INT64_MAX ? -(int64_t)(~v) - 1 : (int64_t)v;")
    w("}")
    w("")
    w(f"#define BK_PROTO_VERSION {PROTOCOL_VERSION}u")
    w(f"#define BK_PROTO_HEADER_SIZE {HEADER_SIZE}u")
    w(f"#define BK_PROTO_CRC_SIZE {CRC_SIZE}u")
    w(f"#define BK_PROTO_MAX_CHUNK {MAX_CHUNK}u")
    w(f"#define BK_PROTO_MAX_BODY {MAX_BODY}u")
    w(f"#define BK_PROTO_MIN_RAW {MIN_RAW}u  /* header + CRC */")
    w(f"#define BK_PROTO_MAX_RAW {MAX_RAW}u  /* decoded frame */")
    w(f"#define BK_PROTO_MAX_WIRE {MAX_WIRE}u  /* COBS-encoded frame + 0x00 delimiter */")
    w(f"#define BK_CRC16_CHECK 0x{CRC16_CHECK:04X}u  /* {CRC16_NAME} of \"123456789\" */")
    w(f"#define BK_CRC32_CHECK 0x{CRC32_CHECK:08X}u  /* {CRC32_NAME} of \"123456789\" */")
    w("")
    w("/* Frame flags. */")
    for n, v, d in FLAGS_DOC:
        w(f"#define BK_FLAG_{n} 0x{v:02X}u  /* {d} */")
    w("")
    for e in ENUMS.values():
        w(f"/* {e.doc} */")
        for n, v, d in e.values:
            w(f"#define BK_{_c_ident(e.name)}_{n} {v}u  /* {d} */")
        w(f"#define BK_{_c_ident(e.name)}_COUNT {len(e.values)}u")
        w(f"#define BK_{_c_ident(e.name)}_LIST(X) \\")
        for n, v, d in e.values:
            w(f"    X({n}, {v}u, \"{d}\") \\")
        w("")
    w("/* Message type ids and body lengths (MIN == MAX unless a byte tail follows). */")
    for m in MESSAGES:
        N = _c_ident(m.name)
        w(f"#define BK_MSG_{N} 0x{m.type_id:02X}u")
        w(f"#define BK_MSG_{N}_MIN_LEN {m.min_len}u")
        w(f"#define BK_MSG_{N}_MAX_LEN {m.max_len}u")
    w(f"#define BK_MSG_COUNT {len(MESSAGES)}u")
    w("")
    w("/* X(name, id, min_len, max_len) for every message. */")
    w("#define BK_MSG_LIST(X) \\")
    for m in MESSAGES:
        w(f"    X({m.name}, 0x{m.type_id:02X}u, {m.min_len}u, {m.max_len}u) \\")
    w("")
    w("/* Field scalar kinds of the range table. */")
    kinds = list(KINDS) + ["bytes"]
    for i, k in enumerate(kinds):
        w(f"#define BK_KIND_{k.upper()} {i}u")
    w("")
    w("/* X(msg_id, offset, kind, count, lo, hi): every field with a range narrower than its")
    w(" * kind (the only ones a validator must check); lo/hi as long long. */")
    w("#define BK_FIELD_RANGES(X) \\")
    for m in MESSAGES:
        for f, off in m.offsets():
            if f.kind == "bytes":
                continue
            lo, hi = f.bounds
            _, _, _, kmin, kmax = KINDS[f.kind]
            enum_vals = sorted(v for _, v, _ in ENUMS[f.enum].values) if f.enum else None
            if enum_vals and enum_vals != list(range(enum_vals[0], enum_vals[-1] + 1)):
                raise AssertionError(f"{m.name}.{f.name}: non-contiguous enum")
            if enum_vals:
                lo, hi = max(lo, enum_vals[0]), min(hi, enum_vals[-1])
            if (lo, hi) == (kmin, kmax) or f.kind in ("u64", "i64"):
                continue
            w(f"    X(0x{m.type_id:02X}u, {off}u, BK_KIND_{f.kind.upper()}, {f.count}u, {lo}LL, {hi}LL) \\")
    w("")
    # Offsets, structs, pack/unpack.
    for m in MESSAGES:
        N = _c_ident(m.name)
        if not m.fields:
            continue
        w(f"/* {m.name} (0x{m.type_id:02X}, {m.direction}): {m.doc} */")
        for f, off in m.offsets():
            w(f"#define BK_MSG_{N}_OFF_{_c_ident(f.name)} {off}u")
        w("typedef struct {")
        for f in m.fields:
            if f.kind == "bytes":
                w(f"    uint16_t {f.name}_len;  /* number of valid bytes in {f.name} */")
                w(f"    uint8_t {f.name}[{m.tail_max}];  /* {f.doc} */")
            else:
                arr = f"[{f.count}]" if f.count > 1 else ""
                w(f"    {KINDS[f.kind][1]} {f.name}{arr};  /* {f.unit}: {f.doc} */")
        w(f"}} bk_msg_{m.name}_t;")
        w("")
        # pack: returns the body length written.
        w(f"static inline size_t bk_msg_{m.name}_pack(const bk_msg_{m.name}_t *m, uint8_t *body)")
        w("{")
        for f, off in m.offsets():
            if f.kind == "bytes":
                w(f"    memcpy(body + {off}, m->{f.name}, m->{f.name}_len);")
                w(f"    return {off}u + m->{f.name}_len;")
                continue
            size = KINDS[f.kind][2]
            for i in range(f.count):
                ref = f"m->{f.name}[{i}]" if f.count > 1 else f"m->{f.name}"
                w(f"    bk_put_le(body + {off + i * size}, (uint64_t){ref}, {size});")
        if not m.has_tail:
            w(f"    return {m.fixed_size}u;")
        w("}")
        w("")
        # unpack: body length already validated by the frame decoder.
        w(f"static inline void bk_msg_{m.name}_unpack(bk_msg_{m.name}_t *m, const uint8_t *body, size_t len)")
        w("{")
        if not m.has_tail:
            w("    (void)len;")
        for f, off in m.offsets():
            if f.kind == "bytes":
                w(f"    m->{f.name}_len = (uint16_t)(len > {off}u ? len - {off}u : 0u);")
                w(f"    if (m->{f.name}_len > {m.tail_max}u) m->{f.name}_len = {m.tail_max}u;")
                w(f"    memcpy(m->{f.name}, body + {off}, m->{f.name}_len);")
                continue
            size = KINDS[f.kind][2]
            ctype = KINDS[f.kind][1]
            getter = "bk_get_sle" if f.kind.startswith("i") else "bk_get_le"
            for i in range(f.count):
                ref = f"m->{f.name}[{i}]" if f.count > 1 else f"m->{f.name}"
                w(f"    {ref} = ({ctype}){getter}(body + {off + i * size}, {size});")
        w("}")
        w("")
    w("#endif")
    return "\n".join(L) + "\n"


def _md(text: str) -> str:
    """Text safe inside a Markdown table cell."""
    return text.replace("|", "\\|")


def _md_range(f: Field) -> str:
    if f.kind == "bytes":
        return "—"
    lo, hi = f.bounds
    _, _, _, kmin, kmax = KINDS[f.kind]
    if f.enum:
        vals = sorted(v for _, v, _ in ENUMS[f.enum].values)
        lo, hi = max(lo, vals[0]), min(hi, vals[-1])
        if (lo, hi) == (vals[0], vals[-1]):
            return f"{f.enum.upper()}_*"
        return f"{f.enum.upper()}_* {lo} … {hi}"
    if (lo, hi) == (kmin, kmax):
        return "any"
    if lo == hi:
        return f"{lo}"
    return f"{lo} … {hi}"


def doc_tables() -> str:
    """Markdown: message index, per-message field tables, enumerations."""
    L: list[str] = []
    w = L.append
    w("<!-- GENERATED by beearm.wire.spec (make generate): edit host/beearm/wire/spec.py -->")
    w("")
    w("### Message index")
    w("")
    w("| id | name | direction | body bytes | purpose |")
    w("| --- | --- | --- | --- | --- |")
    for m in MESSAGES:
        size = str(m.min_len) if m.min_len == m.max_len else f"{m.min_len} … {m.max_len}"
        w(f"| 0x{m.type_id:02X} | `{m.name}` | {m.direction} | {size} | {_md(m.doc)} |")
    w("")
    w("### Message bodies")
    w("")
    for m in MESSAGES:
        w(f"#### 0x{m.type_id:02X} `{m.name}` ({m.direction})")
        w("")
        w(m.doc)
        w("")
        if not m.fields:
            w("Empty body.")
            w("")
            continue
        w("| offset | field | type | unit | range | meaning |")
        w("| --- | --- | --- | --- | --- | --- |")
        for f, off in m.offsets():
            typ = f.kind if f.count == 1 else f"{f.kind}[{f.count}]"
            if f.kind == "bytes":
                typ = f"u8[1…{m.tail_max}]"
            w(f"| {off} | `{f.name}` | {typ} | {f.unit} | {_md_range(f)} | {_md(f.doc)} |")
        w("")
    w("### Enumerations")
    w("")
    w("Frame flags: " + "; ".join(f"`{n}` = 0x{v:02X} ({d})" for n, v, d in FLAGS_DOC)
      + "; other bits reserved (send 0, ignore on receipt).")
    w("")
    for e in ENUMS.values():
        w(f"#### `{e.name.upper()}_*` — {e.doc}")
        w("")
        if e.name == "nak":
            w("| value | name | meaning | `detail` |")
            w("| --- | --- | --- | --- |")
            for n, v, d in e.values:
                w(f"| {v} | `NAK_{n}` | {_md(d)} | {_md(NAK_DETAIL[n])} |")
            w("")
            continue
        w("| value | name | meaning |")
        w("| --- | --- | --- |")
        hexa = e.name in ("cap", "not_ready")
        for n, v, d in e.values:
            w(f"| {hex(v) if hexa else v} | `{e.name.upper()}_{n}` | {_md(d)} |")
        w("")
    return "\n".join(L)


def serial_ms(wire_bytes: int) -> float:
    """Time of ``wire_bytes`` on the serial line (SERIAL_BAUD, 8N1), ms."""
    return wire_bytes * SERIAL_BITS_PER_BYTE / SERIAL_BAUD * 1e3


def doc_sizes() -> str:
    """Markdown: the framing's size limits and every message's size on the wire."""
    tel = BY_NAME["telemetry"]
    tel_wire = wire_size(HEADER_SIZE + tel.max_len + CRC_SIZE)
    per_s = SERIAL_BAUD // SERIAL_BITS_PER_BYTE // tel_wire
    L = [
        "<!-- GENERATED by beearm.wire.spec (make generate): edit host/beearm/wire/spec.py -->",
        "",
        f"* **Sizes**: `MAX_BODY` = {MAX_BODY} bytes (a table chunk: 4-byte offset + {MAX_CHUNK} "
        f"data bytes; the largest fixed body, telemetry, is {tel.max_len} bytes).  A decoded frame "
        f"is {MIN_RAW} … {MAX_RAW} bytes (`MAX_RAW`: {HEADER_SIZE} header + body + {CRC_SIZE} CRC); "
        f"on the wire a frame of n decoded bytes takes at most n + max(1, ⌈n/254⌉) + 1 bytes "
        f"(COBS code bytes, then the delimiter; exactly that for n < 254), at most {MAX_WIRE} "
        f"(`MAX_WIRE`).",
        f"* **Serial budget** at {SERIAL_BAUD} baud, 8N1 ({SERIAL_BITS_PER_BYTE} bits a byte): a "
        f"telemetry record ({tel.max_len}-byte body) is {tel_wire} bytes on the wire and takes "
        f"{serial_ms(tel_wire):.2f} ms, so such a line carries at most {per_s} records/s with "
        f"nothing else on it: over serial, telemetry is decimated (`TELEMETRY_EVERY`), while TCP "
        f"can take every tick.",
        "",
        f"| message | body bytes | frame bytes | on the wire | ms at {SERIAL_BAUD} baud |",
        "| --- | --- | --- | --- | --- |",
    ]
    for m in MESSAGES:
        lo, hi = HEADER_SIZE + m.min_len + CRC_SIZE, HEADER_SIZE + m.max_len + CRC_SIZE
        if lo == hi:
            w = wire_size(hi)
            L.append(f"| `{m.name}` | {m.min_len} | {hi} | {w} | {serial_ms(w):.2f} |")
        else:
            wl, wh = wire_size(lo), wire_size(hi)
            L.append(f"| `{m.name}` | {m.min_len} … {m.max_len} | {lo} … {hi} | {wl} … {wh} | "
                     f"{serial_ms(wl):.2f} … {serial_ms(wh):.2f} |")
    return "\n".join(L)


DOC_PATH = "docs/protocol.md"
DOC_BEGIN = "<!-- gen:protocol-tables -->"
DOC_END = "<!-- /gen:protocol-tables -->"


def _doc_with_tables() -> str:
    """docs/protocol.md with the text between the gen markers replaced by doc_tables().

    The prose around the markers is written by hand in the Markdown file; only the
    tables derive from this catalogue."""

    text = (ROOT / DOC_PATH).read_text()
    a, b = text.find(DOC_BEGIN), text.find(DOC_END)
    if a < 0 or b < a:
        raise RuntimeError(f"{DOC_PATH} lacks the {DOC_BEGIN} ... {DOC_END} markers")
    return text[: a + len(DOC_BEGIN)] + "\n" + doc_tables() + "\n" + text[b:]


def _c_values() -> str:
    """fw/include/beearm/gen/protocol_values.c: a flat int64 view of every body through the generated
    structs, so the C pack/unpack can be checked value by value against Python."""
    L: list[str] = []
    w = L.append
    w("/* GENERATED by beearm.wire.spec (make generate) -- do not edit.")
    w(" *")
    w(" * Flat view of message bodies: every scalar field element in catalogue order as an")
    w(" * int64 (u64 as its bit pattern), then a byte tail one value per byte.  Goes through")
    w(" * the generated structs and pack/unpack of gen/protocol_ids.h, so tests can compare")
    w(" * the C layouts with the Python codec value by value (tests/wire/test_protocol_vectors.py). */")
    w('#include "beearm/protocol.h"')
    w("")
    w("int bk_msg_values_unpack(uint8_t type, const uint8_t *body, size_t len, int64_t *vals, size_t cap)")
    w("{")
    w("    size_t k = 0;")
    w("    switch (type) {")
    for m in MESSAGES:
        nscalar = sum(f.count for f in m.fields if f.kind != "bytes")
        w(f"    case 0x{m.type_id:02X}u: {{")
        if m.min_len == m.max_len:
            w(f"        if (len != {m.min_len}u) return -1;")
        else:
            w(f"        if (len < {m.min_len}u || len > {m.max_len}u) return -1;")
        if not m.fields:
            w("        (void)body; (void)vals; (void)cap;")
            w("        break;")
            w("    }")
            continue
        w(f"        bk_msg_{m.name}_t m;")
        w(f"        bk_msg_{m.name}_unpack(&m, body, len);")
        tail = f" + m.{m.fields[-1].name}_len" if m.has_tail else ""
        w(f"        if (cap < {nscalar}u{tail}) return -1;")
        for f in m.fields:
            if f.kind == "bytes":
                w(f"        for (size_t i = 0; i < m.{f.name}_len; i++) vals[k++] = m.{f.name}[i];")
            elif f.count > 1:
                w(f"        for (size_t i = 0; i < {f.count}u; i++) vals[k++] = (int64_t)m.{f.name}[i];")
            else:
                w(f"        vals[k++] = (int64_t)m.{f.name};")
        w("        break;")
        w("    }")
    w("    default:")
    w("        return -1;")
    w("    }")
    w("    return (int)k;")
    w("}")
    w("")
    w("int bk_msg_values_pack(uint8_t type, const int64_t *vals, size_t nvals, uint8_t *body, size_t cap)")
    w("{")
    w("    size_t k = 0;")
    w("    if (cap < BK_PROTO_MAX_BODY) return -1;")
    w("    switch (type) {")
    for m in MESSAGES:
        nscalar = sum(f.count for f in m.fields if f.kind != "bytes")
        w(f"    case 0x{m.type_id:02X}u: {{")
        if not m.fields:
            w("        (void)body;")
            w("        return nvals == 0 ? 0 : -1;")
            w("    }")
            continue
        if m.has_tail:
            w(f"        if (nvals < {nscalar + 1}u || nvals > {nscalar + m.tail_max}u) return -1;")
        else:
            w(f"        if (nvals != {nscalar}u) return -1;")
        w(f"        bk_msg_{m.name}_t m;")
        for f in m.fields:
            ctype = KINDS[f.kind][1] if f.kind != "bytes" else "uint8_t"
            if f.kind == "bytes":
                w(f"        m.{f.name}_len = (uint16_t)(nvals - k);")
                w(f"        for (size_t i = 0; i < m.{f.name}_len; i++) m.{f.name}[i] = (uint8_t)vals[k++];")
            elif f.count > 1:
                w(f"        for (size_t i = 0; i < {f.count}u; i++) m.{f.name}[i] = ({ctype})vals[k++];")
            else:
                w(f"        m.{f.name} = ({ctype})vals[k++];")
        w(f"        return (int)bk_msg_{m.name}_pack(&m, body);")
        w("    }")
    w("    default:")
    w("        return -1;")
    w("    }")
    w("}")
    return "\n".join(L) + "\n"


SUP_DOC_PATH = "docs/supervisor.md"


def _fault_table() -> str:
    lines = ["<!-- GENERATED by beearm.wire.spec (make generate): edit host/beearm/wire/spec.py -->",
             "", "| code | name | meaning |", "| --- | --- | --- |"]
    lines += [f"| {v} | `FAULT_{n}` | {_md(d)} |" for n, v, d in ENUMS["fault"].values]
    return "\n".join(lines)


def _with_section(path: str, begin: str, end: str, body: str) -> str:
    """The file at ``path`` with the text between its begin/end markers replaced."""

    return _with_section_text((ROOT / path).read_text(), path, begin, end, body)


def _with_section_text(text: str, path: str, begin: str, end: str, body: str) -> str:
    a, b = text.find(begin), text.find(end)
    if a < 0 or b < a:
        raise RuntimeError(f"{path} lacks the {begin} ... {end} markers")
    return text[: a + len(begin)] + "\n" + body + "\n" + text[b:]


def generated_files() -> dict[str, str]:
    """codegen entry: the C header and the generated tables of docs/protocol.md."""
    return {
        "fw/include/beearm/gen/protocol_ids.h": _c_header(),
        "fw/include/beearm/gen/protocol_values.c": _c_values(),
        DOC_PATH: _with_section_text(_doc_with_tables(), DOC_PATH, "<!-- gen:protocol-sizes -->",
                                     "<!-- /gen:protocol-sizes -->", doc_sizes()),
        SUP_DOC_PATH: _with_section(SUP_DOC_PATH, "<!-- gen:fault-codes -->",
                                    "<!-- /gen:fault-codes -->", _fault_table()),
    }
