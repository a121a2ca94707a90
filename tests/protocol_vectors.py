"""Write the protocol test vectors (``tests/vectors/protocol.json``) — once.

The vectors are made from the Python codec and the catalogue, reviewed, and then
COMMITTED: from that point on they are the reference that both the Python and the C
implementations are tested against (``tests/wire/test_protocol_vectors.py``), in both
directions (fields → wire bytes, wire bytes → verdicts, frames and fields).  Unlike the
codegen outputs they are never rewritten by ``make generate``: a change of the wire
format must be a deliberate ``python tests/protocol_vectors.py --write --force`` and a
reviewed diff, together with a protocol version bump.

Contents: CRC check values; COBS examples; for every message type several seeded-random
valid messages (fields, body, wire bytes) including the extreme values of every field;
corrupted streams with the exact verdict sequence, counters and delivered frames; and
well-framed bodies that validation must refuse, with the NAK reason.
"""

from __future__ import annotations

import argparse
import json
import random
import sys

from beearm.paths import ROOT
from beearm.wire import codec as P
from beearm.wire import spec as S

PATH = ROOT / "tests" / "vectors" / "protocol.json"


def _field_value(rng: random.Random, m: S.Message, f: S.Field, mode: str):
    if f.kind == "bytes":
        n = {"min": 1, "max": m.tail_max}.get(mode, rng.randint(1, m.tail_max))
        return bytes(rng.randrange(256) for _ in range(n))
    lo, hi = f.bounds
    if f.enum:
        choices = sorted(v for _, v, _ in S.ENUMS[f.enum].values if lo <= v <= hi)
        lo, hi = choices[0], choices[-1]
        pick = lambda: rng.choice(choices)  # noqa: E731
    else:
        pick = lambda: rng.randint(lo, hi)  # noqa: E731
    one = {"min": lambda: lo, "max": lambda: hi}.get(mode, pick)
    return tuple(one() for _ in range(f.count)) if f.count > 1 else one()


def _jsonable(fields: dict) -> dict:
    return {k: (v.hex() if isinstance(v, bytes) else list(v) if isinstance(v, tuple) else v)
            for k, v in fields.items()}


def _frame_vectors(rng: random.Random) -> list[dict]:
    out = []
    for m in S.MESSAGES:
        for mode in ("min", "max", "rand", "rand"):
            fields = {f.name: _field_value(rng, m, f, mode) for f in m.fields}
            msg = P.MESSAGE_CLASSES[m.type_id](**fields)
            seq = {"min": 0, "max": 0xFFFF}.get(mode, rng.randrange(0x10000))
            flags = rng.choice([0, P.FLAG_ACK_REQ, P.FLAG_REPLY])
            out.append({
                "name": m.name, "type": m.type_id, "flags": flags, "seq": seq,
                "fields": _jsonable(fields), "body": msg.body().hex(),
                "wire": msg.encode(seq, flags).hex(),
            })
            if not m.fields:
                break
    return out


