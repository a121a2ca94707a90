"""A board in HIL mode over one serial line, emulated: fw-host ``--plant shared
--serial pty`` (the board's code path, fw/runtime/hil_link.c) driven by beearm.rig.hil
through host/beearm/wire/mux.py, against the same run over the normal SIL path (TCP host link,
TCP plant link).  The demo's circle (r = 40 mm, 4 s/turn) for ABC-fuzzy FOPID.

Measured: the session's real-time factor on each path (first sense of tick 1 to the
end of the session; a pty has no baud rate, so this is the multiplexer's own cost),
the bytes the line carried per tick each way (counted by the mux), and from them the
tick rate a real UART allows at 115200 baud and at the HIL image's rate (bytes × 10
bits / baud, down and up back to back as lockstep makes them; USB latency not
included: an FT232R adds up to its latency timer, 16 ms by default, 1 ms at best, per
direction).  The two merged logs are checked identical (wall-clock columns excepted).
"""

from __future__ import annotations

import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

TITLE = "HIL over one serial line: hilmux vs the SIL path, bytes per tick, ticks/s per baud rate (issue 6)"


def run() -> str:
    from beearm.native import build
    from beearm.rig import experiments as E
    from beearm.rig import hil
    from beearm.wire import mux as hilmux

    exe = build("host", "fw-host") / "fw-host"
    tmp = Path(tempfile.mkdtemp(prefix="bench-hilmux-"))
    spec = E.circle_spec("fopid")
    ref = hil.run(spec, controller=exe, workdir=tmp / "sil")
    pty = tmp / "board.pty"
    board = subprocess.Popen([str(exe), "--plant", "shared", "--serial", "pty", "--pty-file", str(pty),
                              "--kind", "fopid", "--lockstep-timeout-ms", str(hil.LOCKSTEP_TIMEOUT_MS)],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        while not (pty.exists() and pty.read_text().strip()):
            time.sleep(0.01)
        with hilmux.HilMux(pty.read_text().strip()) as mux:
            shared = hil.run(spec, on_plant_ready=mux, workdir=tmp / "shared")
        st = mux.history[-1]
    finally:
        board.terminate()
        board.wait(timeout=10)
    same = all(np.array_equal(ref.log[k], shared.log[k], equal_nan=True)
               for k in hil.LOG_FIELDS if k not in hil.WALL_CLOCK_FIELDS)
    n = spec.ticks
    sim_s = n * 1e-3
    down, up = st["to_board_bytes"] / n, st["from_board_bytes"] / n
    lines = [
        f"Run: `{spec.name}`, {n} ticks ({sim_s:.2f} s simulated), telemetry every tick.",
        "",
        "| path | session wall s | real-time factor | telemetry missing | table ok |",
        "| --- | ---: | ---: | ---: | --- |",
    ]
    for name, r in (("SIL: TCP host link + TCP plant link", ref), ("one line: fw-host --plant shared + hilmux", shared)):
        w = r.meta["session_wall_s"]
        lines.append(f"| {name} | {w:.2f} | {sim_s / w:.1f}× | {r.meta['telemetry_missing']} | {r.meta['table_ok']} |")
    lines += ["", f"Merged logs identical (wall-clock columns excepted): **{same}**.", "",
              f"Line traffic counted by the mux: {down:.2f} B/tick to the board (one {hilmux.line_budget(1)['sense']}-byte "
              f"sense + the run's commands), {up:.2f} B/tick from it (actuation {hilmux.line_budget(1)['actuate']} B + "
              f"telemetry {hilmux.line_budget(1)['telemetry']} B + replies); malformed {st['malformed_total']}.", "",
              "| baud | ticks/s on the wire (measured bytes) | real-time factor | at telemetry every 10 ticks (computed) |",
              "| ---: | ---: | ---: | ---: |"]
    for baud in (115200, hilmux.BAUD):
        tps = baud / ((down + up) * 10)
        b10 = hilmux.line_budget(baud, telemetry_every=10)
        lines.append(f"| {baud} | {tps:.0f} | {tps / 1000:.3f}× | {b10['ticks_per_s']:.0f} ticks/s |")
    return "\n".join(lines) + "\n"
