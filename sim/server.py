"""Plant server: the MuJoCo arm on a TCP socket, speaking the wire protocol's HIL messages.

Run: ``python -m beearm.sim.server --port 5600 [--mode lockstep|paced] [--log run.csv]``
(binds 127.0.0.1 only).  One controller at a time; each connection is a *session*:

1. the server sends HELLO (role PLANT, capability HIL, tick_hz = 1/Ts), resets the plant
   to ``q0`` (tick 0, unpowered) and sends ``hil_sense`` for tick 0 with flags b0 set
   ("plant (re)started");
2. for every ``hil_sense`` (tick k) the controller answers ``hil_actuate`` echoing k;
   duty_j = raw_j / 32768 (Q1.15, |raw| ≤ 32767), enable bit j gates drive j;
3. the plant applies it for one tick Ts, then sends ``hil_sense`` (k + 1).

Lockstep (default): the plant owns the clock and steps only after the actuation echoing
the current tick arrives — no wall clock is involved, so a deterministic controller
gives a byte-identical log on every run (tested).  If none arrives within ``timeout``
seconds the drives are made safe (0 V), ``timeouts`` is counted, the sense is re-sent
and the server keeps waiting; after ``max_timeouts`` consecutive timeouts the controller
is dropped.

Paced (``--mode paced``): the plant steps at wall-clock deadlines t0 + k·Ts whatever the
controller does.  An actuation for tick k must arrive before deadline k + 1; if it
does not, ``late`` is counted and the previous duties are held (as the FPGA's duty
registers would), and after ``timeout`` s without a valid actuation the drives go safe
(``timeouts``).  A server that itself falls behind by more than a tick counts an
``overrun`` and re-synchronises its schedule instead of bursting.  The log gains an
``rtt_us`` column (sense sent → matching actuation received).

Robustness: nothing a controller sends can stop the server.  Framing errors (garbage,
bad CRC, …) are counted per decoder reason in ``malformed``; an ``hil_actuate`` whose
fields are out of range (e.g. duty −32768, reserved bits) is NAKed and counted in
``invalid``; an actuation echoing another tick is counted in ``wrong_tick`` (ignored);
other valid frames are counted in ``unexpected`` (PING is answered with PONG, HELLO
with HELLO/REPLY).  On disconnect, timeout or any error the plant is made safe
(unpowered: all terminal voltages 0) and the server waits for the next controller.

Log (``--log FILE``, CSV, one row per plant step, documented in docs/plant.md):
``#`` comment lines (format version, plant settings, session starts, events), then the
header ``tick,time_s,q1..q6,qd1..qd6,counts1..counts6,duty1..duty6,i1..i6,enable,late,
malformed,invalid,wrong_tick,timeouts[,rtt_us]``: the state sensed at ``tick`` (rad,
rad/s, raw counts), the actuation applied over [tick, tick+1) (duty fractions after
Q1.15 decoding, enable bitmask), the motor currents at the end of that step (A) and the
session's cumulative counters after that tick.
Floats are written with ``repr`` (exact round trip).  :func:`read_log` loads it.
"""

from __future__ import annotations

import argparse
import binascii
import hashlib
import logging
import select
import socket
import struct
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np

from beearm.arm.dh import N_JOINTS
from beearm.sim.params import DEFAULT_PATH
from beearm.sim.plant import Plant
from beearm.sim.sensors import EncoderConfig
from beearm.wire import codec as P
from beearm.wire import spec

log = logging.getLogger("beearm.sim.server")

LOG_VERSION = 1
COUNTERS = ("late", "malformed", "invalid", "wrong_tick", "timeouts")
DUTY_SCALE = 1.0 / 32768.0  # Q1.15
_HIL_ACTUATE = P.BY_NAME["hil_actuate"].type_id
_HIL_SENSE = P.BY_NAME["hil_sense"].type_id
_HELLO = P.BY_NAME["hello"].type_id
_PING = P.BY_NAME["ping"].type_id
_NAK = P.BY_NAME["nak"].type_id
_SENSE_STRUCT = struct.Struct(P.BY_NAME["hil_sense"].struct_format)
_ACT_SPEC = P.BY_NAME["hil_actuate"]
_ACT_STRUCT = struct.Struct(_ACT_SPEC.struct_format)
# per flat value (lo, hi) from the catalogue: the per-tick check without the generic
# dataclass machinery (whose cost exceeds the MuJoCo step); any failure falls back to
# beearm.wire.codec.unpack for the NAK reason, so the verdicts stay the catalogue's.
_ACT_BOUNDS = tuple(f.bounds for f in _ACT_SPEC.fields for _ in range(f.count))
if (_SENSE_STRUCT.size != P.BY_NAME["hil_sense"].fixed_size
        or len(_ACT_BOUNDS) != len(_ACT_STRUCT.unpack(bytes(_ACT_STRUCT.size)))):
    raise RuntimeError("beearm.wire.spec's HIL layouts changed: update the server's fast path")