def _stream_vectors(rng: random.Random) -> list[dict]:
    ping = P.Ping(nonce=0x12345678, t_send_ns=0x0102030405060708)
    sense = P.HilSense(tick=1000, sim_time_ns=10**9, counts=(0, 1, -1, 2**31 - 1, -(2**31), 4096),
                       qerr_mask=0, flags=0)
    good = ping.encode(1)
    raw = P.raw_frame(ping.TYPE, 1, ping.body())
    big = P.TableChunk(offset=0, data=bytes(rng.randrange(1, 256) for _ in range(256)))

    def wire(r: bytes) -> bytes:
        return P.cobs_encode(r) + b"\x00"

    flip = bytearray(good)
    flip[3] ^= 0x10  # a data byte inside the first block; stays non-zero
    if flip[3] == 0:
        flip[3] = 0x55
    cases = {
        "single_ok": good,
        "idle_fill": b"\x00\x00" + good + b"\x00\x00\x00",
        "bit_flip_crc": bytes(flip),
        "runt_1": b"\x02\x01\x00",
        "runt_5": wire(raw[:5]),
        "header_only_no_crc": wire(raw[:4]),
        "unknown_type": wire(P.raw_frame(0xEE, 3, b"abc")),
        "type_zero": wire(P.raw_frame(0x00, 3, b"")),
        "bad_length_short": wire(P.raw_frame(ping.TYPE, 4, ping.body()[:-1])),
        "bad_length_long": wire(P.raw_frame(ping.TYPE, 4, ping.body() + b"\x00")),
        "empty_chunk": wire(P.raw_frame(S.BY_NAME["table_chunk"].type_id, 4, b"\x00" * 4)),
        "oversize_by_one": wire(P.raw_frame(S.BY_NAME["table_chunk"].type_id, 5, bytes(S.MAX_BODY + 1))),
        "oversize_long_run": b"\x7f" * 1000 + b"\x00" + good,
        "bad_cobs_truncated_block": bytes([0xF0]) + good[1:],
        "truncated_then_resync": good[: len(good) // 2] + b"\x00" + good,
        "zero_injected": good[:4] + b"\x00" + good[4:],
        "garbage_prefix": bytes(rng.randrange(1, 256) for _ in range(40)) + b"\x00" + sense.encode(9),
        "max_size_frame": big.encode(0xFFFF),
        "back_to_back": ping.encode(1) + sense.encode(2) + P.Arm().encode(3) + big.encode(4),
        "random_garbage": bytes(rng.randrange(256) for _ in range(600)) + b"\x00" + good,
        "noisy_line": bytes(0 if rng.random() < 0.05 else rng.randrange(1, 256) for _ in range(1500))
        + b"\x00" + good,
        "random_cobs_payloads": b"".join(
            P.cobs_encode(bytes(rng.randrange(256) for _ in range(n))) + b"\x00"
            for n in [1, 3, 5, 6, 8, 40, 266, 267, 270] * 3) + good,
    }
    out = []
    for name, stream in cases.items():
        dec = P.Decoder(keep_verdicts=True)
        frames = dec.feed(stream)
        out.append({
            "name": name, "stream": stream.hex(), "verdicts": dec.verdicts,
            "counters": dec.stats(),
            "frames": [{"type": f.type, "flags": f.flags, "seq": f.seq, "body": f.body.hex()}
                       for f in frames],
        })
    return out


def _body_vectors() -> list[dict]:
    """Well-framed bodies that the validator must refuse (and a few it must accept)."""
    out = []

    def case(name: str, body: bytes, reason: str):
        m = S.BY_NAME[name]
        assert P.validate_body(m.type_id, body) == reason, (name, reason)
        out.append({"name": name, "type": m.type_id, "body": body.hex(), "reason": reason})

    act = bytearray(P.HilActuate(tick=1, duty=(0,) * 6, enable=1).body())
    case("hil_actuate", bytes(act), "NONE")
    b = bytearray(act)
    b[4:6] = (-32768).to_bytes(2, "little", signed=True)
    case("hil_actuate", bytes(b), "OUT_OF_RANGE")
    b = bytearray(act)
    b[16] = 0x40
    case("hil_actuate", bytes(b), "OUT_OF_RANGE")
    b = bytearray(act)
    b[17] = 1
    case("hil_actuate", bytes(b), "OUT_OF_RANGE")
    case("hil_actuate", bytes(act[:-1]), "BAD_LENGTH")
    nak = bytearray(P.Nak(ref_type=1, reason=1, ref_seq=0, detail=0).body())
    b = bytearray(nak)
    b[1] = 0
    case("nak", bytes(b), "OUT_OF_RANGE")
    b = bytearray(nak)
    b[1] = len(S.ENUMS["nak"].values)
    case("nak", bytes(b), "OUT_OF_RANGE")
    circ = bytearray(P.TrajCircle(centre=(0, 0, 0), radius=1, plane=0, turns=1, period_ms=1,
                                  rpy=(0, 0, 0)).body())
    case("traj_circle", bytes(circ), "NONE")
    b = bytearray(circ)
    b[12:16] = (0).to_bytes(4, "little")
    case("traj_circle", bytes(b), "OUT_OF_RANGE")
    b = bytearray(circ)
    b[16] = 3
    case("traj_circle", bytes(b), "OUT_OF_RANGE")
    tel = bytearray(S.BY_NAME["telemetry"].max_len)
    case("telemetry", bytes(tel), "NONE")
    b = bytearray(tel)
    b[4] = 3  # state
    case("telemetry", bytes(b), "OUT_OF_RANGE")
    b = bytearray(tel)
    b[5] = len(S.ENUMS["fault"].values)  # fault: the first code past the catalogue
    case("telemetry", bytes(b), "OUT_OF_RANGE")
    hello = bytearray(P.hello(P.ROLE.FIRMWARE).body())
    case("hello", bytes(hello), "NONE")
    b = bytearray(hello)
    b[0:2] = b"\x00\x00"
    case("hello", bytes(b), "OUT_OF_RANGE")
    b = bytearray(hello)
    b[16:18] = (S.MAX_BODY + 1).to_bytes(2, "little")
    case("hello", bytes(b), "OUT_OF_RANGE")
    case("arm", b"\x00", "BAD_LENGTH")
    out.append({"name": "unknown", "type": 0xEE, "body": "", "reason": "UNKNOWN_TYPE"})
    return out


def build() -> dict:
    rng = random.Random(20261213)
    return {
        "about": "beearm wire protocol test vectors (docs/protocol.md); reference, do not regenerate casually",
        "protocol_version": S.PROTOCOL_VERSION,
        "crc16": {"name": S.CRC16_NAME, "check_input": "123456789", "check": S.CRC16_CHECK},
        "crc32": {"name": S.CRC32_NAME, "check_input": "123456789", "check": S.CRC32_CHECK},
        "limits": {"max_body": S.MAX_BODY, "max_raw": S.MAX_RAW, "max_wire": S.MAX_WIRE},
        "frames": _frame_vectors(rng),
        "streams": _stream_vectors(rng),
        "bodies": _body_vectors(),
    }


SEEDS = ROOT / "fw" / "fuzz" / "corpus" / "protocol"


def write_seeds(vectors: dict) -> int:
    """Seed corpus of fw/fuzz/fuzz_protocol from the committed vectors: each valid frame
    and each corrupted stream becomes one input file (names: what it is)."""
    SEEDS.mkdir(parents=True, exist_ok=True)
    for old in SEEDS.glob("*"):
        old.unlink()
    n = 0
    for i, v in enumerate(vectors["frames"]):
        (SEEDS / f"frame-{i:03d}-{v['name']}").write_bytes(bytes.fromhex(v["wire"]))
        n += 1
    for v in vectors["streams"]:
        (SEEDS / f"stream-{v['name']}").write_bytes(bytes.fromhex(v["stream"]))
        n += 1
    for i, v in enumerate(vectors["bodies"]):  # exercises the direct validator path
        (SEEDS / f"body-{i:02d}-{v['name']}").write_bytes(bytes([v["type"]]) + bytes.fromhex(v["body"]))
        n += 1
    return n


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python tests/protocol_vectors.py", description=__doc__.split("\n")[0])
    ap.add_argument("--write", action="store_true", help=f"write {PATH.relative_to(ROOT)}")
    ap.add_argument("--force", action="store_true", help="overwrite the committed reference")
    ap.add_argument("--seeds", action="store_true",
                    help=f"write the fuzz seed corpus {SEEDS.relative_to(ROOT)} from the committed vectors")
    args = ap.parse_args(argv)
    if args.seeds:
        print(f"wrote {write_seeds(json.loads(PATH.read_text()))} seeds to {SEEDS.relative_to(ROOT)}")
        return 0
    text = json.dumps(build(), indent=1) + "\n"
    if not args.write:
        sys.stdout.write(text)
        return 0
    if PATH.exists() and not args.force:
        print(f"{PATH} exists and is the reference; use --force to replace it deliberately")
        return 1
    PATH.parent.mkdir(parents=True, exist_ok=True)
    PATH.write_text(text)
    print(f"wrote {PATH.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
