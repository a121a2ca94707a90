"""beearm wire protocol: CRC, COBS framing, the incremental decoder and message codecs.

The catalogue (ids, body layouts, units, ranges) lives in ``beearm.wire.spec``;
this module implements the framing that ``fw/src/protocol.c`` implements in C, with the
same verdicts and counters, so that the committed test vectors
(``tests/vectors/protocol.json``) pass in both.

Frame before COBS: ``type u8 | flags u8 | seq u16 | body | crc16 u16`` (little-endian),
CRC-16/CCITT-FALSE over type..body (check 0x29B1).  On the wire: COBS(frame) + 0x00.

Decoder verdicts (one per 0x00 delimiter; consecutive delimiters are idle fill and
count nothing):

* ``ok``            — a valid frame, delivered;
* ``oversize``      — more than MAX_RAW decoded bytes before the delimiter;
* ``bad_cobs``      — the delimiter came inside a COBS block (truncated block);
* ``runt``          — fewer than 6 decoded bytes (header + CRC);
* ``bad_crc``       — CRC-16 mismatch;
* ``unknown_type``  — CRC good, type not in the catalogue;
* ``bad_length``    — CRC good, body length not allowed for the type.

Checks run in that order; the first failing one is the verdict.  A dropped frame is
never delivered; decoding resumes with the byte after the delimiter.  Field-range
validation (``validate_body``) is the receiver's next step and yields a NAK reason.

Messages are dataclasses generated from the catalogue (``HilSense``, ``Telemetry``, …,
CamelCase of the spec name); fields hold the raw wire integers (Q16.16, Q1.15, counts)
as ``int`` or ``tuple[int, ...]`` for arrays, ``bytes`` for a table chunk's data.
"""

from __future__ import annotations

import binascii
import dataclasses
import struct
import zlib
from typing import Any, ClassVar, Iterable

from beearm.wire import spec
from beearm.wire.spec import (
    BY_ID,
    BY_NAME,
    ENUMS,
    FLAG_ACK_REQ,
    FLAG_REPLY,
    HEADER_SIZE,
    MAX_BODY,
    MAX_RAW,
    MAX_WIRE,
    MIN_RAW,
    PROTOCOL_VERSION,
)

__all__ = [
    "crc16", "crc32", "cobs_encode", "cobs_decode", "encode_frame", "parse_raw", "Frame",
    "Decoder", "VERDICTS", "ProtocolError", "validate_body", "pack", "unpack", "encode",
    "decode", "MESSAGE_CLASSES", "FLAG_ACK_REQ", "FLAG_REPLY", "MAX_BODY", "MAX_RAW",
    "MAX_WIRE", "PROTOCOL_VERSION", "NAK", "FAULT", "STATE", "ROLE", "CAP", "PLANE",
]

VERDICTS = ("ok", "oversize", "bad_cobs", "runt", "bad_crc", "unknown_type", "bad_length")
DROP_REASONS = VERDICTS[1:]


class ProtocolError(ValueError):
    """A message that cannot be sent or accepted; ``reason`` is a NAK_* name."""

    def __init__(self, reason: str, message: str):
        super().__init__(message)
        self.reason = reason


# ----------------------------------------------------------------------------- CRC

def crc16(data: bytes, crc: int = spec.CRC16_INIT) -> int:
    """CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, MSB first, no xorout.

    binascii.crc_hqx is exactly this CRC (non-reflected 0x1021, caller's initial value,
    no final xor), computed in C; tests check it against the bitwise definition."""
    return binascii.crc_hqx(data, crc)


def crc32(data: bytes, crc: int = 0) -> int:
    """CRC-32/ISO-HDLC, identical to zlib.crc32 and to the firmware's bk_crc32()."""
    return zlib.crc32(data, crc) & 0xFFFFFFFF


# ----------------------------------------------------------------------------- COBS

def cobs_encode(data: bytes) -> bytes:
    """Consistent Overhead Byte Stuffing (Cheshire & Baker 1999); no delimiter added.

    Works on the runs between zeros: each run becomes 0xFF blocks of 254 bytes plus a
    final block whose code implies the zero that ended the run.  The last run has no
    zero after it, so if it ends on a full block no empty block follows."""
    out = bytearray()
    pieces = bytes(data).split(b"\x00")
    last = len(pieces) - 1
    for i, piece in enumerate(pieces):
        while len(piece) > 254 or (len(piece) == 254 and i < last):
            out.append(0xFF)
            out += piece[:254]
            piece = piece[254:]
        if i == last and len(piece) == 254:
            out.append(0xFF)
            out += piece
        else:
            out.append(len(piece) + 1)
            out += piece
    return bytes(out)