_HEAD = struct.Struct("<BBH")
_CRC = struct.Struct("<H")
_COBS_CODE = [bytes((n + 1,)) for n in range(254)]  # code byte of a zero-free run of n
_ACT_RAW_LEN = spec.HEADER_SIZE + _ACT_STRUCT.size + spec.CRC_SIZE


def _crc16(data: bytes) -> int:
    # CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection) is binascii's CRC-CCITT
    # started at 0xFFFF: C speed; tests check it against beearm.wire.codec.crc16
    return binascii.crc_hqx(data, 0xFFFF)


def fast_frame(type_id: int, seq: int, body: bytes) -> bytes:
    """Wire bytes of one frame, as beearm.wire.codec.encode_frame makes them (tested equal),
    for frames whose zero-free runs are all < 254 bytes (always true of hil_sense); longer
    runs go through the reference encoder."""
    head = _HEAD.pack(type_id, 0, seq) + body
    raw = head + _CRC.pack(_crc16(head))
    parts = raw.split(b"\x00")
    if max(map(len, parts)) >= 254:
        return P.cobs_encode(raw) + b"\x00"
    return b"".join([_COBS_CODE[len(x)] + x for x in parts]) + b"\x00"


@dataclass(frozen=True)
class Actuation:
    tick: int
    duty: tuple  # raw Q1.15
    enable: int


_SAFE = Actuation(0, (0,) * N_JOINTS, 0)
_VOLT_MASKS = np.array([[(m >> j) & 1 for j in range(N_JOINTS)] for m in range(1 << N_JOINTS)], dtype=float)


def log_columns(paced: bool) -> list[str]:
    j = range(1, N_JOINTS + 1)
    cols = ["tick", "time_s"]
    for name in ("q", "qd", "counts", "duty", "i"):
        cols += [f"{name}{i}" for i in j]
    cols += ["enable", *COUNTERS]
    return cols + (["rtt_us"] if paced else [])


@dataclass
class Stats:
    """Counters of one session (the log carries them per tick) and of the server."""

    late: int = 0
    malformed: int = 0
    invalid: int = 0
    wrong_tick: int = 0
    timeouts: int = 0
    unexpected: int = 0
    overruns: int = 0
    ticks: int = 0
    malformed_by_reason: dict[str, int] = field(default_factory=dict)
    end: str = ""  # why the session ended: "disconnect", "timeout", "ticks", "stopped", "error: …"

    def row(self) -> list[int]:
        return [getattr(self, c) for c in COUNTERS]


class _Disconnected(Exception):
    pass


class _Decoder(P.Decoder):
    """``beearm.wire.codec.Decoder`` with a fast path for the common case — whole frames in
    one ``recv`` — giving the same verdicts and counters: a chunk that starts at a frame
    boundary is split at its 0x00 delimiters and each short piece (≤ MAX_RAW wire bytes,
    so it cannot be oversize) is un-COBSed in one call; anything else (a long piece, a
    frame split across reads) goes through the reference byte-wise state machine."""

    def feed(self, data) -> list[P.Frame]:
        data = bytes(data)
        if self._started or not data:
            return super().feed(data)
        out: list[P.Frame] = []
        pieces = data.split(b"\x00")
        tail = pieces.pop()  # bytes after the last delimiter: an unfinished frame
        for piece in pieces:
            if not piece:
                continue  # idle fill
            if len(piece) > P.MAX_RAW:
                out += super().feed(piece + b"\x00")
                continue
            try:
                raw = P.cobs_decode(piece)
            except ValueError:
                verdict, frame = "bad_cobs", None
            else:
                if (len(raw) == _ACT_RAW_LEN and raw[0] == _HIL_ACTUATE
                        and _crc16(raw[:-2]) == _CRC.unpack_from(raw, len(raw) - 2)[0]):
                    # the per-tick frame, already known good: what parse_raw would return
                    verdict = "ok"
                    frame = P.Frame(raw[0], raw[1], _HEAD.unpack_from(raw)[2], raw[spec.HEADER_SIZE:-2])
                else:
                    verdict, frame = P.parse_raw(raw)
            if verdict == "ok":
                self.frames += 1
                out.append(frame)
            else:
                self.dropped[verdict] += 1
            if self.verdicts is not None:
                self.verdicts.append(verdict)
        if tail:
            out += super().feed(tail)
        return out


