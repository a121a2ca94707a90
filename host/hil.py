"""SIL/HIL runner: the MuJoCo plant server, a controller, a command schedule, one log.

One run = one plant session (lockstep, docs/plant.md) against one controller:

* **SIL** (default): the runner starts ``build/fw-host`` (the firmware on Linux) with its
  plant link on the in-process plant server and its host link on TCP (or on a pty with
  ``host_link="pty"``, which exercises the pyserial path a board uses);
* **HIL/external** (``serial_port=...``, ``beearm hil --port /dev/ttyUSB0``): the runner
  does not start a controller; it serves the plant on ``plant_port`` and talks to the
  controller's host link over serial.  Whatever runs there must connect its plant link
  to the plant server (fw-host: ``--plant tcp://127.0.0.1:PORT --serial /dev/...``).
  The board image has no HIL plant link yet (its HAL is the FPGA), so on a board today
  this mode needs a serial↔TCP bridge on the board's side; docs/experiments.md says so.

**Determinism.**  Host commands (arm, set-points, circles, table downloads) are issued at
fixed *plant ticks*: the plant server calls the schedule before it sends the sense of
tick k, waits for each command's ACK, and only then sends the sense.  The controller,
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
(disconnect); the plant is unpowered (0 V on every motor) and :class:`HilError` says
which tick it happened at and what the controller printed.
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

from beearm import protocol as P
from beearm.dh import N_JOINTS
from beearm.link import Q16, Link, LinkError, NakError
from beearm.paths import BUILD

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


class RecordingLink(Link):
    """Link that keeps TELEMETRY bodies raw and decodes them in bulk after the run:
    decoding one record per tick in the reader thread (dataclasses) competes with the
    in-process plant server for the interpreter and cost about 1 ms per tick."""

    def __init__(self, *a, **kw):
        self.raw_telemetry: list[bytes] = []
        super().__init__(*a, **kw)

    def _dispatch(self, f: P.Frame) -> None:
        if f.type == _TEL.type_id and len(f.body) == _TEL_SIZE:
            self.raw_telemetry.append(f.body)
            return
        super()._dispatch(f)

    def last_tick(self) -> int:
        return struct.unpack_from("<I", self.raw_telemetry[-1])[0] if self.raw_telemetry else -1

    def telemetry_array(self) -> np.ndarray:
        return np.frombuffer(b"".join(self.raw_telemetry), dtype=TELEMETRY_DTYPE)


class HilError(RuntimeError):
    """The run could not complete (controller died, link lost, command refused...)."""


@dataclass
class Command:
    """A host command issued at plant tick ``tick`` (before that tick's sense)."""

    tick: int
    name: str  # a beearm.link.Link method, or "table" (download, verified later)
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
    plant_log_path: Path
    npz_path: Path | None = None
    tick_wall_s: np.ndarray | None = None  # wall time at each tick's sense (not saved)


# ----------------------------------------------------------------------------- plant

def _plant_server_class():
    from beearm.sim.server import PlantServer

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

    def __init__(self, exe: Path, plant_port: int, kind: str, workdir: Path, host_link: str = "tcp"):
        self.workdir = workdir
        self.port_file = workdir / "fw.port"
        self.pty_file = workdir / "fw.pty"
        self.out_path = workdir / "fw-host.log"
        for f in (self.port_file, self.pty_file):  # a previous run's files would be read as ours
            f.unlink(missing_ok=True)
        self._out = open(self.out_path, "w+")
        args = [str(exe), "--plant", f"tcp://127.0.0.1:{plant_port}", "--kind", KIND_ARG[kind],
                "--telemetry-every", str(TELEMETRY_EVERY), "--lockstep-timeout-ms", str(LOCKSTEP_TIMEOUT_MS)]
        if host_link == "pty":
            args += ["--serial", "pty", "--pty-file", str(self.pty_file)]
        else:
            args += ["--listen", "0", "--port-file", str(self.port_file)]
        self.host_link = host_link
        self.proc = subprocess.Popen(args, stdout=self._out, stderr=subprocess.STDOUT)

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

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.terminate()  # SIGTERM: drives off, final actuation, exit 0
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._out.close()
        return self.proc.returncode


def fw_host_exe(path: str | Path | None = None) -> Path:
    """The SIL controller: an explicit path, else build/fw-host (built on demand)."""
    if path is not None:
        p = Path(path)
        if not (p.is_file() and os.access(p, os.X_OK)):
            raise HilError(f"controller {p} is not an executable file")
        return p
    from beearm.native import build

    return build("host", "fw-host") / "fw-host"


# ----------------------------------------------------------------------------- run

def _issue(link: Link, cmd: Command) -> None:
    if cmd.name == "table":
        # begin/chunks/commit only: the swap happens at the next tick boundary, which the
        # plant (blocked in this hook) has not run yet; the CRC is checked after the run.
        (image,) = cmd.args
        crc = P.crc32(image)
        from beearm import tables

        link.request(P.TableBegin(total_len=len(image), crc32=crc, schema_version=tables.VERSION))
        for off in range(0, len(image), P.spec.MAX_CHUNK):
            link.request(P.TableChunk(offset=off, data=image[off:off + P.spec.MAX_CHUNK]))
        link.request(P.TableCommit(total_len=len(image), crc32=crc))
        return
    getattr(link, cmd.name)(*cmd.args, **cmd.kwargs)


def run(spec: RunSpec, *, controller: str | Path | None = None, serial_port: str | None = None,
        plant_port: int = 0, host_link: str = "tcp", workdir: Path | None = None,
        out: Path | None = None, wall_timeout: float = 600.0,
        on_plant_ready: Callable[[int], str | None] | None = None) -> RunResult:
    """Run one experiment in lockstep; returns the merged log (and writes ``out`` .npz).

    External controller (``serial_port`` given, or returned by ``on_plant_ready``): no
    process is started; ``on_plant_ready(plant_port)`` runs once the plant server listens
    (e.g. to start a bridge or a controller that connects to it) and may return the serial
    device of the controller's host link."""
    from beearm import tables
    from beearm.sim.plant import Plant
    from beearm.sim.server import read_log

    if spec.kind not in CONTROLLERS:
        raise HilError(f"unknown controller kind {spec.kind!r} (one of {', '.join(CONTROLLERS)})")
    if spec.ticks < 1:
        raise HilError("ticks must be ≥ 1")
    cmds = sorted(spec.commands, key=lambda c: c.tick)
    if cmds and cmds[0].tick < 1:
        raise HilError("commands start at tick 1 (tick 0 waits for the host link)")
    if spec.table_image is not None:
        cmds = [Command(1, "table", (spec.table_image,))] + cmds
    # TABLE_CRC reports the active image's own CRC-32 field (its last four bytes), which
    # identifies the table; kind and length are checked as well.
    expected_image = spec.table_image or tables.default_image(spec.kind)
    expected = {"crc": int.from_bytes(expected_image[-4:], "little"), "kind": tables.KINDS[spec.kind],
                "len": len(expected_image)}

    own_dir = workdir is None
    workdir = Path(tempfile.mkdtemp(prefix="beearm-hil-")) if own_dir else Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    plant_log = workdir / f"{spec.name}.plant.csv"

    plant = Plant(payload_scale=spec.payload_scale, friction_scale=spec.friction_scale)
    srv = _plant_server_class()(plant, port=plant_port, q0=np.asarray(spec.q0, float), max_ticks=spec.ticks,
                                log_path=plant_log, timeout=2.0, max_timeouts=3)
    ready = threading.Event()
    state: dict = {"link": None, "error": None, "by_tick": {}}
    for c in cmds:
        state["by_tick"].setdefault(c.tick, []).append(c)

    def on_tick(k: int) -> None:
        if k == 1:
            state["t_first"] = time.perf_counter()
        if k == 0:
            if not ready.wait(30.0):
                state["error"] = HilError("host link not ready within 30 s")
                raise state["error"]
            if state["error"]:
                raise state["error"]
        for c in state["by_tick"].get(k, ()):
            try:
                _issue(state["link"], c)
            except (NakError, LinkError) as exc:
                state["error"] = HilError(f"tick {k}: {c.name} failed: {exc}")
                raise state["error"] from None

    srv.on_tick = on_tick
    srv.tick_wall = []
    srv.start(max_sessions=1)
    fw = None
    link = None
    try:
        if on_plant_ready is not None:
            serial_port = on_plant_ready(srv.port) or serial_port
            if serial_port is None:
                raise HilError("external controller: no serial port for its host link")
        if serial_port is None:
            fw = FwHostProcess(fw_host_exe(controller), srv.port, spec.kind, workdir, host_link)
            where = fw.wait_link()
            try:
                link = (RecordingLink.serial(where) if host_link == "pty"
                        else RecordingLink.tcp("127.0.0.1", where, timeout=10.0))
            except (LinkError, OSError) as exc:
                raise HilError(f"cannot open the controller's host link: {exc}") from None
        else:
            try:
                link = RecordingLink.serial(serial_port, timeout=10.0)
            except Exception as exc:  # pyserial's SerialException, OSError
                raise HilError(f"cannot open {serial_port}: {exc}") from None
        state["link"] = link
        try:
            link.hello()
            link.set_param("TELEMETRY_EVERY", TELEMETRY_EVERY)
        except (NakError, LinkError) as exc:
            state["error"] = HilError(f"controller host link: {exc}")
        ready.set()
        if state["error"] and not srv.sessions:  # no controller to wait for: fail now
            raise state["error"]
        deadline = time.monotonic() + wall_timeout
        while srv._thread.is_alive():
            srv.join(0.05)
            if fw is not None and not fw.alive() and srv._thread.is_alive():
                srv.join(5.0)  # let the plant see the disconnect and go safe
                break
            if time.monotonic() > deadline:
                srv.stop()
                raise HilError(f"run {spec.name} exceeded {wall_timeout} s of wall time")
        state["t_end"] = time.perf_counter()
        srv.stop()
        st = srv.sessions[0] if srv.sessions else None
        rc = None if fw is None else fw.proc.poll()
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
                + ("plant left unpowered" if unpowered else "PLANT STILL POWERED")
                + (f"\ncontroller output:\n{fw.output()}" if fw is not None else ""))
            err.plant = plant
            raise err
        # the records of the last ticks may still be in flight
        tel = _collect_telemetry(link, spec.ticks - 1)
        try:
            active = {"crc": link.get_param("TABLE_CRC") & 0xFFFFFFFF, "kind": link.get_param("TABLE_KIND"),
                      "len": link.get_param("TABLE_LEN")}
        except (LinkError, NakError):
            active = None
    finally:
        srv.stop()
        ready.set()
        if link is not None:
            link.close()
        if fw is not None:
            fw.stop()
    if not np.all(plant.voltages == 0.0):
        raise HilError("plant not unpowered after the run")  # the server's contract
    log = merge(read_log(plant_log), tel, spec.ticks)
    meta = {
        "name": spec.name, "kind": spec.kind, "label": LABEL[spec.kind], "q0": list(map(float, spec.q0)),
        "ticks": spec.ticks, "ts_s": plant.ts, "v_bus": plant.v_bus, "payload_scale": spec.payload_scale,
        "friction_scale": spec.friction_scale,
        "table": "downloaded" if spec.table_image is not None else "compiled-in default",
        "table_active": active, "table_expected": expected,
        "table_image_crc": int.from_bytes(expected_image[-4:], "little"),  # the image's own CRC field
        "table_ok": active == expected,
        "telemetry_missing": int(np.isnan(log["state"]).sum()),
        "session_wall_s": state["t_end"] - state["t_first"] if "t_first" in state else None,
        "commands": [{"tick": c.tick, "name": c.name,
                      "args": [a if not isinstance(a, bytes) else f"<{len(a)} bytes>" for a in c.args],
                      "kwargs": c.kwargs} for c in cmds],
        "faults": sorted({int(f) for f in log["fault"][np.isfinite(log["fault"])] if f}),
        **spec.meta,
    }
    res = RunResult(spec, log, meta, plant_log, tick_wall_s=np.asarray(srv.tick_wall))
    if out is not None:
        save(res, out)
    return res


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
            "GENERATED by `make generate` from `host/hil.py` (`LOG_FIELDS`) — do not edit.", "",
            "One `.npz` per run (`beearm.hil.save` / `beearm.hil.load`), written by `beearm hil` and "
            "`beearm demo` next to the report.  Every array has one row per plant tick k = 0 … ticks−1 "
            "(Ts = 1 ms); `meta` is a JSON string (run name, controller kind, q0, plant scales, table "
            "source and CRC-32, the command schedule, faults, missing telemetry count, session wall "
            "time).  Firmware columns are NaN at ticks without a telemetry record.  Columns marked "
            "*wall clock* measure the machine, not the loop: they differ between otherwise identical "
            "runs.", "",
            "| field | shape per tick | unit | meaning |", "| --- | --- | --- | --- |"]
    for name, (shape, unit, doc) in LOG_FIELDS.items():
        wall = " (*wall clock*)" if name in WALL_CLOCK_FIELDS else ""
        rows.append(f"| `{name}` | {shape if shape else 'scalar'} | {unit} | {doc}{wall} |")
    return {"docs/hil_log.md": "\n".join(rows) + "\n"}
