"""Python wire protocol (beearm.wire.codec): CRC and COBS known answers, framing, the
incremental decoder's verdicts and counters, message pack/unpack/validation.

Known answers are external facts (CRC catalogue check values; the COBS examples of
Cheshire & Baker as reproduced on Wikipedia), not outputs of this code.  Property tests
(hypothesis) cover round trips, arbitrary chunking and garbage resynchronisation.
"""

from __future__ import annotations

import struct
import zlib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beearm.wire import codec as P
from beearm.wire import spec as S
from protocol_strategies import messages

# ------------------------------------------------------------------ known answers


def test_crc_check_values():
    assert P.crc16(b"123456789") == 0x29B1 == S.CRC16_CHECK
    assert P.crc32(b"123456789") == 0xCBF43926 == S.CRC32_CHECK
    assert P.crc16(b"") == 0xFFFF


@given(st.binary(max_size=600), st.integers(0, 600))
def test_crc_incremental(data, cut):
    cut = min(cut, len(data))
    assert P.crc16(data[cut:], P.crc16(data[:cut])) == P.crc16(data)
    assert P.crc32(data[cut:], P.crc32(data[:cut])) == zlib.crc32(data)


def _bitwise_crc16(data: bytes) -> int:
    crc = 0xFFFF
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


@given(st.binary(max_size=300))
def test_crc16_table_matches_bitwise_definition(data):
    assert P.crc16(data) == _bitwise_crc16(data)


COBS_EXAMPLES = [
    (b"\x00", b"\x01\x01"),
    (b"\x00\x00", b"\x01\x01\x01"),
    (b"\x00\x11\x00", b"\x01\x02\x11\x01"),
    (b"\x11\x22\x00\x33", b"\x03\x11\x22\x02\x33"),
    (b"\x11\x22\x33\x44", b"\x05\x11\x22\x33\x44"),
    (b"\x11\x00\x00\x00", b"\x02\x11\x01\x01\x01"),
    (bytes(range(1, 255)), b"\xff" + bytes(range(1, 255))),
    (bytes(range(0, 255)), b"\x01\xff" + bytes(range(1, 255))),
    (bytes(range(1, 256)), b"\xff" + bytes(range(1, 255)) + b"\x02\xff"),
    (bytes(range(2, 256)) + b"\x00", b"\xff" + bytes(range(2, 256)) + b"\x01\x01"),
    (bytes(range(3, 256)) + b"\x00\x01", b"\xfe" + bytes(range(3, 256)) + b"\x02\x01"),
]


@pytest.mark.parametrize("raw,enc", COBS_EXAMPLES)
def test_cobs_known_answers(raw, enc):
    assert P.cobs_encode(raw) == enc
    assert P.cobs_decode(enc) == raw


@given(st.binary(max_size=1200))
def test_cobs_round_trip_and_no_zero(data):
    enc = P.cobs_encode(data)
    assert 0 not in enc
    assert len(enc) <= len(data) + len(data) // 254 + 1
    assert P.cobs_decode(enc) == data


def test_cobs_decode_rejects_malformed():
    with pytest.raises(ValueError):
        P.cobs_decode(b"\x05\x11\x22")  # block runs past the end
    with pytest.raises(ValueError):
        P.cobs_decode(b"\x03\x11\x00")


# ------------------------------------------------------------------ frames and decoder


@settings(max_examples=300)
@given(messages(), st.integers(0, 0xFFFF), st.integers(0, 0xFF))
def test_message_round_trip(msg, seq, flags):
    wire = msg.encode(seq, flags)
    assert wire[-1] == 0 and 0 not in wire[:-1]
    assert len(wire) <= S.MAX_WIRE
    dec = P.Decoder()
    frames = dec.feed(wire)
    assert len(frames) == 1 and dec.stats() == {"frames": 1, **{r: 0 for r in P.DROP_REASONS}}
    fr = frames[0]
    assert (fr.type, fr.flags, fr.seq) == (msg.TYPE, flags, seq)
    assert P.decode(fr) == msg
    assert P.validate_body(fr.type, fr.body) == "NONE"


@settings(max_examples=100)
@given(st.lists(messages(), min_size=1, max_size=8), st.data())
def test_stream_in_arbitrary_chunks(msgs, data):
    stream = b"".join(m.encode(i) for i, m in enumerate(msgs))
    cuts = sorted(data.draw(st.lists(st.integers(0, len(stream)), max_size=10)))
    dec = P.Decoder()
    out = []
    prev = 0
    for c in cuts + [len(stream)]:
        out += dec.feed(stream[prev:c])
        prev = c
    assert [P.decode(f) for f in out] == msgs
    assert [f.seq for f in out] == list(range(len(msgs)))


@settings(max_examples=200)
@given(st.binary(max_size=2000), messages())
def test_garbage_then_resync(garbage, msg):
    """Whatever precedes it, a valid frame after a delimiter is decoded; no exceptions."""
    dec = P.Decoder(keep_verdicts=True)
    dec.feed(garbage)
    got = dec.feed(b"\x00" + msg.encode(42))
    assert got and P.decode(got[-1]) == msg
    assert sum(dec.stats().values()) == len(dec.verdicts)


