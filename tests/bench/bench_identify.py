"""Feedforward identification (`beearm identify`, docs/identification.md): the lab-length
run and the emulated board.

* The full excitation on SIL (fw-host, tuned PID): plant time, wall time, the
  conditioning figures and the accuracy against the MuJoCo model (g(q) at 200 held-out
  poses, ff_v / ff_c / ff_a against the datasheet).
* A short excitation (4 poses, joint 2 swept) through the emulated board's UART (the
  FreeRTOS HIL image on QEMU, `beearm.wire.mux`) and on SIL: whether the logs are
  identical tick for tick, whether the fits are, and the wall time of each.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

TITLE = "Feedforward identification: full SIL run, and the emulated board against SIL"


def _short_specs(kind, image):
    from beearm.rig import identify as I

    return [I.static_spec(4, hold_s=0.8, move_speed=1.5, kind=kind, table_image=image),
            I.sweep_spec((0.8,), span=0.6, joints=[1], kind=kind, table_image=image)]


def run() -> str:
    from beearm.rig import emulate
    from beearm.rig import identify as I
    from beearm.wire import mux as hilmux

    work = Path(tempfile.mkdtemp(prefix="bench-identify-"))
    kind, image = I.controller_table(None)
    specs = I.excitation("full", kind=kind, table_image=image)
    t0 = time.monotonic()
    res = I.run_excitation(specs, work / "full")
    wall = time.monotonic() - t0
    t0 = time.monotonic()
    f = I.identify(res)
    fit_s = time.monotonic() - t0
    plant_s = sum(s.ticks for s in specs) / 1000
    out = [f"Full excitation on SIL: {plant_s:.0f} s of plant time in {wall:.0f} s wall "
           f"({plant_s / wall:.1f}× real time), fit {fit_s:.1f} s.", "", "```", f.report(),
           I.versus_model(f), "```", ""]
    if not (shutil.which(emulate.QEMU) and shutil.which("arm-none-eabi-gcc")):
        return "\n".join(out + ["qemu-system-arm or arm-none-eabi-gcc not installed: the emulated board not measured.", ""])
    short = _short_specs(kind, image)
    t0 = time.monotonic()
    sil = I.run_excitation(short, work / "sil")
    sil_wall = time.monotonic() - t0
    t0 = time.monotonic()
    with emulate.Emulator("freertos", wait_ready=True) as emu:
        mux = hilmux.HilMux(emu.url, hilmux.BAUD)
        try:
            emu_res = I.run_excitation(_short_specs(kind, image), work / "emu", on_plant_ready=mux)
        finally:
            mux.close()
    emu_wall = time.monotonic() - t0
    same = all(np.array_equal(a.log[k], b.log[k]) for a, b in zip(sil, emu_res) for k in ("counts", "duty_applied"))
    fa, fb = I.identify(sil), I.identify(emu_res)
    ticks = sum(s.ticks for s in short)
    out += ["| backend | plant time (s) | wall (s) | ticks/s | log = SIL's | rank | max abs Δθ vs SIL |",
            "| --- | --- | --- | --- | --- | --- | --- |",
            f"| SIL (fw-host) | {ticks / 1000:.1f} | {sil_wall:.1f} | {ticks / sil_wall:.0f} | — | {fa.rank} | — |",
            f"| emulated board (FreeRTOS image, QEMU, UART mux) | {ticks / 1000:.1f} | {emu_wall:.1f} | "
            f"{ticks / emu_wall:.0f} | {'identical' if same else 'DIFFERENT'} | {fb.rank} | "
            f"{np.nanmax(np.abs(fa.theta - fb.theta)):.1e} |", "",
            "The short excitation sweeps joint 2 only: its report flags the gains of the other joints "
            "as not determined (that is the point of the sweeps).", ""]
    shutil.rmtree(work, ignore_errors=True)
    return "\n".join(out)
