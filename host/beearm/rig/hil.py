"""SIL/HIL runner: the MuJoCo plant server, a controller, a command schedule, one log.

One run = one plant session (lockstep, docs/plant.md) against one controller, on one of
two plant backends with the same model, arithmetic and wire protocol (``plant=`` of
:func:`run`, else ``$BEEARM_PLANT``, else "fast"):

* **fast** (default): ``sim/cplant/plant_fast.c`` (MuJoCo's C API) in a child process
  (:mod:`beearm.sim.fast`); the command schedule runs at its *holds*: before the first
  sense of tick 0 and of every command tick the plant writes ``HOLD k`` on its control
  pipe and waits; the runner greets the host link (tick 0) or issues the commands, then
  answers ``GO`` — or ``ABORT`` when a command fails or the controller is gone (drives
  unpowered, session end "abort").  Its binary log is mapped onto the Python server's
  columns, so the merged log is the same (tested field for field).
* **python**: the reference :class:`beearm.sim.server.PlantServer` in this process (its
  ``on_tick(k)`` hook plays the role of the hold); ~1.3× real time.  Paced mode and the
  encoder noise/robustness knobs live there only (not used by this runner).

Controllers:

* **SIL** (default): the runner starts ``build/fw-host`` (the firmware on Linux) with its
  plant link on the plant server and its host link on TCP (or on a pty with
  ``host_link="pty"``, which exercises the pyserial path a board uses);
* **a board in HIL mode** (``beearm hil --port /dev/ttyUSB0``): host link and plant share
  the board's one UART; :class:`beearm.wire.mux.HilMux`, passed as ``on_plant_ready``,
  joins the line to the plant's TCP port and gives the runner the host link as a pty;
* **split/external** (``serial_port=...``, ``beearm hil --port DEV --plant-port N``): the
  runner does not start a controller; it serves the plant on ``plant_port`` and talks to
  the controller's host link over serial.  The controller must connect its plant link to
  the plant server itself (fw-host: ``--plant tcp://127.0.0.1:PORT --serial /dev/...``).

**Determinism.**  Host commands (arm, set-points, circles, table downloads) are issued at
fixed *plant ticks*: the plant holds before it sends the sense of tick k, the runner
waits for each command's ACK, and only then is the sense sent.  The controller,
which in lockstep blocks on that sense, therefore sees the command at the same tick on
every run, and with the same inputs the plant log is byte-identical (tested).  fw-host
is started with ``--lockstep-timeout-ms`` = :data:`LOCKSTEP_TIMEOUT_MS`: a command hook
(the slowest is a circle's IK dry-run, tens of ms) must finish within it, or fw-host
would run a tick without a snapshot; it is also how long fw-host takes to stop once the
plant has closed.

**The merged log** (``.npz``, one row per plant tick, :data:`LOG_FIELDS`): plant state
and actuation from the plant log joined tick for tick with the firmware's TELEMETRY
(``TELEMETRY_EVERY = 1``; the record's ``tick`` is the plant tick of its snapshot).
Angles rad, duties fractions of full (±1), gains duty/rad (Kp), duty/(rad·s^λ) (Ki),
duty·s^μ/rad (Kd), times s, exec times ns (wall clock of the controller: NOT
deterministic), currents A.  Ticks without a telemetry record carry NaN and are
counted in ``meta["telemetry_missing"]``.

**Safety.**  A controller that exits or drops its links mid-run ends the plant session
(disconnect; during a hold the failed command makes the runner abort the plant); the
plant is unpowered (0 V on every motor: the Python plant's voltages, or plant_fast's
read-back in its summary line, attached as ``HilError.plant``) and :class:`HilError`
says which tick it happened at and what the controller printed.
"""

from __future__ import annotations

import json
import os
import struct
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from beearm import tables
from beearm.arm.dh import N_JOINTS
from beearm.native import build
from beearm.paths import BUILD
from beearm.rig import cosim
from beearm.sim.fast import FastPlant, FastPlantError
from beearm.sim.plant import Plant
from beearm.sim.server import COUNTERS, PlantServer, read_log
from beearm.wire import codec as P
from beearm.wire.link import Q16, Link, LinkError, NakError

TELEMETRY_EVERY = 1
LOCKSTEP_TIMEOUT_MS = 1000  # fw-host: a sense later than this runs a stale tick (also its stop latency)
KIND_ARG = {"pid": "pid", "fuzzy_pid": "fuzzy-pid", "fopid": "fopid"}  # table kind → fw-host --kind
CONTROLLERS = ("pid", "fuzzy_pid", "fopid")
LABEL = {"pid": "PID", "fuzzy_pid": "fuzzy-PID", "fopid": "ABC-fuzzy FOPID"}