class PlantServer:
    """Serve ``plant`` to one controller at a time on 127.0.0.1:``port`` (0: ephemeral)."""

    def __init__(
        self,
        plant: Plant | None = None,
        *,
        port: int = 0,
        mode: str = "lockstep",
        timeout: float = 1.0,
        max_timeouts: int = 5,
        max_ticks: int | None = None,
        q0=None,
        log_path: str | Path | None = None,
    ):
        if mode not in ("lockstep", "paced"):
            raise ValueError(f"mode must be 'lockstep' or 'paced', got {mode!r}")
        if not timeout > 0 or max_timeouts < 1:
            raise ValueError("timeout must be > 0 and max_timeouts ≥ 1")
        if max_ticks is not None and not (isinstance(max_ticks, int) and max_ticks >= 0):
            raise ValueError(f"max_ticks must be an int ≥ 0, got {max_ticks!r}")
        self.plant = plant or Plant()
        self.mode = mode
        self.timeout = float(timeout)
        self.max_timeouts = int(max_timeouts)
        self.max_ticks = max_ticks
        self.q0 = None if q0 is None else np.asarray(q0, dtype=float)
        self.plant.reset(self.q0)  # validates q0 now, not at the first connection
        self.sessions: list[Stats] = []
        self._stop = threading.Event()
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._sock.bind(("127.0.0.1", port))
        self._sock.listen(1)
        self.port = self._sock.getsockname()[1]
        self._logf: IO[str] | None = None
        if log_path is not None:
            self._logf = open(log_path, "w", newline="\n")
            self._write_log_header()
        self._thread: threading.Thread | None = None
        self._seq = 0

    # ------------------------------------------------------------------ lifecycle
    def serve(self, max_sessions: int | None = None) -> None:
        """Accept controllers until :meth:`stop` (or ``max_sessions`` sessions)."""
        try:
            while not self._stop.is_set():
                if max_sessions is not None and len(self.sessions) >= max_sessions:
                    break
                r, _, _ = select.select([self._sock], [], [], 0.05)
                if not r:
                    continue
                try:
                    conn, _addr = self._sock.accept()
                except OSError as exc:  # e.g. the peer gave up between select and accept
                    log.info("accept failed: %s", exc)
                    continue
                self._session(conn)
        finally:
            self.plant.safe()
            self._sock.close()
            if self._logf:
                self._logf.close()
                self._logf = None

    def start(self, max_sessions: int | None = None) -> "PlantServer":
        """Serve in a background thread (for tests and in-process runners)."""
        self._thread = threading.Thread(target=self.serve, args=(max_sessions,), daemon=True)
        self._thread.start()
        return self

    def stop(self, join: bool = True) -> None:
        self._stop.set()
        if join and self._thread is not None:
            self._thread.join(timeout=10)

    def join(self, timeout: float | None = None) -> None:
        if self._thread is not None:
            self._thread.join(timeout)

    # ------------------------------------------------------------------ logging
    def _write_log_header(self) -> None:
        p = self.plant
        enc = p.encoders.config
        digest = hashlib.sha256(DEFAULT_PATH.read_bytes()).hexdigest()[:16]
        lines = [
            f"# beearm plant log v{LOG_VERSION}",
            f"# mode={self.mode} ts_s={p.ts!r} substeps={p.params.substeps} integrator={p.params.integrator}",
            f"# payload_scale={p.payload_scale!r} friction_scale={p.friction_scale!r} v_bus={p.v_bus!r}",
            f"# encoder noise_counts={enc.noise_counts!r} miss_prob={enc.miss_prob!r} "
            f"latency_ticks={enc.latency_ticks} seed={enc.seed}",
            "# counts_per_rad=" + " ".join(repr(float(c)) for c in p.counts_per_rad),
            f"# plant.toml sha256[:16]={digest}",
            ",".join(log_columns(self.mode == "paced")),
        ]
        self._logf.write("\n".join(lines) + "\n")

    def _comment(self, text: str) -> None:
        if self._logf:
            self._logf.write(f"# {text}\n")

    def _row(self, tick, q, qd, counts, duties, current, enable, stats, rtt_us=None) -> None:
        if not self._logf:
            return
        vals = [str(tick), repr(tick * self.plant.ts)]
        vals += map(repr, q.tolist())  # Python floats: repr is the exact round trip
        vals += map(repr, qd.tolist())
        vals += map(str, counts.tolist())
        vals += map(repr, duties.tolist())
        vals += map(repr, current.tolist())
        vals += [str(enable), *map(str, stats.row())]
        if self.mode == "paced":
            vals.append("" if rtt_us is None else f"{rtt_us:.1f}")
        self._logf.write(",".join(vals) + "\n")

    # ------------------------------------------------------------------ wire
    def _send(self, conn, msg, flags: int = 0) -> None:
        data = msg.encode(self._seq, flags)
        self._seq = (self._seq + 1) & 0xFFFF
        try:
            conn.sendall(data)
        except OSError as exc:
            raise _Disconnected(f"send failed: {exc}") from exc

    def _send_sense(self, conn, restarted: bool = False) -> None:
        # packed directly (every field is in range by construction: u32 tick, u64 ns,
        # int32 counts); the dataclass path costs more than the MuJoCo step
        p = self.plant
        body = _SENSE_STRUCT.pack(p.tick & 0xFFFFFFFF, p.sim_time_ns & 0xFFFFFFFFFFFFFFFF,
                                  *p.counts.tolist(), 0, P.SENSE_FLAG.RESTARTED if restarted else 0, 0)
        data = fast_frame(_HIL_SENSE, self._seq, body)
        self._seq = (self._seq + 1) & 0xFFFF
        try:
            conn.sendall(data)
        except OSError as exc:
            raise _Disconnected(f"send failed: {exc}") from exc

    def _read(self, conn, dec: P.Decoder, wait: float, stats: Stats) -> list[P.Frame]:
        r, _, _ = select.select([conn], [], [], max(0.0, wait))
        if not r:
            return []
        try:
            data = conn.recv(65536)
        except OSError as exc:
            raise _Disconnected(f"recv failed: {exc}") from exc
        if not data:
            raise _Disconnected("controller closed the connection")
        before = sum(dec.dropped.values())
        frames = dec.feed(data)
        if sum(dec.dropped.values()) != before:
            stats.malformed = sum(dec.dropped.values())
            stats.malformed_by_reason = {k: v for k, v in dec.dropped.items() if v}
        return frames

    def _handle(self, conn, frame: P.Frame, stats: Stats):
        """Act on one well-framed frame; returns a decoded HilActuate or None."""
        if frame.type == _HIL_ACTUATE and len(frame.body) == _ACT_STRUCT.size:
            vals = _ACT_STRUCT.unpack(frame.body)
            if all(lo <= v <= hi for v, (lo, hi) in zip(vals, _ACT_BOUNDS)):
                return Actuation(vals[0], vals[1:1 + N_JOINTS], vals[1 + N_JOINTS])
        try:
            v = P.unpack(frame.type, frame.body)  # field ranges checked here
        except P.ProtocolError as exc:
            stats.invalid += 1
            if frame.type != _NAK:  # never NAK a NAK (no ping-pong of refusals)
                self._send(conn, P.MESSAGE_CLASSES[_NAK](
                    ref_type=frame.type, reason=getattr(P.NAK, exc.reason), ref_seq=frame.seq, detail=0))
            return None
        if frame.type == _HIL_ACTUATE:
            return Actuation(v["tick"], v["duty"], v["enable"])
        if frame.type == _PING:
            self._send(conn, P.MESSAGE_CLASSES[P.BY_NAME["pong"].type_id](
                nonce=v["nonce"], t_send_ns=v["t_send_ns"]), P.FLAG_REPLY)
            return None
        if frame.type == _HELLO:
            if not frame.flags & P.FLAG_REPLY:
                self._send(conn, self._hello(), P.FLAG_REPLY)
            return None
        stats.unexpected += 1
        return None

    def _hello(self):
        return P.hello(P.ROLE.PLANT, capabilities=P.CAP.HIL, tick_hz=round(1.0 / self.plant.ts))

    # ------------------------------------------------------------------ sessions
    def _session(self, conn: socket.socket) -> None:
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        # a controller that stops reading fills its receive buffer; sendall then times
        # out (→ disconnect, plant safe) instead of hanging the server.  Set in the
        # kernel (SO_SNDTIMEO) rather than with settimeout(), which would add a poll()
        # before every send and recv; reads are select-guarded already.
        t = max(self.timeout, 0.1)
        try:  # struct timeval is two C longs on Linux
            conn.setsockopt(socket.SOL_SOCKET, socket.SO_SNDTIMEO,
                            struct.pack("ll", int(t), int((t - int(t)) * 1e6)))
        except (OSError, AttributeError):
            conn.settimeout(t)  # portable, one poll() more per call
        stats = Stats()
        self.sessions.append(stats)
        self._seq = 0
        self.plant.reset(self.q0)
        self._comment(f"session {len(self.sessions)} start")
        try:
            self._send(conn, self._hello())
            if self.mode == "lockstep":
                self._run_lockstep(conn, stats)
            else:
                self._run_paced(conn, stats)
        except _Disconnected as exc:
            stats.end = "disconnect"
            log.info("session %d: %s", len(self.sessions), exc)
        except Exception as exc:  # never let one controller take the server down
            stats.end = f"error: {type(exc).__name__}: {exc}"
            log.exception("session %d failed", len(self.sessions))
        finally:
            self.plant.safe()
            conn.close()
            self._comment(
                f"session {len(self.sessions)} end={stats.end} tick={self.plant.tick} "
                + " ".join(f"{c}={getattr(stats, c)}" for c in (*COUNTERS, "unexpected", "overruns"))
                + "".join(f" malformed.{k}={v}" for k, v in sorted(stats.malformed_by_reason.items()))
            )
            if self._logf:
                self._logf.flush()

    def _done(self, stats: Stats) -> bool:
        if self._stop.is_set():
            stats.end = "stopped"
            return True
        if self.max_ticks is not None and self.plant.tick >= self.max_ticks:
            stats.end = "ticks"
            return True
        return False

    def _apply(self, act, stats: Stats, rtt_us=None) -> None:
        p = self.plant
        duties = np.array(act.duty, dtype=float) * DUTY_SCALE  # |raw| ≤ 32767: |duty| < 1
        q, qd, counts = p.q, p.qd, p.counts
        tick = p.tick
        p.advance(duties * _VOLT_MASKS[act.enable] * p.v_bus)
        stats.ticks += 1
        self._row(tick, q, qd, counts, duties, p.current, act.enable, stats, rtt_us)

    def _run_lockstep(self, conn, stats: Stats) -> None:
        dec = _Decoder()
        self._send_sense(conn, restarted=True)
        misses = 0
        while not self._done(stats):
            deadline = time.monotonic() + self.timeout
            act = None
            while act is None:
                wait = deadline - time.monotonic()
                if wait <= 0:
                    break
                for frame in self._read(conn, dec, min(wait, 0.05), stats):
                    got = self._handle(conn, frame, stats)
                    if got is None:
                        continue
                    if got.tick != (self.plant.tick & 0xFFFFFFFF):
                        stats.wrong_tick += 1
                        continue
                    if act is None:
                        act = got
                    else:  # a second answer for the same tick: stale by the time it counts
                        stats.wrong_tick += 1
                if self._stop.is_set():
                    stats.end = "stopped"
                    return
            if act is None:
                stats.timeouts += 1
                misses += 1
                self.plant.safe()
                self._comment(f"event tick={self.plant.tick} timeout ({self.timeout} s)")
                if misses >= self.max_timeouts:
                    stats.end = "timeout"
                    return
                self._send_sense(conn, restarted=self.plant.tick == 0)
                continue
            misses = 0
            self._apply(act, stats)
            self._send_sense(conn)

    def _run_paced(self, conn, stats: Stats) -> None:
        dec = _Decoder()
        ts = self.plant.ts
        held = _SAFE
        last_ok = time.monotonic()
        safe_latched = False
        self._send_sense(conn, restarted=True)
        sent_at = time.monotonic()
        deadline = sent_at + ts
        while not self._done(stats):
            pending, rtt_us = None, None
            while True:
                now = time.monotonic()
                if now >= deadline:
                    break
                for frame in self._read(conn, dec, deadline - now, stats):
                    got = self._handle(conn, frame, stats)
                    if got is None:
                        continue
                    if got.tick == (self.plant.tick & 0xFFFFFFFF) and pending is None:
                        pending, rtt_us = got, (time.monotonic() - sent_at) * 1e6
                    elif got.tick < (self.plant.tick & 0xFFFFFFFF):
                        stats.late += 1  # answered a tick that has already been stepped
                    else:
                        stats.wrong_tick += 1
            now = time.monotonic()
            if pending is not None:
                held, last_ok, safe_latched = pending, now, False
            else:
                stats.late += 1
                if now - last_ok > self.timeout and not safe_latched:
                    stats.timeouts += 1
                    safe_latched = True
                    self._comment(f"event tick={self.plant.tick} timeout ({self.timeout} s): drives safe")
                if safe_latched:
                    held = _SAFE
            self._apply(held, stats, rtt_us)
            self._send_sense(conn)
            sent_at = time.monotonic()
            deadline += ts
            if sent_at > deadline:  # we fell more than a tick behind: resync, do not burst
                stats.overruns += 1
                deadline = sent_at + ts