def cobs_decode(data: bytes) -> bytes:
    """Inverse of cobs_encode for one frame without its delimiter; ValueError if malformed."""
    out = bytearray()
    i, n = 0, len(data)
    while i < n:
        code = data[i]
        if code == 0:
            raise ValueError("zero byte inside a COBS frame")
        if i + code > n:
            raise ValueError("COBS block runs past the end of the frame")
        block = data[i + 1 : i + code]
        if 0 in block:
            raise ValueError("zero byte inside a COBS frame")
        out += block
        i += code
        if code != 0xFF and i < n:
            out.append(0)
    return bytes(out)


# ----------------------------------------------------------------------------- frames

@dataclasses.dataclass(frozen=True)
class Frame:
    type: int
    flags: int
    seq: int
    body: bytes

    @property
    def name(self) -> str:
        m = BY_ID.get(self.type)
        return m.name if m else f"0x{self.type:02X}"


def raw_frame(type_id: int, seq: int, body: bytes, flags: int = 0) -> bytes:
    """Decoded frame bytes (header, body, CRC) without any catalogue check."""
    head = struct.pack("<BBH", type_id & 0xFF, flags & 0xFF, seq & 0xFFFF) + bytes(body)
    return head + struct.pack("<H", crc16(head))


def encode_frame(type_id: int, seq: int, body: bytes = b"", flags: int = 0) -> bytes:
    """Wire bytes of one frame (COBS + 0x00); refuses an unknown type or bad body length."""
    m = BY_ID.get(type_id)
    if m is None:
        raise ProtocolError("UNKNOWN_TYPE", f"unknown message type 0x{type_id:02X}")
    if not m.min_len <= len(body) <= m.max_len:
        raise ProtocolError(
            "BAD_LENGTH", f"{m.name}: body of {len(body)} bytes, needs {m.min_len}..{m.max_len}"
        )
    if not (0 <= seq <= 0xFFFF and 0 <= flags <= 0xFF):
        raise ProtocolError("OUT_OF_RANGE", "seq must be u16 and flags u8")
    return cobs_encode(raw_frame(type_id, seq, body, flags)) + b"\x00"


def parse_raw(raw: bytes) -> tuple[str, Frame | None]:
    """Verdict for one decoded (un-COBSed) frame; the Frame when the verdict is ``ok``."""
    if len(raw) > MAX_RAW:
        return "oversize", None
    if len(raw) < MIN_RAW:
        return "runt", None
    if crc16(raw[:-2]) != struct.unpack_from("<H", raw, len(raw) - 2)[0]:
        return "bad_crc", None
    type_id, flags, seq = struct.unpack_from("<BBH", raw)
    m = BY_ID.get(type_id)
    if m is None:
        return "unknown_type", None
    body = bytes(raw[HEADER_SIZE:-2])
    if not m.min_len <= len(body) <= m.max_len:
        return "bad_length", None
    return "ok", Frame(type_id, flags, seq, body)


class Decoder:
    """Incremental byte-stream decoder with per-reason drop counters.

    Mirrors the C decoder's state machine byte for byte: COBS is undone on the fly into a
    MAX_RAW buffer, so memory is bounded whatever arrives.  ``feed`` returns the valid
    frames completed by the bytes given; ``verdicts`` records every delimiter's verdict
    (for the test vectors).  Counters: ``frames`` (ok) and ``dropped[reason]``.
    """

    def __init__(self, keep_verdicts: bool = False):
        self.frames = 0
        self.dropped = {r: 0 for r in DROP_REASONS}
        self.verdicts: list[str] | None = [] if keep_verdicts else None
        self._reset()

    def _reset(self) -> None:
        self._buf = bytearray()
        self._remaining = 0  # data bytes left in the current COBS block
        self._code = 0xFF  # code byte of the current block (0xFF: no implicit zero)
        self._started = False
        self._overflow = False

    def _put(self, b: int) -> None:
        if len(self._buf) >= MAX_RAW:
            self._overflow = True
        else:
            self._buf.append(b)

    def _end(self) -> tuple[str, Frame | None]:
        if self._overflow:
            return "oversize", None
        if self._remaining:
            return "bad_cobs", None
        return parse_raw(bytes(self._buf))

    def push(self, b: int) -> tuple[str, Frame | None] | None:
        """Feed one byte; at a delimiter returns (verdict, frame|None), else None."""
        if b == 0:
            if not self._started:
                return None  # idle fill between frames
            verdict, frame = self._end()
            self._reset()
            self._count(verdict)
            return verdict, frame
        self._started = True
        if self._overflow:
            return None
        if self._remaining == 0:
            if self._code != 0xFF:
                self._put(0)
            self._code = b
            self._remaining = b - 1
        else:
            self._put(b)
            self._remaining -= 1
        return None

    def _count(self, verdict: str) -> None:
        if verdict == "ok":
            self.frames += 1
        else:
            self.dropped[verdict] += 1
        if self.verdicts is not None:
            self.verdicts.append(verdict)

    def _feed_bytewise(self, data: bytes, out: list[Frame]) -> None:
        for b in data:
            r = self.push(b)
            if r is not None and r[1] is not None:
                out.append(r[1])

    def feed(self, data: Iterable[int]) -> list[Frame]:
        """Valid frames completed by ``data``.

        Fast path with identical verdicts: from a frame boundary, the bytes are split at
        their delimiters and each piece short enough that it cannot be oversize is
        un-COBSed in one call (a COBS error there is exactly a block cut by the
        delimiter); long pieces and the unfinished tail go through ``push``."""
        data = bytes(data)
        out: list[Frame] = []
        if self._started:
            cut = data.find(b"\x00")
            if cut < 0:
                self._feed_bytewise(data, out)
                return out
            self._feed_bytewise(data[: cut + 1], out)
            data = data[cut + 1 :]
        pieces = data.split(b"\x00")
        tail = pieces.pop()
        for piece in pieces:
            if not piece:
                continue  # idle fill
            if len(piece) > MAX_RAW:
                self._feed_bytewise(piece + b"\x00", out)
                continue
            try:
                verdict, frame = parse_raw(cobs_decode(piece))
            except ValueError:
                verdict, frame = "bad_cobs", None
            self._count(verdict)
            if frame is not None:
                out.append(frame)
        self._feed_bytewise(tail, out)
        return out

    def stats(self) -> dict[str, int]:
        return {"frames": self.frames, **self.dropped}


