"""SIL real-time factor with the C lockstep plant (sim/cplant/plant_fast.c) and fw-host."""

from __future__ import annotations

import os
import subprocess
import time

TITLE = "SIL real-time factor with the C plant (plant_fast + fw-host, lockstep, 1 kHz)"
TICKS = 20000
HOME = [0.0, -0.4, 0.0, -0.9, 0.0, 0.0]


def _run(exe, extra) -> tuple[float, dict]:
    from beearm.sim.fast import FastPlant

    fp = FastPlant(ticks=TICKS, q0=HOME)
    t0 = time.perf_counter()
    fw = subprocess.run([str(exe), "--plant", f"tcp://127.0.0.1:{fp.port}", "--exit-with-plant", *extra],
                        capture_output=True, text=True, timeout=600)
    summary = fp.wait(timeout=60)
    dt = time.perf_counter() - t0
    if fw.returncode != 0:
        raise RuntimeError(fw.stderr)
    return dt, summary


def run() -> str:
    from beearm.native import build

    exe = build("host", "fw-host") / "fw-host"
    rows = []
    for label, extra in (("telemetry off", ["--telemetry-every", "0"]),
                         ("telemetry every tick (no host reading it)", ["--telemetry-every", "1"])):
        best = min(_run(exe, extra)[0] for _ in range(3))
        rows.append(f"| {label} | {TICKS} | {best:.2f} | {TICKS / best:,.0f} | **{TICKS * 1e-3 / best:.1f}×** |")
    load = os.getloadavg()[0]
    return (
        f"fw-host (the firmware runtime, disarmed: the tick, supervisor and SIL HAL run, the "
        f"control law does not) against `plant_fast` (MuJoCo C API, 2 substeps per 1 ms tick, "
        f"bit-identical to the Python plant: tests/sim/test_sim_fast.py), {TICKS} ticks, best of 3, "
        f"wall time from plant start to exit.  Target (issue 6): ≥ 10×.  1-min load average "
        f"{load:.1f}.\n\n"
        "| fw-host | ticks | wall s | ticks/s | real-time factor |\n| --- | ---: | ---: | ---: | ---: |\n"
        + "\n".join(rows) + "\n\n"
        "This is the ceiling of the fast backend (nobody reads the telemetry, no command "
        "holds); section `sil` measures `beearm hil` itself on it and on the Python plant "
        "server (the reference: paced mode, encoder noise, CSV logs).\n"
    )
