"""Fast lockstep plant: sim/cplant/plant_fast.c (MuJoCo's C API) behind the same wire
protocol as :mod:`beearm.sim.server`, for SIL runs at many times real time.

:class:`FastPlant` builds the server on first use (gcc against the ``mujoco`` wheel's
headers and library, and the firmware's protocol code), writes the arm's MJCF
(``beearm.sim.model.build_xml``, with the same payload/friction scales as
:class:`beearm.sim.plant.Plant`), starts it on 127.0.0.1 and reads its binary log
(:data:`LOG_DTYPE`: per tick the sensed state, the applied actuation, the motor current
= delivered torque / K_t in A, and the cumulative counters — the columns of the Python
server's CSV log, bit for bit).

**Holds** (``holds=[k, ...]``, used by ``beearm.rig.hil``): before the first sense of each
listed tick the plant stops and :meth:`FastPlant.next_event` returns ``("hold", k)``;
the caller issues its host commands and answers :meth:`go` (send the sense) or
:meth:`abort` (drives unpowered, session end ``abort``).  The channel is the child's
stdin/stdout; EOF on its stdin (this process gone) is an abort too.

The Python server stays the reference and the full-featured one (paced mode, encoder
noise, CSV logs): ``tests/sim/test_sim_fast.py`` checks that both give bit-identical states
and currents for the same actuations.  Exit status / ``end`` of a session:
0 ``done`` (all ticks), 3 ``timeout``, 4 ``error`` (accept/poll failed), 5 ``disconnect``
(EOF, reset, failed send), 6 ``abort``; 2 is a usage or set-up error (raised at start).
"""

from __future__ import annotations

import os
import select
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from beearm.arm.dh import N_JOINTS
from beearm.native import build as fw_build
from beearm.paths import BUILD, ROOT
from beearm.sim import cbuild
from beearm.sim import model as arm_model
from beearm.sim.params import load

SOURCE = ROOT / "sim" / "cplant" / "plant_fast.c"
EXE = BUILD / "sim" / "plant_fast"
COUNTERS = ("late", "malformed", "invalid", "wrong_tick", "timeouts")  # = beearm.sim.server.COUNTERS
LOG_DTYPE = np.dtype([("tick", "<u4"), ("q", "<f8", N_JOINTS), ("qd", "<f8", N_JOINTS),
                      ("counts", "<i4", N_JOINTS), ("duty_raw", "<i2", N_JOINTS), ("enable", "u1"),
                      ("current", "<f8", N_JOINTS), ("counters", "<u4", len(COUNTERS))])
END_BY_STATUS = {0: "done", 3: "timeout", 4: "error", 5: "disconnect", 6: "abort"}


class FastPlantError(RuntimeError):
    """plant_fast could not start, or ended without its summary line."""


def build() -> Path:
    """Compile plant_fast if it is missing or older than its sources (sim/cbuild.py)."""

    lib = fw_build("host") / "libbeearm.a"
    mj, so = cbuild.mujoco_sdk("plant_fast")
    cflags, ldflags = cbuild.compile_flags(mj, so)
    return cbuild.build_if_stale(EXE, [SOURCE, lib], [
        "gcc", "-O2", "-std=c11", "-Wall", "-Wextra", "-Werror", *cflags, f"-I{ROOT / 'fw' / 'include'}",
        str(SOURCE), str(lib), *ldflags, "-lm"])


def parse_summary(line: str) -> dict:
    """The summary line's ``key=value`` pairs: counters as int, ``end`` as str, ``ctrl``
    (the terminal voltages left after the session, V) as an array of 6."""
    out: dict = {}
    for item in line.split()[1:]:
        k, _, v = item.partition("=")
        out[k] = v if k == "end" else np.array([float.fromhex(x) for x in v.split(",")]) if k == "ctrl" else int(v)
    return out