def _wire(raw: bytes) -> bytes:
    return P.cobs_encode(raw) + b"\x00"


def test_decoder_verdicts():
    ping = P.Ping(nonce=1, t_send_ns=2)
    good = P.raw_frame(ping.TYPE, 5, ping.body())
    cases = {
        "ok": _wire(good),
        "bad_crc": _wire(good[:-1] + bytes([good[-1] ^ 1])),
        "runt": _wire(good[:5]),
        "unknown_type": _wire(P.raw_frame(0xEE, 1, b"")),
        "bad_length": _wire(P.raw_frame(ping.TYPE, 1, ping.body()[:-1])),
        "oversize": _wire(P.raw_frame(0x31, 1, bytes(S.MAX_BODY + 1))),
        # First code byte claims a block longer than the frame: delimiter inside a block.
        "bad_cobs": bytes([0xF0]) + P.cobs_encode(good)[1:] + b"\x00",
    }
    for expect, wire in cases.items():
        dec = P.Decoder(keep_verdicts=True)
        dec.feed(wire)
        assert dec.verdicts == [expect], expect
    # Idle delimiters count nothing.
    dec = P.Decoder(keep_verdicts=True)
    dec.feed(b"\x00\x00\x00")
    assert dec.verdicts == [] and sum(dec.stats().values()) == 0


def test_oversize_is_bounded_and_recovers():
    dec = P.Decoder()
    dec.feed(b"\x01" * 100_000)
    assert len(dec._buf) <= S.MAX_RAW
    out = dec.feed(b"\x00" + P.Ping(nonce=9, t_send_ns=0).encode(1))
    assert dec.dropped["oversize"] == 1 and len(out) == 1


def test_largest_frame_fits():
    chunk = P.TableChunk(offset=0, data=bytes(range(256)))
    wire = chunk.encode(0xFFFF)
    assert len(wire) == S.MAX_WIRE
    assert P.decode(P.Decoder().feed(wire)[0]) == chunk


# ------------------------------------------------------------------ validation


def test_encoder_refuses_bad_frames():
    with pytest.raises(P.ProtocolError) as e:
        P.encode_frame(0xEE, 0, b"")
    assert e.value.reason == "UNKNOWN_TYPE"
    with pytest.raises(P.ProtocolError) as e:
        P.encode_frame(S.BY_NAME["ping"].type_id, 0, b"\x00" * 11)
    assert e.value.reason == "BAD_LENGTH"


def test_range_validation():
    with pytest.raises(P.ProtocolError):
        P.HilActuate(tick=0, duty=(0, 0, 0, 0, 0, -32768), enable=0)
    with pytest.raises(P.ProtocolError):
        P.HilActuate(tick=0, duty=(0,) * 6, enable=0x40)
    with pytest.raises(P.ProtocolError):
        P.Nak(ref_type=1, reason=0, ref_seq=0, detail=0)
    with pytest.raises(P.ProtocolError):
        P.Nak(ref_type=1, reason=99, ref_seq=0, detail=0)
    # A well-framed body whose reserved byte is set is a NAK OUT_OF_RANGE, not a crash.
    body = bytearray(P.HilActuate(tick=1, duty=(1,) * 6, enable=3).body())
    body[-1] = 1
    assert P.validate_body(0x51, bytes(body)) == "OUT_OF_RANGE"
    assert P.validate_body(0x51, bytes(body[:-1])) == "BAD_LENGTH"
    assert P.validate_body(0xEE, b"") == "UNKNOWN_TYPE"


def test_enum_words_and_mirrors():
    assert P.NAK.TABLE_CRC == 10 and P.NAK.name(10) == "TABLE_CRC"
    assert "CRC-32" in P.NAK.doc(10)
    assert P.FAULT.LINK_LOSS == 6 and P.STATE.FAULT == 2


def test_hil_messages_layout():
    """The plant server depends on these layouts: pin their sizes and field order."""
    s = P.HilSense(tick=7, sim_time_ns=1_000_000, counts=(1, -2, 3, -4, 5, -6), qerr_mask=0x21, flags=1)
    body = s.body()
    assert len(body) == 40
    assert struct.unpack("<IQ6iBBH", body) == (7, 1_000_000, 1, -2, 3, -4, 5, -6, 0x21, 1, 0)
    a = P.HilActuate(tick=7, duty=(32767, -32767, 0, 1, -1, 100), enable=0x3F)
    assert struct.unpack("<I6hBB", a.body()) == (7, 32767, -32767, 0, 1, -1, 100, 0x3F, 0)


def test_generated_protocol_files_current():
    """Independent of other generators: protocol_ids.h and docs/protocol.md tables."""
    from beearm.paths import ROOT

    for rel, text in S.generated_files().items():
        assert (ROOT / rel).read_text() == text, f"{rel} stale: run make generate"