# Fields of the merged log: name → (shape per tick, unit, meaning).
LOG_FIELDS = {
    "tick": ((), "-", "plant tick k (time = k·Ts)"),
    "time_s": ((), "s", "simulated time k·Ts"),
    "q": ((6,), "rad", "true joint angles at tick k (plant)"),
    "qd": ((6,), "rad/s", "true joint velocities at tick k (plant)"),
    "counts": ((6,), "counts", "encoder registers sensed at tick k"),
    "duty_applied": ((6,), "1", "duties the plant applied over [k, k+1) (after Q1.15)"),
    "enable": ((), "bitmask", "drive enables applied over [k, k+1)"),
    "current": ((6,), "A", "motor currents at the end of the step"),
    "plant_counters": ((5,), "-", "late, malformed, invalid, wrong_tick, timeouts (cumulative)"),
    "q_target": ((6,), "rad", "firmware set-point at tick k (trajectory output)"),
    "q_measured": ((6,), "rad", "firmware's decoded encoder angles at tick k"),
    "duty": ((6,), "1", "firmware's commanded duties at tick k"),
    "kp": ((6,), "duty/rad", "scheduled proportional gain"),
    "ki": ((6,), "duty/(rad s^lambda)", "scheduled integral gain"),
    "kd": ((6,), "duty s^mu/rad", "scheduled derivative gain"),
    "state": ((), "STATE_*", "supervisor state (0 DISARMED, 1 ARMED, 2 FAULT)"),
    "fault": ((), "FAULT_*", "latched fault code"),
    "exec_mean_ns": ((), "ns", "controller tick execution time, running mean (wall clock)"),
    "exec_max_ns": ((), "ns", "controller tick execution time, running max (wall clock)"),
    "deadline_misses": ((), "-", "controller deadline misses (cumulative)"),
}
WALL_CLOCK_FIELDS = ("exec_mean_ns", "exec_max_ns", "deadline_misses")


_TEL = P.BY_NAME["telemetry"]
_TEL_SIZE = struct.calcsize(_TEL.struct_format)
_NP_CODE = {"I": "<u4", "i": "<i4", "H": "<u2", "h": "<i2", "B": "u1", "b": "i1"}


def _telemetry_dtype() -> np.dtype:
    codes = [c for c in _TEL.struct_format.lstrip("<") if c.isalpha()]
    fields = []
    for f, c in zip(_TEL.fields, codes):
        fields.append((f.name, _NP_CODE[c]) if f.count == 1 else (f.name, _NP_CODE[c], (f.count,)))
    dt = np.dtype(fields)
    assert dt.itemsize == _TEL_SIZE
    return dt


TELEMETRY_DTYPE = _telemetry_dtype()


class _TelemetrySkimmer(P.Decoder):
    """Stream decoder for the runner's host link that sets TELEMETRY frames aside still
    COBS-encoded (a frame's type is its second wire byte when the first COBS code is
    ≥ 2) and fully decodes everything else (replies, FAULT records) on arrival.  At
    many times real time the byte-wise decoder (~20 µs per record) would keep a third
    of a core busy next to the plant and the controller; the set-aside records are
    decoded and CRC-checked after the run (:meth:`records`).

    Coalescing (TCP links only): after a chunk that brought telemetry only, the reader
    thread (the only caller of :meth:`feed`) sleeps ``COALESCE_S``, so that its next
    ``recv`` takes tens of records at once instead of waking once per tick.  On this
    2-core machine with other jobs running, that left the CPU to the plant and the
    controller: median 13.6–13.8× real time against 11.6× without (fast plant, demo
    circle, 6 runs each, load ≈ 2.7).  A reply is never held back by more than that one
    sleep (≤ 5 ms per command hold); a TCP socket buffers far more than 5 ms of records,
    a serial line or pty does not (:meth:`RecordingLink.serial` turns it off)."""

    COALESCE_S = 0.005

    def __init__(self):
        super().__init__()
        self._tail = b""
        self.telemetry_wire: list[bytes] = []

    def feed(self, data) -> list[P.Frame]:
        n_tel = len(self.telemetry_wire)
        pieces = (self._tail + bytes(data)).split(b"\x00")
        self._tail = pieces.pop()  # bytes after the last delimiter: an unfinished frame
        if len(self._tail) > P.spec.MAX_WIRE:
            self._tail = b""
            self.dropped["oversize"] += 1
        out = []
        for piece in pieces:
            if not piece:
                continue  # idle fill
            if len(piece) >= 2 and piece[0] >= 2 and piece[1] == _TEL.type_id:
                self.telemetry_wire.append(piece)
                continue
            if len(piece) > P.spec.MAX_WIRE:
                self.dropped["oversize"] += 1
                continue
            try:
                raw = P.cobs_decode(piece)
            except ValueError:
                self.dropped["bad_cobs"] += 1
                continue
            verdict, frame = P.parse_raw(raw)
            if verdict == "ok":
                self.frames += 1
                out.append(frame)
            else:
                self.dropped[verdict] += 1
        if not out and self.COALESCE_S and len(self.telemetry_wire) > n_tel:
            time.sleep(self.COALESCE_S)
        return out

    def records(self) -> list[bytes]:
        """Bodies of the set-aside TELEMETRY frames that decode and pass their CRC."""
        out = []
        for piece in self.telemetry_wire:
            try:
                verdict, frame = P.parse_raw(P.cobs_decode(piece))
            except ValueError:
                continue
            if verdict == "ok" and frame.type == _TEL.type_id and len(frame.body) == _TEL_SIZE:
                out.append(frame.body)
        return out


