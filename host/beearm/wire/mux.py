"""Host side of a board in HIL mode: one serial line, two peers (``beearm hil --port DEV``).

A board in HIL mode (``make -C fw VARIANT=none-eabi image-hil``, or fw-host with
``--plant shared --serial DEV``: the same code, fw/runtime/hil_link.c) has ONE UART
for both its host link and the plant's HIL link.  :class:`HilMux` joins that line to
the plant server (as a TCP client of its port) and to the HIL runner, which gets a
pseudo-terminal to open as "the board's serial port" — so ``hil.run(spec,
on_plant_ready=mux)`` and the runner's ``Link.serial`` path work unchanged::

    plant server ──TCP── HilMux ──serial, BAUD── board (or fw-host --plant shared)
                           └──pty── runner (beearm.rig.hil, Link.serial)

**Routing by message type** (the firmware's rule, fw/include/beearm/hil_demux.h):
HIL_SENSE and HIL_ACTUATE are the plant's, every other type the host's.

* plant → board: HIL_SENSE is forwarded.  The types both peers use are the host's on
  the shared line, so what the plant server expects from a controller's plant link is
  answered HERE, on the board's behalf: its HELLO with a HELLO reply (role FIRMWARE,
  capability HIL, the plant's tick rate; sw_version 0 = "a multiplexer answered") and
  its PING with PONG.  Plant NAKs (an actuation it refused) are counted and logged,
  never forwarded; anything else is counted as unexpected.
* board → plant: HIL_ACTUATE.  board → runner: everything else (replies, telemetry,
  fault records) — except telemetry of a tick this session's plant has not sensed yet:
  a board outlives its runs and, unfed after the previous one, keeps ticking on its
  lockstep timeout; those records (counted as ``stale_telemetry``) would be joined to
  the new run's ticks.
* runner → board: every frame except HIL_SENSE/HIL_ACTUATE, which are refused with
  NAK UNKNOWN_TYPE (no host tool can pose as the plant).
* Malformed frames (bytes up to a delimiter that do not decode) from any of the three
  are dropped and counted per source and reason
  (:meth:`MuxSession.stats`); frames are forwarded whole, re-encoded (the encoding is
  canonical, so the bytes are the sender's).  For robustness studies ``line_noise(frame,
  wire) -> bytes`` may rewrite what goes down the line to the board (a model of a noisy
  UART: the tests corrupt one sense with it).

**How a session starts**: the board must answer HELLO, and it is DISARMED and its fault
cleared (a board outlives its runs; a fresh fw-host starts that way too), all before
the plant connection is made; then the plant server's HELLO and sense of tick 0 flow.

**How a session ends** (one session per plant session, i.e. per run):

* the board vanishes (the serial port fails: fw-host killed, USB unplugged, or a board
  that stops reading for ``write_timeout`` s): the plant connection is closed — the
  plant server sees the controller disconnect and unpowers the arm — and the pty is
  closed, so the runner's link fails (HilError); :attr:`MuxSession.error` says why;
* the plant closes (normally: the run's last tick): the plant side ends, the host link
  keeps working (the runner reads TABLE_CRC back after the session); the board, no
  longer fed, ticks on its lockstep timeout and latches FAULT LINK_LOSS;
* the runner closes the pty (end of the run, or the runner died): plant connection and
  serial port are closed.

**Two modes of** ``beearm hil --port DEV`` (docs/experiments.md):

* board mode (default): ``--port DEV [--baud N]`` — this module; the board carries both
  links on DEV at N baud (default :data:`BAUD`, the HIL image's rate);
* split mode: ``--port DEV --plant-port N`` — a controller that connects its OWN plant
  link to the plant server on 127.0.0.1:N (fw-host ``--plant tcp://127.0.0.1:N
  --serial DEV``); DEV is the host link only.

**Line budget.**  Lockstep: the tick is the sense frame, so any baud rate works, only
slower than real time.  Per tick the line carries one sense down and one actuation plus
(every ``telemetry_every`` ticks) one telemetry record up, back to back: the plant
cannot send sense k+1 before actuation k arrived.  :func:`line_budget` computes the
bytes and the resulting tick rate from the protocol catalogue; docs/runtime.md lists
them for 115200 baud and :data:`BAUD`.
"""

