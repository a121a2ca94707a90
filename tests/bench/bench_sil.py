"""SIL speed, side by side in one run: the real-time factor of the whole runner at 1 kHz
(beearm.hil: in-process plant server + build/fw-host + host link with telemetry every
tick), its per-tick round trip (wall time between consecutive senses = plant step +
server + wire + controller tick + wire), the MuJoCo step alone, and a cProfile of the
runner's process (the plant server's thread is where its CPU goes).

Also the cheap win this issue made: telemetry records kept raw and decoded in bulk
(beearm.hil.RecordingLink) versus decoded one by one in the reader thread
(beearm.link.Link), same rig (fw-host disarmed, TELEMETRY_EVERY = 1).
"""

from __future__ import annotations

import cProfile
import io
import os
import pstats
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

TITLE = "SIL runner: real-time factor, per-tick round trip, MuJoCo step (issue 6)"


def _mj_step(n: int) -> tuple[float, float]:
    import mujoco

    from beearm.sim.plant import Plant

    p = Plant()
    m, d = p.model, p.data
    d.ctrl[:] = 2.4
    t = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d, p.params.substeps)
    raw = (time.perf_counter() - t) / n * 1e6
    p.reset()
    v = np.full(6, 1.0)
    t = time.perf_counter()
    for _ in range(n):
        p.advance(v)
    return raw, (time.perf_counter() - t) / n * 1e6