class RecordingLink(Link):
    """Link that keeps TELEMETRY records aside, undecoded, and decodes them in bulk after
    the run (:class:`_TelemetrySkimmer`): decoding one record per tick in the reader
    thread competes with the plant and the controller for the CPU (and, with the Python
    plant server in-process, for the interpreter: about 1 ms per tick)."""

    @classmethod
    def serial(cls, *a, **kw) -> "RecordingLink":
        link = super().serial(*a, **kw)
        # a serial line / pty buffers a few kB (≈ 25 records, under 2 ms at 15 kHz): a
        # pausing reader would make fw-host drop records (measured: 1200 of 3000 on a pty)
        link._skimmer.COALESCE_S = 0.0
        return link

    @property
    def decoder(self) -> _TelemetrySkimmer:
        return self._skimmer

    @decoder.setter
    def decoder(self, _value) -> None:
        # Link.__init__ installs the byte-wise decoder before its reader starts; this
        # link reads through the skimmer instead, created here at that same point.
        self._skimmer = _TelemetrySkimmer()

    def last_tick(self) -> int:
        for piece in reversed(self._skimmer.telemetry_wire):
            try:
                raw = P.cobs_decode(piece)
            except ValueError:
                continue
            if len(raw) >= 8:
                return struct.unpack_from("<I", raw, 4)[0]
        return -1

    def telemetry_array(self) -> np.ndarray:
        return np.frombuffer(b"".join(self._skimmer.records()), dtype=TELEMETRY_DTYPE)


class HilError(RuntimeError):
    """The run could not complete (controller died, link lost, command refused...)."""


@dataclass
class Command:
    """A host command issued at plant tick ``tick`` (before that tick's sense)."""

    tick: int
    name: str  # a beearm.wire.link.Link method, or "table" (download, verified later)
    args: tuple = ()
    kwargs: dict = field(default_factory=dict)


@dataclass
class RunSpec:
    name: str
    kind: str  # pid | fuzzy_pid | fopid
    q0: tuple
    ticks: int
    commands: list[Command]
    payload_scale: float = 1.0
    friction_scale: float = 1.0
    table_image: bytes | None = None  # None: the firmware's compiled-in default of `kind`
    meta: dict = field(default_factory=dict)


@dataclass
class RunResult:
    spec: RunSpec
    log: dict  # field → ndarray (LOG_FIELDS)
    meta: dict
    plant_log_path: Path  # the plant's own log: CSV (python backend) or binary (fast, sim/fast.py LOG_DTYPE)
    npz_path: Path | None = None
    tick_wall_s: np.ndarray | None = None  # wall time (s, monotonic) at each tick's first sense (not saved)


# ----------------------------------------------------------------------------- plant

def _plant_server_class():

    class SchedulingPlantServer(PlantServer):
        """PlantServer that runs ``on_tick(k)`` once before the first sense of tick k."""

        on_tick: Callable[[int], None] | None = None
        _last_hooked = -1
        tick_wall: list[float]  # perf_counter at each first sense of a tick (round-trip figures)

        def _send_sense(self, conn, restarted: bool = False) -> None:
            k = self.plant.tick
            if k != self._last_hooked:
                self._last_hooked = k
                if self.on_tick is not None:
                    self.on_tick(k)
                self.tick_wall.append(time.perf_counter())
            super()._send_sense(conn, restarted)

    return SchedulingPlantServer


# ----------------------------------------------------------------------------- controller

class FwHostProcess:
    """build/fw-host as a child process: plant link to ``plant_port``, host link on TCP
    (ephemeral port) or on a pty (``host_link="pty"``)."""

    def __init__(self, exe: Path, plant_port: int, kind: str, workdir: Path, host_link: str = "tcp",
                 env: dict | None = None, extra_args: list[str] | None = None):
        self.workdir = workdir
        self.port_file = workdir / "fw.port"
        self.pty_file = workdir / "fw.pty"
        self.out_path = workdir / "fw-host.log"
        for f in (self.port_file, self.pty_file):  # a previous run's files would be read as ours
            f.unlink(missing_ok=True)
        self._out = open(self.out_path, "w+")
        args = [str(exe), "--plant", f"tcp://127.0.0.1:{plant_port}", "--kind", KIND_ARG[kind],
                "--telemetry-every", str(TELEMETRY_EVERY), "--lockstep-timeout-ms", str(LOCKSTEP_TIMEOUT_MS)]
        args += list(extra_args or [])
        if host_link == "pty":
            args += ["--serial", "pty", "--pty-file", str(self.pty_file)]
        else:
            args += ["--listen", "0", "--port-file", str(self.port_file)]
        self.host_link = host_link
        self.proc = subprocess.Popen(args, stdout=self._out, stderr=subprocess.STDOUT,
                                     env={**os.environ, **env} if env else None)

    def wait_link(self, timeout: float = 10.0) -> str | int:
        f = self.pty_file if self.host_link == "pty" else self.port_file
        deadline = time.monotonic() + timeout
        while not (f.exists() and f.read_text().strip()):
            if self.proc.poll() is not None:
                raise HilError(f"controller exited at start-up (rc {self.proc.returncode}): {self.output()}")
            if time.monotonic() > deadline:
                raise HilError(f"controller did not open its host link within {timeout} s: {self.output()}")
            time.sleep(0.01)
        text = f.read_text().strip()
        return text if self.host_link == "pty" else int(text)

    def output(self) -> str:
        self._out.flush()
        self._out.seek(0)
        return self._out.read()[-2000:]

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, block: bool = True) -> int | None:
        """SIGTERM (drives off, final actuation, exit 0); SIGKILL if still there after 10 s.
        ``block=False`` reaps it in a background thread: once its plant session is over
        nothing needs to wait for its exit (shutdown, final telemetry flush)."""
        if self.proc.poll() is None:
            self.proc.terminate()
            if not block:
                threading.Thread(target=self._reap, daemon=True).start()
                return None
        self._reap()
        return self.proc.returncode

    def _reap(self) -> None:
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self._out.close()


