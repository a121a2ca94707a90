"""A small Python controller for the plant server tests and benchmarks: a PD law on the
decoded encoder counts, speaking HIL sense/actuate over TCP (not the firmware: the
firmware runtime is tested against the plant separately)."""

from __future__ import annotations

import socket
import struct
import time

import numpy as np

from beearm.sim.server import _ACT_STRUCT, _Decoder, fast_frame
from beearm.wire import codec as P

SENSE = P.BY_NAME["hil_sense"].type_id
NAK = P.BY_NAME["nak"].type_id
HELLO = P.BY_NAME["hello"].type_id


class PDClient:
    def __init__(self, port: int, counts_per_rad, target, kp=8.0, kd=0.15, ts=1e-3, enable=0x3F):
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=10)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.dec = _Decoder()  # same verdicts as P.Decoder (tested), less CPU per tick
        self.cpr = np.asarray(counts_per_rad, float)
        self.target = np.asarray(target, float)
        self.kp, self.kd, self.ts, self.enable = kp, kd, ts, enable
        self.prev_q = None
        self.naks: list = []
        self.hellos: list = []
        self.seq = 0
        self._queue: list = []

    def close(self):
        self.sock.close()

    def recv_sense(self):
        """Next hil_sense (None when the server closed the connection)."""
        while True:
            while self._queue:
                f = self._queue.pop(0)
                if f.type == SENSE:
                    return P.decode(f)
                if f.type == NAK:
                    self.naks.append(P.decode(f))
                elif f.type == HELLO:
                    self.hellos.append(P.decode(f))
            try:
                data = self.sock.recv(65536)
            except (ConnectionResetError, socket.timeout):
                return None
            if not data:
                return None
            self._queue.extend(self.dec.feed(data))

    def law(self, sense) -> np.ndarray:
        q = np.asarray(sense.counts, float) / self.cpr
        qd = np.zeros_like(q) if self.prev_q is None else (q - self.prev_q) / self.ts
        self.prev_q = q
        return np.clip(self.kp * (self.target - q) - self.kd * qd, -1.0, 1.0)

    def send(self, tick: int, duty: np.ndarray, enable: int | None = None):
        """hil_actuate for ``tick`` with duty fractions in [−1, 1] (Q1.15 on the wire)."""
        raw = np.rint(np.asarray(duty, float) * 32767).astype(int).tolist()
        if not all(-32767 <= r <= 32767 for r in raw):
            raise ValueError(f"duty outside [-1, 1]: {duty!r}")
        body = _ACT_STRUCT.pack(tick & 0xFFFFFFFF, *raw, self.enable if enable is None else enable, 0)
        self.sock.sendall(fast_frame(P.BY_NAME["hil_actuate"].type_id, self.seq, body))
        self.seq = (self.seq + 1) & 0xFFFF

    def send_raw_actuate(self, tick: int, duty_raw, enable: int, reserved: int = 0):
        """An actuation packed by hand (may violate field ranges) in a well-formed frame."""
        body = struct.pack("<I6hBB", tick, *duty_raw, enable, reserved)
        self.sock.sendall(P.encode_frame(P.BY_NAME["hil_actuate"].type_id, self.seq, body))
        self.seq = (self.seq + 1) & 0xFFFF

    def run(self, hook=None, delay=None):
        """Answer every sense with the PD law until the server closes; ``hook(client,
        sense)`` may send extra bytes first (or return False to disconnect); ``delay(tick)``
        seconds to sleep before answering.  Returns the senses seen."""
        seen = []
        while True:
            s = self.recv_sense()
            if s is None:
                return seen
            seen.append(s)
            if hook is not None and hook(self, s) is False:
                self.close()
                return seen
            if delay is not None:
                d = delay(s.tick)
                if d:
                    time.sleep(d)
            try:
                self.send(s.tick, self.law(s))
            except (BrokenPipeError, ConnectionResetError):
                return seen  # the server ended the session while we answered
