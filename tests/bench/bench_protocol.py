"""Wire-protocol codec throughput: C (libbeearm via ctypes, one batch call) and Python.

A stream of HIL frames (hil_sense 40-byte bodies, the per-tick plant message) and a
stream of table chunks (256-byte data) are decoded whole; the C figure includes one
ctypes call per stream, so it is the decoder's own speed.  Python is measured for the
split fast path (``Decoder.feed``) and the byte-wise state machine (``push``), and for
encoding.  Frames/s bound the lockstep rate a plant server or fw-host can sustain.
"""

from __future__ import annotations

import time

import protocol_c as PC
from beearm.wire import codec as P

TITLE = "Wire protocol codec throughput (C and Python)"


def _best(fn, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _c_decoder(stream: bytes):
    """A call of the C batch decoder with preallocated buffers (only C is timed)."""
    import ctypes as C

    lib = PC.lib()
    verdicts = (C.c_uint8 * (len(stream) // 2 + 1))()
    frames = (C.c_uint8 * (len(stream) + 16))()
    used = C.c_size_t()
    counters = (C.c_uint32 * 7)()
    args = (stream, len(stream), verdicts, len(verdicts), frames, len(frames), C.byref(used), counters)
    return lambda: lib.bk_proto_decode_all(*args)


def run() -> str:
    sense = [P.HilSense(tick=i, sim_time_ns=i * 1_000_000, counts=(i, -i, 2 * i, 3, -4, 5),
                        qerr_mask=0, flags=0) for i in range(20_000)]
    chunk = [P.TableChunk(offset=256 * i, data=bytes((i + k) % 255 + 1 for k in range(256)))
             for i in range(2_000)]
    rows = []
    for label, msgs in (("hil_sense (40-byte body)", sense), ("table_chunk (260-byte body)", chunk)):
        t_enc = _best(lambda: [m.encode(i & 0xFFFF) for i, m in enumerate(msgs)], 1)
        stream = b"".join(m.encode(i & 0xFFFF) for i, m in enumerate(msgs))
        n = len(msgs)
        verdicts, _, frames = PC.decode_stream(stream)
        assert len(frames) == n and set(verdicts) == {"ok"}
        t_c = _best(_c_decoder(stream))
        t_fast = _best(lambda: P.Decoder().feed(stream))
        small = stream[: len(stream) // 10]
        t_push = _best(lambda: [P.Decoder().push(b) for b in small], 1) * 10
        mb = len(stream) / 1e6
        rows.append(
            f"| {label} | {n:,} | {len(stream):,} | {n / t_c:,.0f} ({mb / t_c:.0f} MB/s) | "
            f"{n / t_fast:,.0f} | {n / t_push:,.0f} | {n / t_enc:,.0f} |"
        )
    return "\n".join([
        "| frames | count | stream bytes | C decode, frames/s | Python feed (fast path), frames/s "
        "| Python push (byte-wise), frames/s | Python encode, frames/s |",
        "| --- | --- | --- | --- | --- | --- | --- |",
        *rows,
        "",
        "C: one `bk_proto_decode_all` call on preallocated buffers in `build/fw/host/libbeearm.so` "
        "(gcc -O2; byte-wise push, nibble-table CRC-16), best of 3; Python 3 `beearm.wire.codec`.  Byte-wise Python is timed on a tenth of the stream and scaled.",
    ])