COSIM = "cosim"  # controller= value: fw-cosim, the firmware against the Verilated core (docs/cosim.md)
# The Verilated core counts its first tick as 1 (TICK_COUNT since enable), the plant as 0:
# a co-simulated telemetry record of plant tick k carries k + 1.
COSIM_TICK_OFFSET = 1


def fw_host_exe(path: str | Path | None = None) -> Path:
    """The SIL controller: an explicit path, else build/fw-host (built on demand);
    ``"cosim"``: build/cosim/fw-cosim (beearm.rig.cosim, built on demand)."""
    if path == COSIM:
        return cosim.build()
    if path is not None:
        p = Path(path)
        if not (p.is_file() and os.access(p, os.X_OK)):
            raise HilError(f"controller {p} is not an executable file")
        return p

    return build("host", "fw-host") / "fw-host"


# ----------------------------------------------------------------------------- run

def _issue(link: Link, cmd: Command) -> None:
    if cmd.name == "table":
        # begin/chunks/commit only: the swap happens at the next tick boundary, which the
        # plant (blocked in this hook) has not run yet; the CRC is checked after the run.
        (image,) = cmd.args
        crc = P.crc32(image)
        link.request(P.TableBegin(total_len=len(image), crc32=crc, schema_version=tables.VERSION))
        for off in range(0, len(image), P.spec.MAX_CHUNK):
            link.request(P.TableChunk(offset=off, data=image[off:off + P.spec.MAX_CHUNK]))
        link.request(P.TableCommit(total_len=len(image), crc32=crc))
        return
    getattr(link, cmd.name)(*cmd.args, **cmd.kwargs)


PLANT_BACKENDS = ("fast", "python")
PLANT_ENV = "BEEARM_PLANT"  # user switch: BEEARM_PLANT=python|fast (default fast)
PLANT_TIMEOUT_S = 2.0  # lockstep: no actuation within this → drives safe, sense re-sent ...
PLANT_MAX_TIMEOUTS = 3  # ... and after this many in a row the controller is dropped


def plant_backend(plant: str | None = None) -> str:
    """The plant backend a run uses: ``plant`` if given, else $BEEARM_PLANT, else "fast"."""
    b = plant or os.environ.get(PLANT_ENV) or "fast"
    if b not in PLANT_BACKENDS:
        raise HilError(f"plant backend {b!r} unknown (one of {', '.join(PLANT_BACKENDS)}; "
                       f"from {'the plant= argument' if plant else '$' + PLANT_ENV})")
    return b


@dataclass
class PlantEnd:
    """How a plant_fast session ended, read back from its summary line (not assumed)."""

    tick: int  # ticks completed
    end: str  # done | timeout | disconnect | abort | error
    voltages: np.ndarray  # terminal voltages (V) left in MuJoCo's ctrl after the session
    summary: dict


def _plant_end(summary: dict) -> PlantEnd:
    return PlantEnd(summary["ticks"], summary["end"], summary["ctrl"], summary)


