"""Co-simulation speed and agreement (issue 14): the firmware's MMIO HAL on the
Verilated core (build/cosim/fw-cosim) against MuJoCo, next to SIL in the same run.

One turn of the experiment's circle (r = 40 mm, 1 s per turn, the committed tuned FOPID
table; 2.45 s of plant time with the hold and the settle), once in SIL (fw-host) and once
co-simulated, both on the fast plant.  Measured: simulated FPGA cycles per wall second
and the real-time factor at 50 MHz / 1 kHz (single-threaded Verilator, one core), what
the RTL alone evaluates per second (pass 1 and pass 2), the bus cost per tick, and the
agreement with SIL (Cartesian RMS, duties in PWM counts)."""

from __future__ import annotations

import tempfile
from pathlib import Path

TITLE = "Co-simulation: firmware MMIO HAL ⇄ Verilated core ⇄ MuJoCo, cycles/s and real-time factor (issue 14)"


def run() -> str:
    from beearm.rig import cosim, cosim_compare

    cosim.build()
    r = cosim_compare.circle_vs_sil(Path(tempfile.mkdtemp(prefix="bench-cosim-")))
    st = r["stats"]
    cyc = st["cycles"]
    sess = r["cosim_session_s"] or r["cosim_wall_s"]
    rows = [
        ("plant time simulated", f"{r['sim_s']:.3f} s ({r['ticks']} ticks)"),
        ("FPGA cycles simulated (50 MHz)", f"{cyc / 1e6:.1f} M"),
        ("co-simulation session wall time", f"{sess:.1f} s"),
        ("**simulated FPGA cycles per wall second**", f"**{cyc / sess / 1e6:.2f} M/s**"),
        ("**co-simulation real-time factor**", f"**{r['sim_s'] / sess:.3f}×** (target ≥ 0.2×)"),
        ("simulated FPGA cycles per CPU second of fw-cosim (the machine's load taken out)",
         f"{cyc / st['process_cpu_s'] / 1e6:.2f} M/s, real-time factor {r['sim_s'] / st['process_cpu_s']:.3f}×"),
        ("RTL evaluated (pass 1 + pass 2 + bus), cycles per RTL wall second / per RTL CPU second",
         f"{st['cycles_evaluated'] / st['rtl_wall_s'] / 1e6:.2f} / {st['cycles_evaluated'] / st['rtl_cpu_s'] / 1e6:.2f} M/s "
         f"({st['model']} model, {st['eval']} eval)"),
        ("share of the session spent in the RTL", f"{100 * st['rtl_wall_s'] / sess:.0f} %"),
        ("evaluated clocks run by the idle-bus posedge blocks (levels 1-3 / of them 2-3 / of them level 3)",
         f"{100 * st.get('idle_clocks', 0) / st['cycles_evaluated']:.2f} % / "
         f"{100 * st.get('rest_clocks', 0) / st['cycles_evaluated']:.2f} % / "
         f"{100 * st.get('qep_rest_clocks', 0) / st['cycles_evaluated']:.2f} % (model compiled by {cosim.model_cxx()})"),
        ("SIL real-time factor, same spec, same run", f"{r['sim_s'] / (r['sil_session_s'] or r['sil_wall_s']):.1f}×"),
        ("bus: reads / writes / cycles, max cycles in one tick",
         f"{st['reads']} / {st['writes']} / {st['bus_cycles']}, {st['tick_bus_cycles_max']}"),
        ("pass-2 drive pins ≠ pass 1 (periods)", f"{st['voltage_mismatch']}"),
        ("Cartesian RMS cosim / SIL", f"{r['cart_rms_mm']:.4f} / {r['cart_rms_sil_mm']:.4f} mm "
                                       f"(Δ {r['cart_rms_diff_mm']:+.4f} mm)"),
        ("Cartesian max cosim / SIL", f"{r['cart_max_mm']:.4f} / {r['cart_max_sil_mm']:.4f} mm"),
        ("largest count difference cosim − SIL", f"{r['count_diff_max']}"),
        ("ticks with the whole count history equal; largest duty difference there",
         f"{r['history_same_ticks']}; {r['duty_history_same_max_counts']:.2f} PWM counts"),
        ("(tick, joint) pairs with equal counts; duties within 1 PWM count there; largest",
         f"{r['duty_agree_pairs']}; {r['duty_agree_within1_pct']:.1f} %; {r['duty_agree_max_counts']:.2f} counts"),
        ("… where the joint's counts agreed for the last 2 / 10 ticks: within 1 PWM count; largest",
         f"{r['duty_agree2_within1_pct']:.1f} % / {r['duty_agree10_within1_pct']:.1f} %; "
         f"{r['duty_agree2_max_counts']:.2f} / {r['duty_agree10_max_counts']:.2f} counts"),
        ("largest duty difference anywhere", f"{r['duty_diff_max_counts']:.2f} PWM counts"),
    ]
    out = ["| quantity | value |", "| --- | --- |"] + [f"| {a} | {b} |" for a, b in rows]
    out.append("")
    us = st["rtl_wall_s"] / st["cycles_evaluated"] * 1e6
    us_cpu = st["rtl_cpu_s"] / st["cycles_evaluated"] * 1e6
    out.append(
        f"What limits it: every clock of the core is evaluated; between bus transactions "
        f"({100 * st.get('idle_clocks', 0) / st['cycles_evaluated']:.1f} % of the evaluated clocks here) "
        f"by Verilator's posedge block specialised for the idle bus, the configuration at "
        f"reset and, while no encoder pin moves, every QEP channel at rest "
        f"(fw/port/cosim/idle_gen.py: the bank's decode, hold muxes, the QEP filter divider and "
        f"the at-rest QEP channels folded away; {100 * st.get('qep_rest_clocks', 0) / st['cycles_evaluated']:.1f} % "
        f"of the clocks at level 3), otherwise by the full block: {us:.3f} µs per evaluated clock of "
        f"wall time here ({us_cpu:.3f} µs of CPU time).  What is left per clock is mostly the six "
        f"PWM channels' counters, compares and double-buffered configuration, ~1 770 instructions "
        f"per evaluated clock by callgrind (docs/cosim.md, Speed); pass 1 adds {100 * st['pass1_cycles'] / cyc:.0f} % "
        f"(completed by the PWM's periodicity in {st['pass1_predicted']} of {st['ticks']} periods).  "
        f"Bit-identical logs to the full block (tests/rig/test_cosim.py) and to the reference "
        f"model (reset pin, public eval()).  One thread (one core), on a 2-core machine shared "
        f"with other jobs: the wall-time figures carry the machine's load, the CPU-time ones do not.")
    return "\n".join(out)