class FastPlant:
    """One lockstep session of plant_fast; ``port`` is where the controller connects.

    ``holds``: None — no control channel (the session just runs); a list of ticks
    (possibly empty) — the control channel is open and the plant holds at those ticks.
    ``timeout_ms`` / ``max_timeouts``: the lockstep timeout rule of the Python server.
    ``wall_log``: also record the monotonic time of each tick's first sense."""

    def __init__(self, ticks: int, q0=None, payload_scale: float = 1.0, friction_scale: float = 1.0,
                 timeout_ms: int = 5000, max_timeouts: int = 1, workdir: Path | None = None,
                 holds=None, hold_timeout_ms: int = 600_000, wall_log: bool = False, port: int = 0):
        p = load()
        self.params = p
        exe = build()
        self.dir = Path(workdir or tempfile.mkdtemp(prefix="beearm-fast-"))
        self.dir.mkdir(parents=True, exist_ok=True)
        xml = self.dir / "arm.xml"
        xml.write_text(arm_model.build_xml(p, payload_scale=payload_scale, friction_scale=friction_scale))
        q0 = np.zeros(N_JOINTS) if q0 is None else np.asarray(q0, dtype=float)
        if q0.shape != (N_JOINTS,) or not np.all(np.isfinite(q0)):
            raise ValueError(f"q0 must be {N_JOINTS} finite angles (rad), got {q0!r}")
        cpr = [p.counts_per_rad(i) for i in range(N_JOINTS)]
        kt = [p.motor(i).kt for i in range(N_JOINTS)]
        self.log_path = self.dir / "plant.bin"
        self.wall_path = self.dir / "plant.wall" if wall_log else None
        self.stderr_path = self.dir / "plant_fast.err"
        port_file = self.dir / "port"
        port_file.unlink(missing_ok=True)  # a previous session's file would be read as ours
        self.ticks = ticks
        self.control = holds is not None
        hx = lambda v: ",".join(float(x).hex() for x in v)  # noqa: E731 — exact decimal-free transfer
        args = [str(exe), "--xml", str(xml), "--port", str(port), "--port-file", str(port_file),
                "--substeps", str(p.substeps), "--ts-ns", str(round(p.ts * 1e9)), "--vbus", float(p.v_bus).hex(),
                "--cpr", hx(cpr), "--kt", hx(kt), "--q0", hx(q0), "--ticks", str(ticks),
                "--log", str(self.log_path), "--timeout-ms", str(timeout_ms), "--max-timeouts", str(max_timeouts)]
        if self.wall_path is not None:
            args += ["--wall-log", str(self.wall_path)]
        if self.control:
            hs = sorted({int(k) for k in holds})
            args += ["--control", "--hold-timeout-ms", str(hold_timeout_ms)]
            if hs:
                args += ["--hold-ticks", ",".join(map(str, hs))]
        self._err = open(self.stderr_path, "w+")
        self.proc = subprocess.Popen(args, stderr=self._err,
                                     stdin=subprocess.PIPE if self.control else subprocess.DEVNULL,
                                     stdout=subprocess.PIPE if self.control else subprocess.DEVNULL)
        self._out_buf = b""
        self.summary: dict | None = None
        deadline = time.monotonic() + 10
        while not (port_file.exists() and port_file.read_text().strip()):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.kill()
                raise FastPlantError(f"plant_fast did not start: {self.stderr_text()}")
            time.sleep(0.005)
        self.port = int(port_file.read_text())

    # ------------------------------------------------------------------ control channel
    def next_event(self, timeout: float) -> tuple[str, int] | tuple[str, None] | None:
        """``("hold", k)`` when the plant holds before tick k's sense, ``("end", None)``
        when its control channel closed (the session ended), None after ``timeout`` s."""
        deadline = time.monotonic() + timeout
        fd = self.proc.stdout.fileno()
        while b"\n" not in self._out_buf:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            r, _, _ = select.select([fd], [], [], left)
            if not r:
                return None
            chunk = os.read(fd, 4096)
            if not chunk:
                return ("end", None)
            self._out_buf += chunk
        line, _, self._out_buf = self._out_buf.partition(b"\n")
        word, _, k = line.decode().partition(" ")
        if word != "HOLD":
            raise FastPlantError(f"plant_fast control channel: unexpected {line!r}")
        return ("hold", int(k))

    def _say(self, word: str) -> None:
        try:
            self.proc.stdin.write(word.encode() + b"\n")
            self.proc.stdin.flush()
        except (BrokenPipeError, ValueError, OSError):
            pass  # the plant has gone already: wait() tells how it ended

    def go(self) -> None:
        self._say("GO")

    def abort(self) -> None:
        """Unpower the drives and end the session (at a hold, or while no controller is
        connected yet); harmless once the session is over."""
        self._say("ABORT")

    # ------------------------------------------------------------------ end of session
    def stderr_text(self) -> str:
        self._err.flush()
        self._err.seek(0)
        return self._err.read().strip()

    def wait(self, timeout: float | None = None) -> dict:
        """Wait for the session to end; returns its parsed summary plus ``status`` (exit
        code).  Raises FastPlantError for a usage/set-up failure or a missing summary."""
        if self.control and self.proc.stdin and not self.proc.stdin.closed:
            try:
                self.proc.stdin.close()  # EOF: a plant still waiting at a hold aborts
            except OSError:
                pass
        self.proc.wait(timeout=timeout)
        text = self.stderr_text()
        lines = [ln for ln in text.splitlines() if ln.startswith("plant_fast: ticks=")]
        if self.proc.returncode not in END_BY_STATUS or not lines:
            raise FastPlantError(f"plant_fast failed ({self.proc.returncode}): {text}")
        self.summary = {**parse_summary(lines[-1]), "status": self.proc.returncode}
        return self.summary

    def kill(self) -> None:
        """Last resort (the runner itself failing): SIGKILL; MuJoCo's state dies with it."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()

    def close(self) -> None:
        self.kill()
        for f in (self.proc.stdin, self.proc.stdout, self._err):
            if f is not None and not f.closed:
                f.close()

    def log(self) -> np.ndarray:
        return np.fromfile(self.log_path, dtype=LOG_DTYPE)

    def wall_ns(self) -> np.ndarray:
        """CLOCK_MONOTONIC ns at each tick's first sense (``wall_log=True``)."""
        return np.fromfile(self.wall_path, dtype="<u8")