def run(spec: RunSpec, *, controller: str | Path | None = None, serial_port: str | None = None,
        plant_port: int = 0, host_link: str = "tcp", workdir: Path | None = None,
        out: Path | None = None, wall_timeout: float = 600.0,
        on_plant_ready: Callable[[int], str | None] | None = None, plant: str | None = None,
        cosim_env: dict | None = None, fw_args: list[str] | None = None) -> RunResult:
    """Run one experiment in lockstep; returns the merged log (and writes ``out`` .npz).

    ``plant``: "fast" (sim/cplant/plant_fast.c, the default) or "python" (the reference
    PlantServer in this process); default from $BEEARM_PLANT, else "fast".  Both give the
    same merged log (tested field for field).

    External controller (``serial_port`` given, or returned by ``on_plant_ready``): no
    process is started; ``on_plant_ready(plant_port)`` runs once the plant server listens
    (e.g. to start a bridge or a controller that connects to it) and may return the serial
    device of the controller's host link.

    ``controller="cosim"``: the firmware co-simulated against the Verilated core
    (beearm.rig.cosim); ``cosim_env`` its BEEARM_COSIM_* settings (beearm.rig.cosim.env: faults,
    trace, bridge), default plain.  The log is the same; ``meta["controller"]`` names
    the backend and ``meta["cosim"]`` holds the co-simulation's own counters.
    ``fw_args``: extra arguments for fw-host/fw-cosim (e.g. ``["--home", "q1,...,q6"]``)."""

    backend = plant_backend(plant)
    if spec.kind not in CONTROLLERS:
        raise HilError(f"unknown controller kind {spec.kind!r} (one of {', '.join(CONTROLLERS)})")
    if spec.ticks < 1:
        raise HilError("ticks must be ≥ 1")
    cmds = sorted(spec.commands, key=lambda c: c.tick)
    if cmds and cmds[0].tick < 1:
        raise HilError("commands start at tick 1 (tick 0 waits for the host link)")
    if cmds and cmds[-1].tick >= spec.ticks:
        raise HilError(f"command {cmds[-1].name} at tick {cmds[-1].tick} would never run: the run has "
                       f"ticks 0..{spec.ticks - 1}")
    if spec.table_image is not None:
        cmds = [Command(1, "table", (spec.table_image,))] + cmds
    # TABLE_CRC reports the active image's own CRC-32 field (its last four bytes), which
    # identifies the table; kind and length are checked as well.
    expected_image = spec.table_image or tables.default_image(spec.kind)
    expected = {"crc": int.from_bytes(expected_image[-4:], "little"), "kind": tables.KINDS[spec.kind],
                "len": len(expected_image)}
    by_tick: dict[int, list[Command]] = {}
    for c in cmds:
        by_tick.setdefault(c.tick, []).append(c)

    own_dir = workdir is None
    workdir = Path(tempfile.mkdtemp(prefix="beearm-hil-")) if own_dir else Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    ctx = _Controller(spec, controller, serial_port, host_link, workdir, on_plant_ready, cosim_env, fw_args)
    runner = _run_fast if backend == "fast" else _run_python
    r = runner(spec, by_tick, ctx, plant_port, wall_timeout)
    log = merge(r["plant_log"], r["telemetry"], spec.ticks)
    active = r["table_active"]
    meta = {
        "name": spec.name, "kind": spec.kind, "label": LABEL[spec.kind], "q0": list(map(float, spec.q0)),
        "ticks": spec.ticks, "ts_s": r["ts_s"], "v_bus": r["v_bus"], "payload_scale": spec.payload_scale,
        "friction_scale": spec.friction_scale,
        "table": "downloaded" if spec.table_image is not None else "compiled-in default",
        "table_active": active, "table_expected": expected,
        "table_image_crc": int.from_bytes(expected_image[-4:], "little"),  # the image's own CRC field
        "table_ok": active == expected,
        "telemetry_missing": int(np.isnan(log["state"]).sum()),
        "session_wall_s": r["session_wall_s"],
        "plant_backend": backend,
        "controller": ctx.backend(),
        **({"cosim": ctx.cosim_stats()} if ctx.is_cosim else {}),
        "commands": [{"tick": c.tick, "name": c.name,
                      "args": [a if not isinstance(a, bytes) else f"<{len(a)} bytes>" for a in c.args],
                      "kwargs": c.kwargs} for c in cmds],
        "faults": sorted({int(f) for f in log["fault"][np.isfinite(log["fault"])] if f}),
        **spec.meta,
    }
    res = RunResult(spec, log, meta, r["plant_log_path"], tick_wall_s=r["tick_wall_s"])
    if out is not None:
        save(res, out)
    return res


class _Controller:
    """The controller side of one run: fw-host started here (SIL) or an external one
    (``serial_port`` / ``on_plant_ready``), and the host link to it."""

    def __init__(self, spec, controller, serial_port, host_link, workdir, on_plant_ready, cosim_env=None,
                 fw_args=None):
        self.spec, self.controller, self.serial_port = spec, controller, serial_port
        self.host_link, self.workdir, self.on_plant_ready = host_link, workdir, on_plant_ready
        self.fw: FwHostProcess | None = None
        self.link: RecordingLink | None = None
        self.is_cosim = controller == COSIM and serial_port is None and on_plant_ready is None
        self.cosim_env = cosim_env
        self.fw_args = fw_args
        self.tick_offset = COSIM_TICK_OFFSET if self.is_cosim else 0

    def backend(self) -> str:
        """What ran the firmware: sil (fw-host), cosim (fw-cosim), a given executable, or external."""
        if self.serial_port is not None or self.on_plant_ready is not None:
            return "external"
        return COSIM if self.is_cosim else "sil" if self.controller is None else str(self.controller)

    def cosim_stats(self) -> dict:
        """fw-cosim's summary (written at its exit, which a complete run does not wait for)."""
        if self.fw is not None:
            try:
                self.fw.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                pass
        f = self.workdir / "cosim.json"
        return json.loads(f.read_text()) if f.exists() else {}

    def start(self, plant_port: int) -> None:
        """Start (or have started) the controller against ``plant_port``; open its host link."""
        serial_port = self.serial_port
        if self.on_plant_ready is not None:
            serial_port = self.on_plant_ready(plant_port) or serial_port
            if serial_port is None:
                raise HilError("external controller: no serial port for its host link")
        if serial_port is None:
            env = None
            if self.is_cosim:
                env = dict(self.cosim_env if self.cosim_env is not None else cosim.env())
                env["BEEARM_COSIM_STATS"] = str(self.workdir / "cosim.json")
                (self.workdir / "cosim.json").unlink(missing_ok=True)
            self.fw = FwHostProcess(fw_host_exe(self.controller), plant_port, self.spec.kind, self.workdir,
                                    self.host_link, env=env, extra_args=self.fw_args)
            where = self.fw.wait_link()
            try:
                self.link = (RecordingLink.serial(where) if self.host_link == "pty"
                             else RecordingLink.tcp("127.0.0.1", where, timeout=10.0))
            except (LinkError, OSError) as exc:
                raise HilError(f"cannot open the controller's host link: {exc}") from None
        else:
            try:
                self.link = RecordingLink.serial(serial_port, timeout=10.0)
            except Exception as exc:  # pyserial's SerialException, OSError
                raise HilError(f"cannot open {serial_port}: {exc}") from None

    def greet(self) -> None:
        """HELLO and TELEMETRY_EVERY on the host link (HilError if the controller fails)."""
        try:
            self.link.hello()
            self.link.set_param("TELEMETRY_EVERY", TELEMETRY_EVERY)
        except (NakError, LinkError) as exc:
            raise HilError(f"controller host link: {exc}") from None

    def alive(self) -> bool:
        return self.fw is None or self.fw.alive()

    def rc(self, wait: float = 0.0) -> int | None:
        """The controller's exit status, None while it runs; ``wait``: the plant often sees
        the link drop before the process is reaped, so give it that long."""
        if self.fw is None:
            return None
        try:
            return self.fw.proc.wait(timeout=wait) if wait else self.fw.proc.poll()
        except subprocess.TimeoutExpired:
            return None

    def output(self) -> str:
        return f"\ncontroller output:\n{self.fw.output()}" if self.fw is not None else ""

    def finish(self, last_tick: int) -> tuple[np.ndarray, dict | None]:
        """After a complete session: the telemetry records and the active table's identity."""
        tel = _collect_telemetry(self.link, last_tick + self.tick_offset)
        if self.tick_offset:
            tel = tel.copy()
            tel["tick"] -= self.tick_offset
        try:
            active = {"crc": self.link.get_param("TABLE_CRC") & 0xFFFFFFFF,
                      "kind": self.link.get_param("TABLE_KIND"), "len": self.link.get_param("TABLE_LEN")}
        except (LinkError, NakError):
            active = None
        return tel, active

    def close(self, block: bool = True) -> None:
        if self.link is not None:
            self.link.close()
        if self.fw is not None:
            self.fw.stop(block=block)


def _issue_all(ctx: _Controller, k: int, cmds: list[Command]) -> None:
    for c in cmds:
        try:
            _issue(ctx.link, c)
        except (NakError, LinkError) as exc:
            raise HilError(f"tick {k}: {c.name} failed: {exc}") from None


def _run_fast(spec: RunSpec, by_tick: dict, ctx: _Controller, plant_port: int, wall_timeout: float) -> dict:
    """The run on plant_fast: its holds (tick 0 and every command tick) are where the
    host link is greeted and the commands are issued; the plant waits at each for GO."""

    ref = Plant(payload_scale=spec.payload_scale, friction_scale=spec.friction_scale)  # q0 checked, ts, v_bus
    ref.reset(np.asarray(spec.q0, float))
    try:
        fp = FastPlant(ticks=spec.ticks, q0=spec.q0, payload_scale=spec.payload_scale,
                       friction_scale=spec.friction_scale, timeout_ms=round(PLANT_TIMEOUT_S * 1000),
                       max_timeouts=PLANT_MAX_TIMEOUTS, workdir=ctx.workdir / f"{spec.name}.fast",
                       holds=[0, *by_tick], wall_log=True, port=plant_port)
    except (FastPlantError, RuntimeError) as exc:
        raise HilError(f"plant_fast: {exc}") from None
    error: HilError | None = None
    complete = False
    held_at = None
    t_end_ns = None
    summary = None
    try:
        try:
            ctx.start(fp.port)
        except HilError as exc:
            error = exc
        deadline = time.monotonic() + wall_timeout
        grace = None  # the controller is gone: time for the plant to see it
        while error is None:
            try:
                ev = fp.next_event(0.05)
            except FastPlantError as exc:
                error = HilError(str(exc))
                break
            if ev is None:
                if not ctx.alive() and grace is None:
                    grace = time.monotonic() + 5.0
                if grace is not None and time.monotonic() > grace:
                    break  # still no end: aborted below
                if time.monotonic() > deadline:
                    error = HilError(f"run {spec.name} exceeded {wall_timeout} s of wall time")
                continue
            if ev[0] == "end":
                t_end_ns = time.clock_gettime_ns(time.CLOCK_MONOTONIC)
                break
            held_at = k = ev[1]
            try:
                if k == 0:
                    ctx.greet()
                _issue_all(ctx, k, by_tick.get(k, []))
            except HilError as exc:
                error = exc
                break
            fp.go()
            held_at = None
        fp.abort()  # at a hold or before the controller came: unpowered; no-op once ended
        try:
            summary = fp.wait(timeout=10)
        except subprocess.TimeoutExpired:
            fp.kill()
            raise HilError(f"{spec.name}: plant_fast did not end after ABORT (killed)") from None
        except FastPlantError as exc:
            raise HilError(str(exc)) from None
        pe = _plant_end(summary)
        unpowered = bool(np.all(pe.voltages == 0.0))
        if error is None and pe.end != "done":
            rc = ctx.rc(wait=1.0)
            what = f"controller exited (rc {rc})" if rc is not None else "controller link lost"
            error = HilError(
                f"{spec.name}: {what} at plant tick {pe.tick} of {spec.ticks}; session end {pe.end}; "
                + ("plant left unpowered" if unpowered else "PLANT STILL POWERED") + ctx.output())
        elif error is not None:
            where = f" (held before tick {held_at})" if held_at is not None else ""
            error = HilError(f"{error}{where}; plant session end {pe.end} at tick {pe.tick}; "
                             + ("plant left unpowered" if unpowered else "PLANT STILL POWERED")
                             + (ctx.output() if not ctx.alive() else ""))
        if error is not None:
            error.plant = pe
            raise error
        if not unpowered:
            raise HilError("plant not unpowered after the run")  # plant_fast's contract
        tel, active = ctx.finish(spec.ticks - 1)
        complete = True
    finally:
        ctx.close(block=not complete)  # a failed run's controller is waited for
        fp.close()
    wall = fp.wall_ns()
    # session: from the first sense (after the greeting hold) to the end; later holds included
    return {"plant_log": _fast_columns(fp.log(), ref.ts), "telemetry": tel, "table_active": active,
            "ts_s": ref.ts, "v_bus": ref.v_bus, "plant_log_path": fp.log_path,
            "tick_wall_s": wall / 1e9,
            "session_wall_s": (t_end_ns - int(wall[0])) / 1e9 if len(wall) and t_end_ns else None}


