"""RTL peripherals: encoder edge-rate limit per filter setting, PWM resolution vs
frequency, RTL suite wall time per simulator.

* Encoder: tests/hw/rtl/tb_qep.py ``max_rate_sweep`` on Verilator: uniform edge spacing
  scanned down in whole clocks from the documented limit; at each spacing two 200-edge
  walks (monotone, and random with reversal probability 0.5; random sub-clock phase)
  must end with count = true position and no error.  Reported: the smallest spacing
  that passed (all larger ones passed too) and the first that failed, against
  ``beearm.hw.qep.min_edge_interval`` (which keeps one clock of margin for metastability
  in silicon, which the simulation doesn't have).
* PWM: table computed from the design (``beearm.hw.pwm``), and pin measurements of the
  period and the smallest width steps on Verilator at a few frequencies.
* Wall time: ``pytest tests/hw/rtl -k <sim>`` (every cocotb bench of that simulator in
  tests/hw/rtl), cold (fresh build tree: includes the simulator compile) and warm.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "rtl"))

TITLE = "RTL peripherals: encoder edge rate, PWM resolution, RTL suite time"


def _encoder() -> str:
    import harness

    from beearm.hw.qep import QEPChannel, max_edge_rate

    v = harness.verilog(QEPChannel(), "beearm_qep")
    res = harness.run("verilator", v, "beearm_qep", "tb_qep", testcase="max_rate_sweep",
                      env={"sweep": 1, "edges": 200, "walks": 2}, tag="bench_sweep")
    sweep = res.records["sweep"]
    lines = [
        "| FILTER DIV/LEN | S (clk/sample) | L+1 (samples) | documented Te_min (any motion) | "
        "documented max rate | measured min spacing, monotone | measured, random walk | "
        "measured max rate, monotone |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    ok = True
    for key, r in sweep.items():
        div, length = (int(x) for x in key.split("/"))

        def cell(m):
            if m["min_ns"] is None:
                return "none passed"
            below = f"fails at {m['fails_ns']} ns" if m["fails_ns"] else "lower not tried"
            return f"{m['min_ns']} ns ({below})"

        mono = r["monotone"]["min_ns"]
        ok = ok and mono is not None and r["random"]["min_ns"] is not None and \
            max(mono, r["random"]["min_ns"]) <= r["doc_ns"]
        lines.append(
            f"| {key} | {div + 1} | {length + 1} | {r['doc_ns']} ns | "
            f"{max_edge_rate(div, length) / 1e6:.2f} M counts/s | {cell(r['monotone'])} | "
            f"{cell(r['random'])} | {1e3 / mono if mono else 0:.2f} M counts/s |"
        )
    lines.append("")
    lines.append(
        f"Seed {res.seed}; 2 walks of 200 edges per spacing, spacing scanned down in whole "
        "clocks from the documented limit, random sub-clock phase.  Every documented limit "
        f"counted without error: **{'yes' if ok else 'NO'}**.  The simulation passes down to "
        "about max(S, (L+1)·S/2) clocks: in steady motion each level lasts two edge "
        "spacings, and a reversal dither shorter than the filter is absorbed (it cancels).  "
        "The documented (L+1)·S + 1 clocks is the bound for any edge pattern (a level as "
        "short as one spacing must still pass) with one clock for metastability in silicon."
    )
    return "\n".join(lines)


def _pwm() -> str:
    import harness

    from beearm.hw.pwm import CLK_HZ, PWMChannel, resolution_bits

    freqs = [1_000, 5_000, 10_000, 20_000, 24_414, 25_000, 50_000, 100_000]
    lines = ["| f_pwm | period P (clk) | resolution | duty step | centre-aligned resolution | "
             "plain up/down counter (for comparison) |",
             "| --- | --- | --- | --- | --- | --- |"]
    for f in freqs:
        p = round(CLK_HZ / f)
        lines.append(f"| {f / 1e3:g} kHz | {p} | {resolution_bits(CLK_HZ / p):.2f} bit | "
                     f"{100 / p:.3f} % | {resolution_bits(CLK_HZ / p):.2f} bit | "
                     f"{math.log2(p / 2):.2f} bit |")
    check = [2500, 2048, 500]
    v = harness.verilog(PWMChannel(), "beearm_pwm")
    res = harness.run("verilator", v, "beearm_pwm", "tb_pwm", testcase="measure_resolution",
                      env={"resolution": 1, "periods": ",".join(map(str, check))}, tag="bench_res")
    rec = res.records["resolution"]
    lines += ["", "Measured at pin A on Verilator (one clock = 20 ns):", "",
              "| P | alignment | measured period | widths for duty 1 / 2 / P−1 | f_pwm | resolution |",
              "| --- | --- | --- | --- | --- | --- |"]
    for key, got in rec.items():
        p, align = key.split("_", 1)
        p = int(p)
        per = got[str(1)]["periods"]
        w = [got[str(d)]["widths"] for d in (1, 2, p - 1)]
        ok = per == [p] and w == [[1], [2], [p - 1]]
        lines.append(f"| {p} | {align} | {per} clk | {w[0]} / {w[1]} / {w[2]} clk | "
                     f"{CLK_HZ / per[0] / 1e3:.3f} kHz | {math.log2(per[0]):.2f} bit "
                     f"{'(1-clock step: yes)' if ok else '**MISMATCH**'} |")
    return "\n".join(lines)


def _wall() -> str:
    py = sys.executable
    lines = ["| simulator | cold (compile + run) | warm (cached build) | result |", "| --- | --- | --- | --- |"]
    env = dict(os.environ)
    for sim in ("verilator", "icarus"):
        times = []
        summary = ""
        # cold and warm in a private build tree (others' builds in build/rtl untouched)
        tmp = Path(tempfile.mkdtemp(prefix=f"rtl-{sim}-", dir=ROOT / "build"))
        env["BEEARM_RTL_BUILD"] = str(tmp)
        for cold in (True, False):
            t0 = time.perf_counter()
            proc = subprocess.run([py, "-m", "pytest", "tests/hw/rtl", "-q", "-k", sim, "-p", "no:cacheprovider"],
                                  cwd=ROOT, capture_output=True, text=True, env=env)
            times.append(time.perf_counter() - t0)
            tail = [ln for ln in proc.stdout.splitlines() if " passed" in ln or " failed" in ln or "skipped" in ln]
            summary = tail[-1].strip("= ") if tail else f"exit {proc.returncode}"
        shutil.rmtree(tmp, ignore_errors=True)
        lines.append(f"| {sim} | {times[0]:.1f} s | {times[1]:.1f} s | {summary} |")
    env.pop("BEEARM_RTL_BUILD", None)
    t0 = time.perf_counter()
    proc = subprocess.run([py, "-m", "pytest", "tests/hw/rtl", "-q", "-p", "no:cacheprovider"], cwd=ROOT,
                          capture_output=True, text=True, env=env)
    whole = time.perf_counter() - t0
    tail = [ln for ln in proc.stdout.splitlines() if " passed" in ln or " failed" in ln]
    lines += ["", f"Whole RTL suite (`make sim`: both simulators, lint, Amaranth-simulator tests), warm: "
              f"{whole:.1f} s — {tail[-1].strip('= ') if tail else proc.returncode}. "
              "The machine is shared (2 cores), so these are upper bounds of an idle run."]
    return "\n".join(lines)


def run() -> str:
    return "\n\n".join([
        "### Encoder: maximum edge rate per filter setting\n\n" + _encoder(),
        "### PWM: resolution vs frequency\n\n" + _pwm(),
        "### RTL suite wall time\n\n" + _wall(),
    ])