# ----------------------------------------------------------------------------- enums

class _Names:
    """NAK.TABLE_CRC == 10, NAK.name(10) == "TABLE_CRC", NAK.doc(10) == words."""

    def __init__(self, e: spec.Enum):
        self._e = e
        for n, v, _ in e.values:
            setattr(self, n, v)

    def name(self, value: int) -> str:
        return self._e.by_value().get(value, (f"UNKNOWN({value})", ""))[0]

    def doc(self, value: int) -> str:
        return self._e.by_value().get(value, ("", "unknown code"))[1]

    def __iter__(self):
        return iter((n, v) for n, v, _ in self._e.values)


NAK = _Names(ENUMS["nak"])
FAULT = _Names(ENUMS["fault"])
STATE = _Names(ENUMS["state"])
ROLE = _Names(ENUMS["role"])
CAP = _Names(ENUMS["cap"])
PLANE = _Names(ENUMS["plane"])
SENSE_FLAG = _Names(ENUMS["sense_flag"])


# ----------------------------------------------------------------------------- bodies

def _field_error(m: spec.Message, f: spec.Field, msg: str) -> ProtocolError:
    return ProtocolError("OUT_OF_RANGE", f"{m.name}.{f.name}: {msg}")


def _check_values(m: spec.Message, values: dict[str, Any]) -> None:
    for f in m.fields:
        v = values[f.name]
        if f.kind == "bytes":
            if not isinstance(v, (bytes, bytearray)) or not 1 <= len(v) <= m.tail_max:
                raise _field_error(m, f, f"needs 1..{m.tail_max} bytes")
            continue
        items = tuple(v) if f.count > 1 else (v,)
        if len(items) != f.count:
            raise _field_error(m, f, f"needs {f.count} values, got {len(items)}")
        lo, hi = f.bounds
        allowed = {val for _, val, _ in ENUMS[f.enum].values} if f.enum else None
        for x in items:
            if isinstance(x, bool) or not isinstance(x, int):
                raise _field_error(m, f, f"{x!r} is not an integer")
            if not lo <= x <= hi:
                raise _field_error(m, f, f"{x} outside {lo}..{hi}")
            if allowed is not None and x not in allowed:
                raise _field_error(m, f, f"{x} is not a {f.enum.upper()}_* value")


def pack(name: str, **values: Any) -> bytes:
    """Body bytes of message ``name`` from its field values (validated)."""
    m = BY_NAME[name]
    for f in m.fields:  # reserved fields default to 0
        if f.name not in values and f.lo == 0 and f.hi == 0:
            values[f.name] = 0
    missing = [f.name for f in m.fields if f.name not in values]
    extra = set(values) - {f.name for f in m.fields}
    if missing or extra:
        raise ProtocolError("BAD_LENGTH", f"{name}: missing {missing}, unexpected {sorted(extra)}")
    _check_values(m, values)
    flat: list[int] = []
    tail = b""
    for f in m.fields:
        if f.kind == "bytes":
            tail = bytes(values[f.name])
        elif f.count > 1:
            flat.extend(values[f.name])
        else:
            flat.append(values[f.name])
    return struct.pack(m.struct_format, *flat) + tail


