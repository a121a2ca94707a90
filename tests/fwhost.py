"""Test fixtures for the firmware host build: a small lockstep test plant and a
fw-host process wrapper (used by test_fw_host.py).

The plant here is deliberately not MuJoCo: a per-joint double integrator
q̈ = GAIN·duty − DAMP·q̇ (rad/s² per full duty), fast and exactly predictable, so the
tests check the firmware's behaviour, not the arm model's.  It speaks the HIL part of
the wire protocol as the real plant server does (HELLO, then hil_sense per tick,
stepping only when the matching hil_actuate arrives), and can be told to go silent or
to inject garbage.
"""

from __future__ import annotations

import socket
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from beearm.sim.armconfig import derive
from beearm.wire import codec as P

ROOT = Path(__file__).resolve().parents[1]
TS = 1e-3
GAIN = 40.0
DAMP = 2.0


@pytest.fixture(scope="module")
def fw_host_built():
    """Build fw-host once per module (before any plant starts waiting for it)."""
    from beearm.native import build

    build("host", "fw-host")


class LockstepTestPlant:
    """Lockstep double-integrator plant on 127.0.0.1 (one controller session)."""

    def __init__(self, q0=(0.0,) * 6):
        self.cfg = derive()
        self.cpr = np.array(self.cfg["counts_per_rev"]) / (2 * np.pi)
        self.q = np.array(q0, dtype=float)
        self.qd = np.zeros(6)
        self.tick = 0
        self.duties = np.zeros(6)
        self.enable = 0
        self.history: list[tuple[int, np.ndarray, np.ndarray, int]] = []
        self.silent = threading.Event()  # set: stop answering (link loss)
        self.stop = threading.Event()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(1)
        self.port = self.sock.getsockname()[1]
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _sense(self, conn):
        counts = np.floor(self.q * self.cpr).astype(np.int64)
        body = P.pack("hil_sense", tick=self.tick, sim_time_ns=int(round(self.tick * TS * 1e9)),
                      counts=tuple(int(c) for c in counts), qerr_mask=0, flags=0)
        conn.sendall(P.encode_frame(P.BY_NAME["hil_sense"].type_id, self.tick & 0xFFFF, body))

    def _serve(self):
        self.sock.settimeout(120)  # the controller may still be building
        try:
            conn, _ = self.sock.accept()
        except OSError:
            return
        conn.settimeout(0.05)
        dec = P.Decoder()
        conn.sendall(P.encode(P.hello(P.ROLE.PLANT, tick_hz=1000), 0))
        self._sense(conn)
        while not self.stop.is_set():
            try:
                data = conn.recv(65536)
            except socket.timeout:
                continue
            except OSError:
                break
            if not data:
                break
            for f in dec.feed(data):
                if f.type != P.BY_NAME["hil_actuate"].type_id or self.silent.is_set():
                    continue
                m = P.decode(f)
                if m.tick != self.tick:
                    continue
                self.duties = np.array(m.duty) / 32768.0
                self.enable = m.enable
                u = np.where([(m.enable >> j) & 1 for j in range(6)], self.duties, 0.0)
                self.history.append((self.tick, self.q.copy(), u.copy(), m.enable))
                self.qd += TS * (GAIN * u - DAMP * self.qd)
                self.q += TS * self.qd
                self.tick += 1
                self._sense(conn)
        conn.close()

    def close(self):
        self.stop.set()
        self.sock.close()
        self.thread.join(timeout=2)


class FwHost:
    """build/fw-host as a subprocess with its host link on an ephemeral port."""

    def __init__(self, plant_port: int, tmp: Path, *extra: str):
        from beearm.native import build

        exe = build("host", "fw-host") / "fw-host"
        self.port_file = tmp / "fw.port"
        self.pty_file = tmp / "fw.pty"
        for f in (self.port_file, self.pty_file):
            if f.exists():
                f.unlink()
        self.log = open(tmp / "fw-host.log", "w+")
        self.proc = subprocess.Popen(
            [str(exe), "--plant", f"tcp://127.0.0.1:{plant_port}", "--listen", "0",
             "--port-file", str(self.port_file), "--pty-file", str(self.pty_file), *extra],
            stdout=self.log, stderr=subprocess.STDOUT,
        )
        deadline = time.monotonic() + 10
        while not (self.port_file.exists() and self.port_file.read_text().strip()):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"fw-host did not start: {self.output()}")
            time.sleep(0.02)
        self.port = int(self.port_file.read_text())

    def output(self) -> str:
        self.log.flush()
        self.log.seek(0)
        return self.log.read()

    def stop(self, sig=2) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode
