"""SIL speed, side by side in one run, on both plant backends of beearm.rig.hil: the real-time
factor of the whole runner at 1 kHz on the demo's experiment (the circle, r = 40 mm,
4 s/turn, for PID, fuzzy-PID and ABC-fuzzy FOPID, build/fw-host as the controller, its
telemetry read by the runner every tick), the per-tick round trip (wall time between the
first senses of consecutive ticks = plant step + plant loop + wire + controller tick +
wire; the ticks where the plant holds for a command are in it), and the MuJoCo step.

Real-time factor = simulated s / wall s of the session (first sense of tick 0, after the
host link's greeting, to the end of the session: holds for commands included, process
start/stop excluded; the whole ``hil.run`` call including start-up, the telemetry
decode and the log merge is given too).  The same three runs on both backends also check that the merged logs are
identical (the wall-clock columns excepted), as tests/rig/test_hil.py does on a short run.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

TITLE = "SIL runner: real-time factor, per-tick round trip, MuJoCo step (issue 6)"


def _mj_step(n: int) -> tuple[float, float]:
    from bench.bench_plant import mj_step_us

    p, raw = mj_step_us(n)
    v = np.full(6, 1.0)
    t = time.perf_counter()
    for _ in range(n):
        p.advance(v)
    return raw, (time.perf_counter() - t) / n * 1e6


def run() -> str:
    from beearm.native import build
    from beearm.rig import experiments as E
    from beearm.rig import hil

    exe = build("host", "fw-host") / "fw-host"
    from beearm.sim.fast import build as build_fast

    build_fast()
    load0 = os.getloadavg()
    raw_us, adv_us = _mj_step(3000)
    tmp = Path(tempfile.mkdtemp(prefix="bench-sil-"))
    rows, logs, rtts = [], {}, {}
    for backend in ("fast", "python"):
        for kind in hil.CONTROLLERS:
            spec = E.circle_spec(kind, radius_mm=40, period_s=4.0)
            t = time.perf_counter()
            res = hil.run(spec, controller=exe, plant=backend, workdir=tmp / f"{backend}-{kind}")
            total = time.perf_counter() - t
            sess = res.meta["session_wall_s"]
            sim_s = spec.ticks * res.meta["ts_s"]
            rtt = np.diff(res.tick_wall_s[: spec.ticks]) * 1e6
            rtts.setdefault(backend, []).append(rtt)
            logs[backend, kind] = res.log
            rows.append(
                f"| {backend} | {hil.LABEL[kind]} | {spec.ticks} | {res.meta['telemetry_missing']} | "
                f"{sess:.2f} | **{sim_s / sess:.1f}×** | {total:.2f} | "
                f"{np.median(rtt):.0f} / {np.percentile(rtt, 90):.0f} / {np.percentile(rtt, 99):.0f} / "
                f"{rtt.max():.0f} |")
    same = all(np.array_equal(logs["fast", k][f], logs["python", k][f], equal_nan=True)
               for k in hil.CONTROLLERS for f in hil.LOG_FIELDS if f not in hil.WALL_CLOCK_FIELDS)
    load1 = os.getloadavg()
    fast_rtt = np.concatenate(rtts["fast"])
    lines = [
        f"`hil.run` on each backend, the demo's circle ({E.circle_spec('pid').ticks} ticks at Ts = 1 ms, "
        f"2 MuJoCo substeps per tick), fw-host with telemetry every tick read by the runner.  "
        f"Load average before/after: {load0[0]:.2f} / {load1[0]:.2f} (2-core machine shared with "
        "other engineers' builds and tests).",
        "",
        "| plant | controller | ticks | telemetry missing | session wall s | real-time factor | "
        "`hil.run` wall s | round trip µs: median / p90 / p99 / max |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | --- |",
        *rows,
        "",
        "| quantity | measured |",
        "| --- | --- |",
        f"| merged logs of the fast and the Python backend identical (all fields but "
        f"{', '.join(hil.WALL_CLOCK_FIELDS)}) | **{'yes' if same else 'NO'}** |",
        f"| MuJoCo `mj_step` × 2 per tick (C, through the Python binding) | {raw_us:.1f} µs |",
        f"| `Plant.advance` per tick (MuJoCo + encoders, Python) | {adv_us:.1f} µs |",
        f"| fast backend: round trip minus the MuJoCo step (median) | "
        f"{np.median(fast_rtt) - raw_us:.0f} µs |",
        "",
        "Target (issue 6): ≥ 10× real time.  The session time includes the holds at the "
        "command ticks (the circle's IK dry-run in fw-host, ≈ 10 ms, is the max round trip).  "
        "The `hil.run` column adds process start-up (plant, fw-host, host link), the telemetry "
        "decode and the log merge; fw-host's exit is reaped in the background.  The fast backend's ceiling with nobody reading telemetry is section "
        "`sil_fast`.",
    ]
    return "\n".join(lines)