def _unpack_fields(m: spec.Message, body: bytes) -> dict[str, Any]:
    if not m.min_len <= len(body) <= m.max_len:
        raise ProtocolError("BAD_LENGTH", f"{m.name}: body of {len(body)} bytes")
    flat = struct.unpack_from(m.struct_format, body)
    out: dict[str, Any] = {}
    i = 0
    for f in m.fields:
        if f.kind == "bytes":
            out[f.name] = bytes(body[m.fixed_size :])
        elif f.count > 1:
            out[f.name] = tuple(flat[i : i + f.count])
            i += f.count
        else:
            out[f.name] = flat[i]
            i += 1
    return out


def validate_body(type_id: int, body: bytes) -> str:
    """NAK reason name for a body ("NONE" when it is acceptable) — like bk_msg_validate()."""
    m = BY_ID.get(type_id)
    if m is None:
        return "UNKNOWN_TYPE"
    try:
        _check_values(m, _unpack_fields(m, body))
    except ProtocolError as exc:
        return exc.reason
    return "NONE"


def unpack(type_id: int, body: bytes) -> dict[str, Any]:
    """Field values of a body; ProtocolError (with a NAK reason) if it is invalid."""
    m = BY_ID.get(type_id)
    if m is None:
        raise ProtocolError("UNKNOWN_TYPE", f"unknown message type 0x{type_id:02X}")
    values = _unpack_fields(m, body)
    _check_values(m, values)
    return values


# ----------------------------------------------------------------------------- classes

class MessageBase:
    """Common behaviour of the generated message dataclasses."""

    SPEC: ClassVar[spec.Message]
    TYPE: ClassVar[int]

    def fields(self) -> dict[str, Any]:
        """Field values (a shallow dict; dataclasses.asdict would deep-copy, slowly)."""
        return {f.name: getattr(self, f.name) for f in self.SPEC.fields}

    def body(self) -> bytes:
        return pack(self.SPEC.name, **self.fields())

    def encode(self, seq: int, flags: int = 0) -> bytes:
        return encode_frame(self.TYPE, seq, self.body(), flags)

    @classmethod
    def from_body(cls, body: bytes) -> "MessageBase":
        return cls(**unpack(cls.TYPE, body))

    def __post_init__(self) -> None:
        for f in self.SPEC.fields:  # normalise arrays to tuples so instances compare
            v = getattr(self, f.name)
            if f.count > 1 and not isinstance(v, tuple):
                object.__setattr__(self, f.name, tuple(v))
        _check_values(self.SPEC, self.fields())


def _class_name(name: str) -> str:
    return "".join(p.capitalize() for p in name.split("_"))


def _make_class(m: spec.Message) -> type:
    fields = []
    for f in m.fields:
        typ = bytes if f.kind == "bytes" else (tuple if f.count > 1 else int)
        if f.lo == 0 and f.hi == 0:
            fields.append((f.name, typ, dataclasses.field(default=0)))
        else:
            fields.append((f.name, typ))
    # dataclasses wants defaulted fields last; reserved fields get keyword-only defaults.
    cls = dataclasses.make_dataclass(
        _class_name(m.name), fields, bases=(MessageBase,), frozen=True, kw_only=True,
        namespace={"SPEC": m, "TYPE": m.type_id, "__doc__": f"{m.doc} (0x{m.type_id:02X})"},
    )
    cls.__module__ = __name__
    return cls


MESSAGE_CLASSES: dict[int, type] = {m.type_id: _make_class(m) for m in spec.MESSAGES}
for _cls in MESSAGE_CLASSES.values():
    globals()[_cls.__name__] = _cls
    __all__.append(_cls.__name__)


def encode(msg: MessageBase, seq: int, flags: int = 0) -> bytes:
    """Wire bytes of a message instance."""
    return msg.encode(seq, flags)


def decode(frame: Frame) -> MessageBase:
    """Message instance of a decoded frame; ProtocolError (NAK reason) if its body is invalid."""
    return MESSAGE_CLASSES[frame.type].from_body(frame.body)


def hello(role: int, sw_version: int = 0, capabilities: int = 0, tick_hz: int = 0):
    """The HELLO this end sends (current protocol version, full body size)."""
    return MESSAGE_CLASSES[BY_NAME["hello"].type_id](
        proto_version=PROTOCOL_VERSION, role=role, sw_version=sw_version,
        capabilities=capabilities, tick_hz=tick_hz, max_body=MAX_BODY,
    )
