"""`make demo`'s main job end to end: wall time of `beearm demo` (fw-host already built;
the three circle runs, plots, the MuJoCo rendering and the report) on each plant backend
and without the rendering, plus the metrics table it printed.  Each configuration runs
twice; the metrics tables of all runs must be identical (lockstep is deterministic)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TITLE = "`make demo`: wall time and metrics (issue 6)"
CONFIGS = (("fast plant (default)", {}, []), ("fast plant, `--no-render`", {}, ["--no-render"]),
           ("Python plant (`BEEARM_PLANT=python`)", {"BEEARM_PLANT": "python"}, []))
REPEATS = 2


def _demo(env_extra: dict, args: list[str], out: Path) -> tuple[float, str]:
    env = {**os.environ, "MPLBACKEND": "Agg", **env_extra}
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "beearm.cli", "demo", "--out", str(out), *args],
                       capture_output=True, text=True, env=env, timeout=600)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"beearm demo failed ({r.returncode}):\n{r.stderr[-2000:]}")
    table = "\n".join(ln for ln in r.stdout.splitlines() if ln.startswith("|"))
    return dt, table


def _hil(args: list[str], out: Path) -> tuple[float, str]:
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "beearm.cli", "hil", "--out", str(out), "--no-render", *args],
                       capture_output=True, text=True, env={**os.environ, "MPLBACKEND": "Agg"}, timeout=900)
    if r.returncode != 0:
        raise RuntimeError(f"beearm hil failed ({r.returncode}):\n{r.stderr[-2000:]}")
    return time.perf_counter() - t0, "\n".join(ln for ln in r.stdout.splitlines() if ln.startswith("|"))


def run() -> str:
    from beearm.native import build

    build("host", "fw-host")
    from beearm.sim.fast import build as build_fast

    build_fast()
    load0 = os.getloadavg()[0]
    tmp = Path(tempfile.mkdtemp(prefix="bench-demo-"))
    rows, tables = [], []
    for i, (label, env, args) in enumerate(CONFIGS):
        times = []
        for k in range(REPEATS):
            dt, table = _demo(env, args, tmp / f"c{i}r{k}")
            times.append(dt)
            tables.append(table)
        rows.append(f"| {label} | " + " / ".join(f"{t:.1f}" for t in times) + " |")
    same = all(t == tables[0] for t in tables)
    _, default_table = _demo({}, ["--no-render", "--tables", "default"], tmp / "defaults")
    rob_s, rob_table = _hil(["--experiment", "robustness"], tmp / "robustness")
    if not re.search(r"\| ABC-fuzzy FOPID \|", tables[0]):
        raise RuntimeError("beearm demo printed no metrics table")
    return "\n".join([
        f"`python -m beearm.cli demo --out DIR [--no-render]` as `make demo` runs it after building "
        f"fw-host (build time excluded), {REPEATS} runs per configuration; tables: the committed "
        f"tuned ones (`host/beearm/data/tuned_*.toml`).  1-min load average before: {load0:.2f}.  Target "
        "(issue 6): under 2 minutes.", "",
        "| configuration | wall s per run |", "| --- | ---: |", *rows, "",
        f"Metrics tables of all {len(tables)} runs identical: **{'yes' if same else 'NO'}**.  The table "
        "(Cartesian circle, r = 40 mm, 4 s/turn, metrics from the motion command on):", "",
        tables[0], "",
        "For comparison, the firmware's compiled-in hand-picked tables (`beearm demo --tables default "
        "--no-render`):", "", default_table, "",
        f"Robustness with the tuned tables (`beearm hil --experiment robustness --no-render`: the circle "
        f"with payload or friction × 0.5 / 1.5; 12 runs + report in {rob_s:.1f} s):", "", rob_table, ""])