from __future__ import annotations

import errno
import logging
import os
import select
import socket
import struct
import threading
import time
import tty
from typing import Callable

import serial

from beearm.wire import codec as P
from beearm.wire.link import Link, LinkError, NakError
from beearm.wire.serialport import open_serial

log = logging.getLogger(__name__)

# HPS UART0: l4_sp_clk / (16 · divisor) with an integer divisor (fw/port/hps/uart.c).
UART_CLK_HZ = 100_000_000
BAUD_DIVISOR = 6
BAUD = round(UART_CLK_HZ / (16 * BAUD_DIVISOR))  # 1 041 667: the FT232R makes it within 0.17 %

_SENSE = P.BY_NAME["hil_sense"].type_id
_ACTUATE = P.BY_NAME["hil_actuate"].type_id
_HELLO = P.BY_NAME["hello"].type_id
_PING = P.BY_NAME["ping"].type_id
_PONG = P.BY_NAME["pong"].type_id
_NAK = P.BY_NAME["nak"].type_id
_TELEMETRY = P.BY_NAME["telemetry"].type_id
PLANT_TYPES = frozenset((_SENSE, _ACTUATE))


class MuxError(RuntimeError):
    """The board's port or the plant server could not be reached."""


def route(type_id: int) -> str:
    """'plant' or 'host': who a message type belongs to on a shared line."""
    return "plant" if type_id in PLANT_TYPES else "host"


def wire_len(body_len: int) -> int:
    """Bytes on the wire of a frame with a body of body_len bytes (COBS + delimiter)."""
    raw = P.HEADER_SIZE + body_len + 2
    return raw + (raw + 253) // 254 + 1  # one COBS code byte per started 254-byte block


def line_budget(baud: int, telemetry_every: int = 1, bits_per_byte: int = 10) -> dict:
    """Bytes per tick each way and the lockstep tick rate the line allows (8N1: 10
    bits a byte), ignoring USB latency and the controller's compute time."""
    sense = wire_len(P.BY_NAME["hil_sense"].max_len)
    act = wire_len(P.BY_NAME["hil_actuate"].max_len)
    tel = wire_len(P.BY_NAME["telemetry"].max_len)
    up = act + tel / telemetry_every
    per_tick_s = (sense + up) * bits_per_byte / baud  # down and up are sequential in lockstep
    return {"sense": sense, "actuate": act, "telemetry": tel, "down_per_tick": sense,
            "up_per_tick": up, "ticks_per_s": 1.0 / per_tick_s, "real_time_factor": 1e-3 / per_tick_s}


def _wire(f: P.Frame) -> bytes:
    return P.cobs_encode(P.raw_frame(f.type, f.seq, f.body, f.flags)) + b"\x00"