def _fast_columns(rec: np.ndarray, ts: float) -> dict:
    """plant_fast's binary log as the columns beearm.sim.server.read_log gives for the
    Python server's CSV log (float64, same arithmetic: duty = raw·2^-15, time = k·Ts)."""

    out: dict = {"tick": rec["tick"].astype(float), "time_s": rec["tick"].astype(float) * ts}
    for name, col in (("q", "q"), ("qd", "qd"), ("counts", "counts"), ("i", "current")):
        for j in range(N_JOINTS):
            out[f"{name}{j + 1}"] = rec[col][:, j].astype(float)
    for j in range(N_JOINTS):
        out[f"duty{j + 1}"] = rec["duty_raw"][:, j].astype(float) * (1.0 / 32768.0)
    out["enable"] = rec["enable"].astype(float)
    for i, c in enumerate(COUNTERS):
        out[c] = rec["counters"][:, i].astype(float)
    return out


def _run_python(spec: RunSpec, by_tick: dict, ctx: _Controller, plant_port: int, wall_timeout: float) -> dict:
    """The run on the in-process Python PlantServer (the reference): ``on_tick(k)`` in its
    thread greets the host link at tick 0 and issues the commands of tick k."""

    plant_log = ctx.workdir / f"{spec.name}.plant.csv"
    plant = Plant(payload_scale=spec.payload_scale, friction_scale=spec.friction_scale)
    srv = _plant_server_class()(plant, port=plant_port, q0=np.asarray(spec.q0, float), max_ticks=spec.ticks,
                                log_path=plant_log, timeout=PLANT_TIMEOUT_S, max_timeouts=PLANT_MAX_TIMEOUTS)
    ready = threading.Event()
    state: dict = {"error": None}

    def on_tick(k: int) -> None:
        if k == 0:
            if not ready.wait(30.0):
                state["error"] = HilError("host link not ready within 30 s")
                raise state["error"]
            if state["error"]:
                raise state["error"]
        try:
            _issue_all(ctx, k, by_tick.get(k, []))
        except HilError as exc:
            state["error"] = exc
            raise

    srv.on_tick = on_tick
    srv.tick_wall = []
    srv.start(max_sessions=1)
    try:
        ctx.start(srv.port)
        try:
            ctx.greet()
        except HilError as exc:
            state["error"] = exc
        ready.set()
        if state["error"] and not srv.sessions:  # no controller to wait for: fail now
            raise state["error"]
        deadline = time.monotonic() + wall_timeout
        while srv._thread.is_alive():
            srv.join(0.05)
            if not ctx.alive() and srv._thread.is_alive():
                srv.join(5.0)  # let the plant see the disconnect and go safe
                break
            if time.monotonic() > deadline:
                srv.stop()
                raise HilError(f"run {spec.name} exceeded {wall_timeout} s of wall time")
        state["t_end"] = time.perf_counter()
        srv.stop()
        st = srv.sessions[0] if srv.sessions else None
        rc = ctx.rc(wait=1.0 if st is None or st.end != "ticks" else 0.0)
        if state["error"] and rc is None:
            state["error"].plant = plant  # the session ended on it: the plant is unpowered
            raise state["error"]
        if st is None or st.end != "ticks":
            what = f"controller exited (rc {rc})" if rc is not None else "controller link lost"
            if state["error"]:
                what += f" ({state['error']})"
            srv.stop()
            unpowered = bool(np.all(plant.voltages == 0.0))
            err = HilError(
                f"{spec.name}: {what} at plant tick {plant.tick} of {spec.ticks}; session end "
                f"{st.end if st else 'none'}; "
                + ("plant left unpowered" if unpowered else "PLANT STILL POWERED") + ctx.output())
            err.plant = plant
            raise err
        tel, active = ctx.finish(spec.ticks - 1)  # the records of the last ticks may still be in flight
        state["complete"] = True
    finally:
        srv.stop()
        ready.set()
        ctx.close(block=not state.get("complete"))
    if not np.all(plant.voltages == 0.0):
        raise HilError("plant not unpowered after the run")  # the server's contract
    return {"plant_log": read_log(plant_log), "telemetry": tel, "table_active": active,
            "ts_s": plant.ts, "v_bus": plant.v_bus, "plant_log_path": plant_log,
            "tick_wall_s": np.asarray(srv.tick_wall),
            # session: from the first sense (after the greeting) to the end, as on the fast plant
            "session_wall_s": state["t_end"] - srv.tick_wall[0] if srv.tick_wall else None}