def _link_variant(link_cls, n: int, exe: Path) -> float:
    """ticks per wall s: plant server in-process, fw-host disarmed, telemetry every tick."""
    from beearm.experiments import HOME_Q
    from beearm.sim.plant import Plant
    from beearm.sim.server import PlantServer

    tmp = Path(tempfile.mkdtemp(prefix="bench-sil-"))
    srv = PlantServer(Plant(), max_ticks=n, q0=np.array(HOME_Q)).start(max_sessions=1)
    pf = tmp / "port"
    fw = subprocess.Popen([str(exe), "--plant", f"tcp://127.0.0.1:{srv.port}", "--telemetry-every", "1",
                           "--listen", "0", "--port-file", str(pf), "--lockstep-timeout-ms", "1000"],
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        while not (pf.exists() and pf.read_text().strip()):
            time.sleep(0.01)
        link = link_cls.tcp("127.0.0.1", int(pf.read_text()))
        t0, k0 = time.perf_counter(), srv.plant.tick
        srv.join(120)
        rate = (srv.plant.tick - k0) / (time.perf_counter() - t0)
        link.close()
    finally:
        fw.terminate()
        fw.wait(timeout=10)
        srv.stop()
    return rate


def run() -> str:
    from beearm import experiments as E
    from beearm import hil
    from beearm.link import Link
    from beearm.native import build

    exe = build("host", "fw-host") / "fw-host"
    load0 = os.getloadavg()
    raw_us, adv_us = _mj_step(3000)

    spec = E.circle_spec("fopid", radius_mm=40, period_s=4.0)
    prof = cProfile.Profile()
    base = hil._plant_server_class

    def profiled_class():  # cProfile follows one thread: profile the plant server's
        cls = base()

        class Profiled(cls):
            def serve(self, max_sessions=None):
                prof.enable()
                try:
                    super().serve(max_sessions)
                finally:
                    prof.disable()

        return Profiled

    hil._plant_server_class = profiled_class
    t = time.perf_counter()
    try:
        res = hil.run(spec, controller=exe)
    finally:
        hil._plant_server_class = base
    total = time.perf_counter() - t
    sess = res.meta["session_wall_s"]
    sim_s = spec.ticks * res.meta["ts_s"]
    rtt = np.diff(res.tick_wall_s) * 1e6
    s = io.StringIO()
    pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(10)
    # Paths relative to the checkout: docs never name a machine's directories.
    root = str(Path(__file__).resolve().parents[2]) + "/"
    top = [ln.replace(root, "") for ln in s.getvalue().splitlines() if ln.strip() and ln.strip()[0].isdigit()][:11]

    st = pstats.Stats(prof).stats  # (file, line, name) → (cc, nc, tottime, cumtime, callers)

    def own_us(name: str) -> float:
        hits = [v for k, v in st.items() if k[2] == name]
        return sum(v[2] for v in hits) / max(1, sum(v[1] for v in hits)) * 1e6 if hits else float("nan")

    split = {n: own_us(n) for n in ("<method 'sendall' of '_socket.socket' objects>",
                                    "<built-in method select.select>",
                                    "<built-in method mujoco._functions.mj_step>")}
    rec = _link_variant(hil.RecordingLink, 3000, exe)
    plain = _link_variant(Link, 3000, exe)
    load1 = os.getloadavg()

    lines = [
        f"One circle run (ABC-fuzzy FOPID, r = 40 mm, 4 s/turn, {spec.ticks} ticks at Ts = 1 ms, "
        f"telemetry every tick), 2 MuJoCo substeps.  Load average before/after: "
        f"{load0[0]:.2f} / {load1[0]:.2f} (2-core machine shared with other engineers' builds).",
        "",
        "| quantity | measured | target |",
        "| --- | --- | --- |",
        f"| SIL real-time factor, whole runner (simulated s / wall s of the session) | "
        f"**{sim_s / sess:.2f}×** ({sim_s:.2f} s in {sess:.2f} s; run incl. start/stop {total:.2f} s) | ≥ 10× |",
        f"| per-tick round trip (sense → next sense), median / p90 / p99 / max | "
        f"{np.median(rtt):.0f} / {np.percentile(rtt, 90):.0f} / {np.percentile(rtt, 99):.0f} / {rtt.max():.0f} µs | — |",
        f"| MuJoCo `mj_step` × 2 per tick (C only) | {raw_us:.1f} µs | — |",
        f"| `Plant.advance` per tick (MuJoCo + encoders, Python) | {adv_us:.1f} µs | — |",
        f"| MuJoCo-only bound on the real-time factor (1 ms / `Plant.advance`) | {1000 / adv_us:.1f}× | — |",
        f"| ticks/s, fw-host disarmed + telemetry every tick, records kept raw (`RecordingLink`) | {rec:.0f} | — |",
        f"| same, records decoded one by one in the reader thread (`Link`) | {plain:.0f} | — |",
        "",
        "cProfile of the plant server's thread during that run (top functions by own time; "
        "`select`/`poll` waits are the time spent waiting for fw-host's answer; the profiler "
        "itself slows the thread, so the real-time factor above is a lower bound):",
        "",
        "```",
        *top,
        "```",
        "",
        f"Per tick in the server thread (profiled): sending the sense {split[list(split)[0]]:.0f} µs, "
        f"waiting in `select` for the actuation {split[list(split)[1]]:.0f} µs, `mj_step` "
        f"{split[list(split)[2]]:.0f} µs.  The send is where the kernel hands the CPU to the woken "
        "fw-host control task (SCHED_FIFO) and its telemetry writer, then to the runner's link reader, "
        "before the Python thread gets its core and the interpreter back: on this shared 2-core machine "
        "the round trip is scheduling, not computation (fw-host's tick is a few µs, docs/control.md).",
        "",
        "**The ≥ 10× target is missed** (measured above; the MuJoCo step alone would allow "
        "the bound in the table).  Cheap win taken: telemetry records kept raw in the reader "
        "thread and decoded in bulk after the run (the last two rows: per-record decoding "
        "competed with the in-process plant server for the interpreter).  What remains needs "
        "fewer wake-ups per tick: the plant loop out of Python (a C plant server around MuJoCo) "
        "or the controller core linked into the plant process through libbeearm for tuning "
        "sweeps — not done.",
    ]
    return "\n".join(lines)