class MuxSession:
    """One plant session's multiplexer (see the module docstring)."""

    def __init__(self, port: str, baud: int, plant_port: int, *, connect_timeout: float = 10.0,
                 write_timeout: float = 2.0, reset_timeout: float = 2.0,
                 line_noise: Callable[[P.Frame, bytes], bytes] | None = None):


        self.port, self.baud, self.plant_port = port, baud, plant_port
        self.error: str | None = None   # why the session failed (board gone), if it did
        self.end: str | None = None     # why the session ended
        self.plant_end: str | None = None
        self.counts = {k: 0 for k in ("to_board_bytes", "from_board_bytes", "senses", "actuations",
                                      "host_to_board", "board_to_host", "plant_hello_answered",
                                      "plant_ping_answered", "plant_naks", "plant_unexpected",
                                      "host_refused", "stale_telemetry")}
        self._dec = {"board": P.Decoder(), "plant": P.Decoder(), "host": P.Decoder()}
        self._closing = threading.Event()
        self._ser_lock = threading.Lock()
        self._sock_lock = threading.Lock()
        self._host_lock = threading.Lock()
        self._host_seen = False
        self._noise = line_noise
        self._last_sense: int | None = None  # tick of the latest sense sent to the board
        try:
            self.ser = open_serial(port, baudrate=baud, timeout=0.05, write_timeout=write_timeout)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise MuxError(f"cannot open the board's port {port} at {baud} baud: {exc}") from None
        self._serial_errors = (serial.SerialException, OSError)
        self.board_hello = self._reset_board(reset_timeout)
        deadline = time.monotonic() + connect_timeout
        while True:
            try:
                self.sock = socket.create_connection(("127.0.0.1", plant_port), timeout=1.0)
                break
            except OSError as exc:
                if time.monotonic() > deadline:
                    self.ser.close()
                    raise MuxError(f"cannot connect to the plant server on 127.0.0.1:{plant_port}: {exc}") from None
                time.sleep(0.05)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.sock.settimeout(write_timeout)  # sendall to a plant that stopped reading fails
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.pty_path = os.ttyname(self._slave)
        self._threads = [threading.Thread(target=fn, name=f"hilmux-{name}", daemon=True)
                         for name, fn in (("board", self._board_loop), ("plant", self._plant_loop),
                                          ("host", self._host_loop))]
        for t in self._threads:
            t.start()
        log.info("hilmux: board %s @ %d baud, plant 127.0.0.1:%d, host link %s", port, baud, plant_port,
                 self.pty_path)

    def _reset_board(self, timeout: float):
        """Before the plant is connected: the board must answer, and each run starts
        DISARMED with no fault latched, as a freshly started fw-host does (a board
        outlives its runs: the last one left it ARMED or in LINK_LOSS).  Returns its
        HELLO; a board that does not answer is a MuxError, before any plant session."""

        self.ser.reset_input_buffer()  # whatever the last session left unread
        link = Link(self.ser.write, lambda: self.ser.read(self.ser.in_waiting or 1), lambda: None, timeout)
        try:
            hello = link.hello()
            link.disarm()
            link.clear_fault()
        except (LinkError, NakError, *self._serial_errors) as exc:
            self.ser.close()
            raise MuxError(f"the board on {self.port} did not answer at {self.baud} baud: {exc}") from None
        finally:
            link.close()
        # the board may have been sending (telemetry of its timeout ticks) while we
        # talked: continue with this decoder, so a frame it read half of is not
        # counted as malformed by the next
        self._dec["board"] = link.decoder
        return hello

    # ----------------------------------------------------------------- writers
    def _noisy(self, f: P.Frame) -> bytes:
        wire = _wire(f)
        return wire if self._noise is None else self._noise(f, wire)

    def _to_board(self, data: bytes) -> None:
        with self._ser_lock:
            self.ser.write(data)
        self.counts["to_board_bytes"] += len(data)

    def _to_plant(self, data: bytes) -> None:
        with self._sock_lock:
            if self.plant_end is None:
                self.sock.sendall(data)

    def _to_host(self, data: bytes) -> None:
        with self._host_lock:
            view = memoryview(data)
            while view and not self._closing.is_set():
                try:
                    n = os.write(self._master, view)
                    view = view[n:]
                except BlockingIOError:
                    select.select([], [self._master], [], 0.1)  # the runner reads behind

    # ----------------------------------------------------------------- readers
    def _board_loop(self) -> None:
        dec = self._dec["board"]
        try:
            while not self._closing.is_set():
                data = self.ser.read(self.ser.in_waiting or 1)
                if not data:
                    continue
                self.counts["from_board_bytes"] += len(data)
                for f in dec.feed(data):
                    if f.type == _ACTUATE:
                        self.counts["actuations"] += 1
                        try:
                            self._to_plant(_wire(f))
                        except OSError as exc:
                            self._plant_closed(f"send to the plant failed: {exc}")
                    elif f.type == _TELEMETRY and self._stale(f):
                        self.counts["stale_telemetry"] += 1
                    else:
                        self.counts["board_to_host"] += 1
                        self._to_host(_wire(f))
        except (*self._serial_errors, TypeError, AttributeError) as exc:
            # (pyserial raises TypeError/AttributeError when the port is closed under it)
            if not self._closing.is_set():
                self._fail(f"board vanished: the serial port {self.port} failed ({exc})")

    def _stale(self, f: P.Frame) -> bool:
        """A telemetry record of a tick this session's plant has not sensed yet: the
        board ticking on its lockstep timeout after the previous session.  The runner
        joins records to plant ticks, so it must never see one."""
        return self._last_sense is None or struct.unpack_from("<I", f.body)[0] > self._last_sense

    def _plant_loop(self) -> None:
        dec = self._dec["plant"]
        while not self._closing.is_set() and self.plant_end is None:
            try:
                r, _, _ = select.select([self.sock], [], [], 0.1)
                if not r:
                    continue
                data = self.sock.recv(65536)
            except (OSError, ValueError) as exc:
                self._plant_closed(f"plant connection failed: {exc}")
                return
            if not data:
                self._plant_closed("the plant server closed the connection")
                return
            for f in dec.feed(data):
                try:
                    self._plant_frame(f)
                except self._serial_errors as exc:
                    self._fail(f"board vanished: the serial port {self.port} failed ({exc})")
                    return
                except OSError as exc:
                    self._plant_closed(f"send to the plant failed: {exc}")
                    return

    def _plant_frame(self, f: P.Frame) -> None:
        if f.type == _SENSE:
            self.counts["senses"] += 1
            self._last_sense = struct.unpack_from("<I", f.body)[0]  # before the board can answer
            self._to_board(self._noisy(f))
        elif f.type == _HELLO and not f.flags & P.FLAG_REPLY:
            tick_hz = P.decode(f).tick_hz
            reply = P.hello(P.ROLE.FIRMWARE, sw_version=0, capabilities=P.CAP.HIL, tick_hz=tick_hz)
            self._to_plant(P.encode(reply, f.seq, P.FLAG_REPLY))
            self.counts["plant_hello_answered"] += 1
        elif f.type == _PING:
            ping = P.decode(f)
            self._to_plant(P.encode(P.MESSAGE_CLASSES[_PONG](nonce=ping.nonce, t_send_ns=ping.t_send_ns),
                                    f.seq, P.FLAG_REPLY))
            self.counts["plant_ping_answered"] += 1
        elif f.type == _NAK:
            self.counts["plant_naks"] += 1
            log.warning("hilmux: the plant refused a frame: %s", P.decode(f))
        else:
            self.counts["plant_unexpected"] += 1

    def _host_loop(self) -> None:
        dec = self._dec["host"]
        while not self._closing.is_set():
            try:
                r, _, _ = select.select([self._master], [], [], 0.1)
                if not r:
                    continue
                data = os.read(self._master, 65536)
            except BlockingIOError:
                continue
            except OSError as exc:
                if exc.errno == errno.EIO:  # every slave fd closed: the runner is gone
                    self._finish("the runner closed the host link (pty)")
                else:
                    self._finish(f"host link (pty) failed: {exc}")
                return
            if not data:
                continue
            if not self._host_seen:
                # the runner has the slave open now: drop our copy, so its close is seen
                self._host_seen = True
                os.close(self._slave)
                self._slave = -1
            for f in dec.feed(data):
                if f.type in PLANT_TYPES:
                    self.counts["host_refused"] += 1
                    if not f.flags & P.FLAG_REPLY:
                        nak = P.MESSAGE_CLASSES[_NAK](ref_type=f.type, reason=P.NAK.UNKNOWN_TYPE,
                                                      ref_seq=f.seq, detail=f.type)
                        self._to_host(P.encode(nak, f.seq, P.FLAG_REPLY))
                    continue
                self.counts["host_to_board"] += 1
                try:
                    self._to_board(self._noisy(f))
                except self._serial_errors as exc:
                    self._fail(f"board vanished: the serial port {self.port} failed ({exc})")
                    return

    # ----------------------------------------------------------------- ends
    def _plant_closed(self, why: str) -> None:
        with self._sock_lock:
            if self.plant_end is not None:
                return
            self.plant_end = why
            try:
                self.sock.close()
            except OSError:
                pass
        log.info("hilmux: plant side ended: %s", why)

    def _fail(self, why: str) -> None:
        if self.error is None:
            self.error = why
            log.error("hilmux: %s; plant connection closed (the plant server unpowers the arm)", why)
        self._finish(why)

    def _finish(self, why: str) -> None:
        if self._closing.is_set():
            return
        self.end = why
        self._closing.set()
        self._plant_closed(f"session over: {why}")
        for close in (lambda: os.close(self._master), self.ser.close,
                      lambda: self._slave >= 0 and os.close(self._slave)):
            try:
                close()
            except OSError:
                pass
        self._slave = -1

    def close(self, why: str = "closed by its owner") -> None:
        self._finish(why)
        for t in self._threads:
            if t is not threading.current_thread():
                t.join(timeout=2.0)

    def stats(self) -> dict:
        """Counters of the session: bytes and frames per direction, what was answered
        on the board's behalf, malformed frames per source and reason."""
        return {**self.counts, "malformed": {src: {k: v for k, v in d.dropped.items() if v}
                                             for src, d in self._dec.items()},
                "malformed_total": {src: sum(d.dropped.values()) for src, d in self._dec.items()},
                "error": self.error, "end": self.end, "plant_end": self.plant_end}

    def inject_to_board(self, data: bytes) -> None:
        """Put raw bytes on the line to the board between two whole frames (tests: line
        noise; end it with 0x00 to keep the next frame intact)."""
        self._to_board(data)