def _collect_telemetry(link: RecordingLink, last_tick: int, timeout: float = 3.0) -> np.ndarray:
    deadline = time.monotonic() + timeout
    while link.last_tick() < last_tick and time.monotonic() < deadline:
        time.sleep(0.01)  # the records of the last ticks may still be in flight
    return link.telemetry_array()


def merge(plant: dict, tel: np.ndarray, ticks: int) -> dict:
    """Join the plant log and the telemetry records (TELEMETRY_DTYPE) on the plant tick."""
    n = ticks
    out: dict = {}
    tick = plant["tick"].astype(np.int64)
    if len(tick) != n or not np.array_equal(tick, np.arange(n)):
        raise HilError(f"plant log has {len(tick)} rows, expected ticks 0..{n - 1}")
    out["tick"] = tick
    out["time_s"] = plant["time_s"]
    cols = lambda pre: np.stack([plant[f"{pre}{j + 1}"] for j in range(N_JOINTS)], axis=1)  # noqa: E731
    out["q"], out["qd"], out["counts"] = cols("q"), cols("qd"), cols("counts")
    out["duty_applied"], out["current"] = cols("duty"), cols("i")
    out["enable"] = plant["enable"]
    out["plant_counters"] = np.stack([plant[c] for c in ("late", "malformed", "invalid", "wrong_tick", "timeouts")], 1)
    # first record per tick (the SIGTERM record repeats the last tick); ticks outside the run dropped
    t = tel["tick"].astype(np.int64)
    _, first = np.unique(t, return_index=True)
    rec = tel[first]
    rec = rec[(rec["tick"] < n)]
    k = rec["tick"].astype(np.int64)
    scale = {"q_target": Q16, "q_measured": Q16, "duty": 32768.0, "kp": Q16, "ki": Q16, "kd": Q16}
    for name, sc in scale.items():
        out[name] = np.full((n, N_JOINTS), np.nan)
        out[name][k] = rec[name] / sc
    for name in ("state", "fault", "exec_mean_ns", "exec_max_ns", "deadline_misses"):
        out[name] = np.full(n, np.nan)
        out[name][k] = rec[name]
    return out


def save(res: RunResult, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, meta=json.dumps(res.meta), **res.log)
    res.npz_path = path
    return path


def load(path: Path) -> tuple[dict, dict]:
    """(log, meta) from a merged .npz log."""
    with np.load(path) as z:
        log = {k: z[k] for k in z.files if k != "meta"}
        meta = json.loads(str(z["meta"]))
    return log, meta


def default_out_dir() -> Path:
    return BUILD / "hil"


def generated_files() -> dict[str, str]:
    """docs/hil_log.md: the merged log's fields, from LOG_FIELDS (make generate)."""
    rows = ["# SIL/HIL merged log format", "",
            "GENERATED by `make generate` from `host/beearm/rig/hil.py` (`LOG_FIELDS`) — do not edit.", "",
            "One `.npz` per run (`beearm.rig.hil.save` / `beearm.rig.hil.load`), written by `beearm hil` and "
            "`beearm demo` next to the report.  Every array has one row per plant tick k = 0 … ticks−1 "
            "(Ts = 1 ms); `meta` is a JSON string (run name, controller kind, q0, plant scales, table "
            "source and CRC-32, the command schedule, faults, missing telemetry count, session wall "
            "time, `plant_backend`: `fast` or `python`, which give the same columns; `controller`: "
            "`sil` (fw-host), `cosim` (the firmware on the Verilated core, docs/cosim.md, with its "
            "counters in `cosim`), an executable's path or `external`).  Firmware columns are NaN at "
            "ticks without a telemetry record; co-simulated, `exec_*_ns` is the tick's bus time in "
            "RTL cycles (deterministic).  Columns marked "
            "*wall clock* measure the machine, not the loop: they differ between otherwise identical "
            "runs.", "",
            "| field | shape per tick | unit | meaning |", "| --- | --- | --- | --- |"]
    for name, (shape, unit, doc) in LOG_FIELDS.items():
        wall = " (*wall clock*)" if name in WALL_CLOCK_FIELDS else ""
        rows.append(f"| `{name}` | {shape if shape else 'scalar'} | {unit} | {doc}{wall} |")
    return {"docs/hil_log.md": "\n".join(rows) + "\n"}
