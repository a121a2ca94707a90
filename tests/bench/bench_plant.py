"""Plant speed: MuJoCo step time per control tick, plant-server round trip per tick with a
Python controller, and the lockstep real-time factor (simulated s per wall s), side by
side; plus the paced mode's late-actuation rate with the same client.

The server runs in its own process (as it does for SIL with fw-host); the controller is
tests/sim_client.py's PD law.  The machine's load average is printed with the figures:
the round trip is two process wake-ups per tick and degrades on a busy machine.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

TITLE = "MuJoCo plant and plant server (issue 6)"
HERE = Path(__file__).resolve().parent


def _percentiles(x_us):
    x = np.asarray(x_us)
    return f"{np.median(x):.1f} / {np.percentile(x, 99):.1f} / {x.max():.1f}"


def mj_step_us(n_ticks: int):
    """(a reset Plant, µs per tick of MuJoCo alone: mj_step × substeps at 2.4 V on every
    motor, through the Python binding).  Also used by bench_sil."""
    import mujoco

    from beearm.sim.plant import Plant

    p = Plant()
    m, d = p.model, p.data
    d.ctrl[:] = 2.4
    t = time.perf_counter()
    for _ in range(n_ticks):
        mujoco.mj_step(m, d, p.params.substeps)
    raw = (time.perf_counter() - t) / n_ticks * 1e6
    p.reset()
    return p, raw


def _mj_step(n_ticks: int):
    p, raw = mj_step_us(n_ticks)
    rng = np.random.default_rng(0)
    duties = rng.uniform(-0.3, 0.3, size=(n_ticks, 6))
    per = np.empty(n_ticks)
    for k in range(n_ticks):
        t = time.perf_counter()
        p.step(duties[k], 0x3F)
        per[k] = time.perf_counter() - t
    return p, raw, per * 1e6


def _server(args):
    proc = subprocess.Popen([sys.executable, "-m", "beearm.sim.server", "--port", "0", "--sessions", "1", *args],
                            stdout=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    return proc, int(line.split("127.0.0.1:")[1].split()[0])


def _child_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _lockstep(plant, n_ticks: int):
    """Wall time, per-tick intervals, server summary, server CPU s and client CPU s."""
    sys.path.insert(0, str(HERE.parent))
    from sim_client import PDClient

    cpu_child0 = _child_cpu()
    proc, port = _server(["--ticks", str(n_ticks)])
    c = PDClient(port, plant.counts_per_rad, np.full(6, 0.2))
    stamps = []
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    while True:
        s = c.recv_sense()
        if s is None:
            break
        stamps.append(time.perf_counter())
        try:
            c.send(s.tick, c.law(s))
        except (BrokenPipeError, ConnectionResetError):
            break
    wall = time.perf_counter() - t0
    client_cpu = time.process_time() - cpu0
    out, _ = proc.communicate(timeout=60)
    server_cpu = _child_cpu() - cpu_child0
    rtt = np.diff(stamps) * 1e6  # sense k → sense k+1 at the client: one full tick
    return wall, rtt, out.strip().splitlines()[-1], server_cpu, client_cpu


def _fw_host(n_ticks: int):
    """Lockstep SIL with the real controller, build/fw/host/fw-host (disarmed: it runs its
    tick and answers zero duties).  Returns (wall s, server summary, server CPU s) or None
    with the reason when fw-host cannot be built."""
    from beearm.native import build

    try:
        exe = build("host", "fw-host") / "fw-host"
    except RuntimeError as exc:
        return None, str(exc).splitlines()[0]
    cpu0 = _child_cpu()
    proc, port = _server(["--ticks", str(n_ticks)])
    t0 = time.perf_counter()
    fw = subprocess.Popen([str(exe), "--plant", f"tcp://127.0.0.1:{port}"],
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    out, _ = proc.communicate(timeout=300)
    wall = time.perf_counter() - t0
    server_cpu = _child_cpu() - cpu0
    try:
        fw.wait(timeout=10)
    except subprocess.TimeoutExpired:
        fw.kill()
        fw.wait()
    return (wall, out.strip().splitlines()[-1], server_cpu), None


def _paced(plant, n_ticks: int):
    sys.path.insert(0, str(HERE.parent))
    from sim_client import PDClient

    proc, port = _server(["--ticks", str(n_ticks), "--mode", "paced"])
    t0 = time.perf_counter()
    PDClient(port, plant.counts_per_rad, np.full(6, 0.2)).run()
    wall = time.perf_counter() - t0
    out, _ = proc.communicate(timeout=60)
    return wall, out.strip().splitlines()[-1]


def run() -> str:
    n = 5000
    load0 = os.getloadavg()
    plant, raw, per = _mj_step(n)
    wall, rtt, summary, scpu, ccpu = _lockstep(plant, n)
    wall0, _, _, scpu0, _ = _lockstep(plant, 1)  # start-up cost (imports, model compile)
    srv_us = (scpu - scpu0) / (n - 1) * 1e6
    cli_us = ccpu / n * 1e6
    pwall, psummary = _paced(plant, 3000)
    fwres, fwerr = _fw_host(n)
    load1 = os.getloadavg()
    sim_s = n * plant.ts
    lines = [
        f"Tick Ts = {plant.ts * 1e3:g} ms, {plant.params.substeps} MuJoCo substeps "
        f"({plant.params.integrator}), {n} ticks per figure.  Load average before/after: "
        f"{load0[0]:.2f} / {load1[0]:.2f} (2-core machine shared with other builds).",
        "",
        "| quantity | measured | target |",
        "| --- | --- | --- |",
        f"| MuJoCo `mj_step` × {plant.params.substeps} per tick (C only) | {raw:.1f} µs | — |",
        f"| `Plant.step` per tick (MuJoCo + H-bridge + encoders, Python), median / p99 / max "
        f"| {_percentiles(per)} µs | — |",
        f"| plant-only real-time factor (1 ms / median `Plant.step`) | {1e3 / np.median(per):.1f}× | — |",
        f"| lockstep round trip per tick, server process ⇄ Python PD client, median / p99 / max "
        f"| {_percentiles(rtt)} µs | — |",
        f"| lockstep SIL real-time factor (simulated s / wall s) over {n} ticks "
        f"| {sim_s / wall:.2f}× ({sim_s:.1f} s in {wall:.2f} s) | — |",
        f"| CPU per tick: server process (start-up subtracted) / Python client | {srv_us:.0f} / {cli_us:.0f} µs | — |",
        f"| CPU-bound lockstep real-time factor, 1 ms / (server + client CPU per tick) | "
        f"{1e3 / (srv_us + cli_us):.1f}× | — |",
        *([f"| lockstep SIL real-time factor with **fw-host** (C firmware, disarmed) over {n} ticks "
           f"| {sim_s / fwres[0]:.2f}× ({sim_s:.1f} s in {fwres[0]:.2f} s) | ≥ 10× (issue 6) |",
           f"| server CPU per tick with fw-host (start-up subtracted) | "
           f"{(fwres[2] - scpu0) / (n - 1) * 1e6:.0f} µs | — |"]
          if fwres else [f"| lockstep SIL with fw-host | not measured: {fwerr} | ≥ 10× |"]),
        f"| paced 1 kHz, 3000 ticks, Python client: server summary | `{psummary}` | late = 0 |",
        "",
        f"Lockstep server summary: `{summary}`." + (f"  With fw-host: `{fwres[1]}`." if fwres else ""),
        "",
        "The fw-host row is the issue's SIL figure (the C firmware over TCP, disarmed, so it",
        "answers every tick with zero duties after running its tick); the Python PD client rows",
        "show the same server with a Python controller.  The CPU-bound factor is what the two",
        "processes' own work allows (measured CPU time, no scheduling waits); the wall-clock",
        "factors are what this run got on the shared machine at the load shown — each tick is",
        "two process wake-ups, which a loaded 2-core machine delays by up to a scheduler slice.",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    print(run())