# ---------------------------------------------------------------------------- log reader

def read_log(path: str | Path) -> dict:
    """Load a plant log: {"meta": [comment lines], "columns": [...], column: ndarray}."""
    meta, rows, cols = [], [], None
    for line in Path(path).read_text().splitlines():
        if line.startswith("#"):
            meta.append(line[1:].strip())
        elif cols is None:
            cols = line.split(",")
        elif line:
            rows.append([float(x) if x else np.nan for x in line.split(",")])
    if cols is None:
        raise ValueError(f"{path}: no header line")
    arr = np.array(rows, dtype=float).reshape(-1, len(cols))
    out: dict = {"meta": meta, "columns": cols}
    for i, c in enumerate(cols):
        out[c] = arr[:, i]
    return out


# ---------------------------------------------------------------------------- CLI

def main(argv: list[str] | None = None) -> int:

    ap = argparse.ArgumentParser(prog="python -m beearm.sim.server", description=__doc__.split("\n")[0])
    ap.add_argument("--port", type=int, required=True, help="TCP port on 127.0.0.1 (0: any free port)")
    ap.add_argument("--mode", choices=("lockstep", "paced"), default="lockstep")
    ap.add_argument("--log", type=Path, help="per-tick CSV log (see docs/plant.md)")
    ap.add_argument("--timeout", type=float, default=1.0, help="s without an actuation before the drives go safe")
    ap.add_argument("--max-timeouts", type=int, default=5, help="lockstep: consecutive timeouts before dropping")
    ap.add_argument("--ticks", type=int, help="end each session after this many ticks")
    ap.add_argument("--sessions", type=int, help="exit after this many controller sessions")
    ap.add_argument("--q0", type=float, nargs=N_JOINTS, metavar="RAD", help="initial joint angles")
    ap.add_argument("--ts", type=float, help="tick period in s (default plant.toml's, 1 ms); e.g. 1e-4 for 10 kHz")
    ap.add_argument("--substeps", type=int, help="MuJoCo steps per tick (default plant.toml's)")
    ap.add_argument("--payload-scale", type=float, default=1.0)
    ap.add_argument("--friction-scale", type=float, default=1.0)
    ap.add_argument("--noise-counts", type=float, default=0.0)
    ap.add_argument("--miss-prob", type=float, default=0.0)
    ap.add_argument("--latency-ticks", type=int, default=0)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(name)s: %(message)s")
    try:
        plant = Plant(
            ts=a.ts, substeps=a.substeps,
            payload_scale=a.payload_scale, friction_scale=a.friction_scale,
            encoder=EncoderConfig(a.noise_counts, a.miss_prob, a.latency_ticks, a.seed),
        )
        srv = PlantServer(plant, port=a.port, mode=a.mode, timeout=a.timeout, max_timeouts=a.max_timeouts,
                          max_ticks=a.ticks, q0=a.q0, log_path=a.log)
    except (ValueError, OSError) as exc:
        ap.exit(2, f"error: {exc}\n")
    # the port line is machine-readable for runners that pass --port 0
    print(f"beearm plant server listening on 127.0.0.1:{srv.port} ({a.mode})", flush=True)
    try:
        srv.serve(max_sessions=a.sessions)
    except KeyboardInterrupt:
        pass
    for i, s in enumerate(srv.sessions, 1):
        print(f"session {i}: ticks={s.ticks} end={s.end} "
              + " ".join(f"{c}={getattr(s, c)}" for c in (*COUNTERS, "unexpected", "overruns")))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
