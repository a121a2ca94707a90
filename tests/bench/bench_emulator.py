"""The emulated board (QEMU npcm750-evb): why it runs under -icount, and how fast a
lockstep run through its UART goes.

* Kernel tick rate of the FreeRTOS HIL image against the emulated global timer
  (OS_TICKS and TIMER_AT_OS_TICKS, the timer latched with it), over about 1.5 wall
  seconds, with beearm.rig.emulate's default ``-icount shift=3`` and without -icount (QEMU's
  timers then follow the host clock while the vCPU runs at whatever speed it gets).
* A lockstep circle through the emulated board's UART (``beearm.wire.mux``), both images:
  ticks per wall second, and whether its per-tick log equals the SIL run's.
"""

from __future__ import annotations

import dataclasses
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

TITLE = "Emulated board (QEMU npcm750-evb): kernel tick with and without -icount, lockstep speed"


def _tick_rate(icount) -> tuple[float, float]:
    from beearm.rig import emulate
    from beearm.wire.link import Link

    with emulate.Emulator("freertos", icount=icount) as emu, Link.serial(emu.url, timeout=5.0) as link:
        hz = link.get_param("TIMER_HZ")
        t0 = link.get_param("OS_TICKS")
        c0 = link.get_param("TIMER_AT_OS_TICKS") & 0xFFFFFFFF
        w0 = time.monotonic()
        time.sleep(1.5)
        t1 = link.get_param("OS_TICKS")
        c1 = link.get_param("TIMER_AT_OS_TICKS") & 0xFFFFFFFF
        w1 = time.monotonic()
    emulated_s = ((c1 - c0) & 0xFFFFFFFF) / hz
    return (t1 - t0) / emulated_s, emulated_s / (w1 - w0)


def run() -> str:
    from beearm import tables
    from beearm.native import build
    from beearm.rig import emulate, hil
    from beearm.rig import experiments as E
    from beearm.wire import mux as hilmux

    if not (shutil.which(emulate.QEMU) and shutil.which("arm-none-eabi-gcc")):
        return "qemu-system-arm or arm-none-eabi-gcc not installed: not measured.\n"
    emulate.build_images()
    rows = []
    for label, icount in ((f"`-icount shift={emulate.ICOUNT_SHIFT}` (default)", emulate.ICOUNT_SHIFT),
                          ("no -icount", None)):
        rate, speed = _tick_rate(icount)
        rows.append(f"| {label} | {rate:.1f} | {speed:.2f} |")
    spec = E.circle_spec("fopid", radius_mm=20.0, period_s=1.0, settle_s=0.1,
                         table_image=tables.build(tables.TUNED_FILES["fopid"]))
    spec = dataclasses.replace(spec, ticks=1500)
    fw = build("host", "fw-host") / "fw-host"
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        ref = hil.run(spec, controller=fw, workdir=Path(tmp) / "sil")
        for image in ("freertos", "baremetal"):
            with emulate.Emulator(image) as emu, hilmux.HilMux(emu.url) as mux:
                t0 = time.monotonic()
                r = hil.run(spec, on_plant_ready=mux, workdir=Path(tmp) / image)
                wall = time.monotonic() - t0
            same = all(np.array_equal(r.log[k], ref.log[k], equal_nan=True)
                       for k in hil.LOG_FIELDS if k not in hil.WALL_CLOCK_FIELDS)
            runs.append(f"| {image} | {spec.ticks} | {wall:.1f} | {spec.ticks / wall:.0f} | "
                        f"{'yes' if same else 'NO'} | {'none' if not r.meta['faults'] else r.meta['faults']} |")
    return (
        "Kernel tick of the FreeRTOS HIL image (configured 1000 Hz) against the emulated global timer, "
        "about 1.5 wall seconds:\n\n"
        "| QEMU time | kernel ticks per emulated second | emulated s per wall s |\n| --- | ---: | ---: |\n"
        + "\n".join(rows) + "\n\n"
        "Lockstep circle (tuned FOPID table, 20 mm, 1 s per turn, 1500 ticks) through the emulated "
        "board's UART and `beearm.wire.mux`, against the fast MuJoCo plant:\n\n"
        "| image | ticks | wall s | ticks / s | log identical to SIL | faults |\n"
        "| --- | ---: | ---: | ---: | --- | --- |\n" + "\n".join(runs) + "\n"
    )