def summary(history: list[dict]) -> str:
    """One line per session of :meth:`MuxSession.stats` (what ``beearm hil --port``
    prints after its runs): ticks carried, frames answered for the board, malformed
    frames per source, how it ended."""
    rows = []
    for i, st in enumerate(history, 1):
        bad = ", ".join(f"{src} {n}" for src, n in st["malformed_total"].items())
        rows.append(f"line session {i}: {st['senses']} senses, {st['actuations']} actuations, "
                    f"{st['to_board_bytes']} B to / {st['from_board_bytes']} B from the board; answered for it: "
                    f"{st['plant_hello_answered']} HELLO, {st['plant_ping_answered']} PING; plant NAKs "
                    f"{st['plant_naks']}, host frames refused {st['host_refused']}, stale telemetry "
                    f"{st['stale_telemetry']}; malformed frames: {bad}; "
                    + (f"ERROR: {st['error']}" if st["error"] else f"ended: {st['end']}"))
    return "\n".join(rows)


class HilMux:
    """The ``on_plant_ready`` hook of :func:`beearm.rig.hil.run` for a board on one serial
    line: each call (one per run) closes the previous session, opens a new one against
    the plant server's port and returns the pty the runner opens as the board's port."""

    def __init__(self, port: str, baud: int = BAUD, **session_kw):
        self.port, self.baud, self.session_kw = port, baud, session_kw
        self.session: MuxSession | None = None
        self.history: list[dict] = []

    def __call__(self, plant_port: int) -> str:
        self.close()
        self.session = MuxSession(self.port, self.baud, plant_port, **self.session_kw)
        return self.session.pty_path

    def close(self) -> None:
        if self.session is not None:
            self.session.close()
            self.history.append(self.session.stats())
            self.session = None

    def __enter__(self) -> "HilMux":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def generated_files() -> dict[str, str]:
    """fw/include/beearm/gen/hil_line.h: the HIL image's UART rate (make generate)."""
    b = line_budget(BAUD)
    text = f"""/* GENERATED by `make generate` from host/beearm/wire/mux.py — do not edit.
 * The board's HIL line (fw/port/hps/uart.h, docs/runtime.md): UART0 at
 * l4_sp_clk {UART_CLK_HZ} Hz / (16 · {BAUD_DIVISOR}) = {BAUD} baud; host/beearm/wire/mux.py opens the
 * PC's end at the same rate.  Lockstep at telemetry every tick: {b['down_per_tick']} bytes down,
 * {b['up_per_tick']:.0f} up per tick → at most {b['ticks_per_s']:.0f} ticks/s on the wire. */
#ifndef BEEARM_GEN_HIL_LINE_H
#define BEEARM_GEN_HIL_LINE_H

#define BK_HIL_BAUD {BAUD}u
#define BK_HIL_BAUD_DIVISOR {BAUD_DIVISOR}u

#endif
"""
    return {"fw/include/beearm/gen/hil_line.h": text}
