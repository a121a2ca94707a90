"""ctypes view of the firmware's C protocol implementation (fw/src/{crc,cobs,protocol}.c).

Used to test the C code against the same vectors and random streams as the Python
codec (``beearm.wire.codec``), and by host tools that want the firmware's own decoder.
All functions take Python bytes and return Python values; buffers are sized from the
generated limits, so a call can never overrun them.
"""

from __future__ import annotations

import ctypes as C
from functools import lru_cache

from beearm.native import library
from beearm.wire import spec as S

_DROPS = ("oversize", "bad_cobs", "runt", "bad_crc", "unknown_type", "bad_length")
#: bk_rx_t values -> verdict names used by beearm.wire.codec
RX_NAMES = {1: "ok", 2: "oversize", 3: "bad_cobs", 4: "runt", 5: "bad_crc", 6: "unknown_type", 7: "bad_length"}
_NAK_BY_VALUE = {v: n for n, v, _ in S.ENUMS["nak"].values}

_u8p = C.POINTER(C.c_uint8)


@lru_cache(maxsize=None)
def lib() -> C.CDLL:
    L = library()
    L.bk_crc16.argtypes = [C.c_uint16, C.c_char_p, C.c_size_t]
    L.bk_crc16.restype = C.c_uint16
    L.bk_crc32.argtypes = [C.c_uint32, C.c_char_p, C.c_size_t]
    L.bk_crc32.restype = C.c_uint32
    L.bk_cobs_encode.argtypes = [C.c_char_p, C.c_size_t, _u8p, C.c_size_t]
    L.bk_cobs_encode.restype = C.c_size_t
    L.bk_cobs_decode.argtypes = [C.c_char_p, C.c_size_t, _u8p, C.c_size_t, C.POINTER(C.c_size_t)]
    L.bk_cobs_decode.restype = C.c_int
    L.bk_frame_encode.argtypes = [C.c_uint8, C.c_uint8, C.c_uint16, C.c_char_p, C.c_size_t, _u8p, C.c_size_t]
    L.bk_frame_encode.restype = C.c_size_t
    L.bk_msg_validate.argtypes = [C.c_uint8, C.c_char_p, C.c_size_t, C.POINTER(C.c_uint32)]
    L.bk_msg_validate.restype = C.c_uint8
    L.bk_proto_decode_all.argtypes = [
        C.c_char_p, C.c_size_t, _u8p, C.c_size_t, _u8p, C.c_size_t, C.POINTER(C.c_size_t),
        C.POINTER(C.c_uint32),
    ]
    L.bk_proto_decode_all.restype = C.c_size_t
    L.bk_msg_values_unpack.argtypes = [C.c_uint8, C.c_char_p, C.c_size_t, C.POINTER(C.c_int64), C.c_size_t]
    L.bk_msg_values_unpack.restype = C.c_int
    L.bk_msg_values_pack.argtypes = [C.c_uint8, C.POINTER(C.c_int64), C.c_size_t, _u8p, C.c_size_t]
    L.bk_msg_values_pack.restype = C.c_int
    for name in ("bk_nak_text", "bk_fault_text"):
        getattr(L, name).argtypes = [C.c_uint8]
        getattr(L, name).restype = C.c_char_p
    return L


def crc16(data: bytes) -> int:
    return lib().bk_crc16(S.CRC16_INIT, data, len(data))


def crc32(data: bytes, crc: int = 0) -> int:
    return lib().bk_crc32(crc, data, len(data))


def cobs_encode(data: bytes) -> bytes | None:
    cap = len(data) + len(data) // 254 + 1
    out = (C.c_uint8 * cap)()
    n = lib().bk_cobs_encode(data, len(data), out, cap)
    return bytes(out[:n]) if n else None


def cobs_decode(data: bytes) -> bytes | None:
    out = (C.c_uint8 * max(1, len(data)))()
    n = C.c_size_t()
    rc = lib().bk_cobs_decode(data, len(data), out, len(out), C.byref(n))
    return bytes(out[: n.value]) if rc == 0 else None


def encode_frame(type_id: int, seq: int, body: bytes, flags: int = 0) -> bytes | None:
    """C encoder's wire bytes, or None when it refuses the frame."""
    out = (C.c_uint8 * S.MAX_WIRE)()
    n = lib().bk_frame_encode(type_id, flags, seq, body, len(body), out, S.MAX_WIRE)
    return bytes(out[:n]) if n else None


def validate_body(type_id: int, body: bytes) -> str:
    off = C.c_uint32(0)
    return _NAK_BY_VALUE.get(lib().bk_msg_validate(type_id, body, len(body), C.byref(off)), "?")


def decode_stream(stream: bytes) -> tuple[list[str], dict[str, int], list[tuple[int, int, int, bytes]]]:
    """(verdicts, counters, frames) of a fresh C decoder over the whole stream."""
    max_v = len(stream) // 2 + 1  # every verdict needs a non-zero byte and a delimiter
    verdicts = (C.c_uint8 * max_v)()
    cap = len(stream) * 2 + 16  # frames take at most 6 + body bytes, fewer than wire bytes + 6
    frames = (C.c_uint8 * cap)()
    used = C.c_size_t()
    counters = (C.c_uint32 * 7)()
    nv = lib().bk_proto_decode_all(stream, len(stream), verdicts, max_v, frames, cap, C.byref(used), counters)
    assert nv <= max_v
    out, buf, i = [], bytes(frames[: used.value]), 0
    while i < len(buf):
        blen = buf[i + 4] | buf[i + 5] << 8
        out.append((buf[i], buf[i + 1], buf[i + 2] | buf[i + 3] << 8, buf[i + 6 : i + 6 + blen]))
        i += 6 + blen
    stats = {"frames": counters[0], **{r: counters[1 + k] for k, r in enumerate(_DROPS)}}
    return [RX_NAMES[v] for v in verdicts[:nv]], stats, out


def values_unpack(type_id: int, body: bytes) -> list[int] | None:
    """Flat int64 field values the generated C structs read from body (u64 as bits)."""
    vals = (C.c_int64 * (S.MAX_BODY + 64))()
    n = lib().bk_msg_values_unpack(type_id, body, len(body), vals, len(vals))
    return None if n < 0 else list(vals[:n])


def values_pack(type_id: int, values: list[int]) -> bytes | None:
    arr = (C.c_int64 * max(1, len(values)))(*values)
    out = (C.c_uint8 * S.MAX_BODY)()
    n = lib().bk_msg_values_pack(type_id, arr, len(values), out, S.MAX_BODY)
    return None if n < 0 else bytes(out[:n])


def flat_values(type_id: int, fields: dict) -> list[int]:
    """Python field dict -> the flat int64 order of bk_msg_values_* (u64 as signed bits)."""
    m = S.BY_ID[type_id]
    flat: list[int] = []
    for f in m.fields:
        v = fields[f.name]
        if f.kind == "bytes":
            flat.extend(bytes(v))
        elif f.count > 1:
            flat.extend(v)
        else:
            flat.append(v)
    return [x - (1 << 64) if x >= 1 << 63 else x for x in flat]


def nak_text(code: int) -> str:
    return lib().bk_nak_text(code).decode()


def fault_text(code: int) -> str:
    return lib().bk_fault_text(code).decode()
