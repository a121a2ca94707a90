"""Board images: sizes of every Cortex-A9 image, and the control tick's instruction count
measured on the image itself, booted on the emulated board.

Sizes: arm-none-eabi-size of the DE1-SoC images (kernel-less and FreeRTOS, MMIO and HIL)
and the emulated board's, and the two statically allocated blocks that dominate RAM: the
MMU translation table and the runtime (two controller tables + the download buffer).

Instructions per tick: the kernel-less HIL image on QEMU npcm750-evb under
``-icount shift=3`` (every guest instruction advances emulated time by exactly 8 ns), so
the execution time the firmware itself measures for each tick with the global timer —
``exec_mean_ns`` / ``exec_max_ns`` in its telemetry, from the start of ``bk_rt_tick`` to
the duties written (snapshot, trajectory incl. the circle's IK, supervisor, the six-joint
controller, duties; telemetry packing after it is not included) — divided by 8 ns is the
instruction count of that tick on the real image's code.  The kernel-less image takes no
interrupt, so nothing else is counted.
"""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
from pathlib import Path

import numpy as np

TITLE = "Board images: sizes, and instructions per control tick on the image (Cortex-A9)"
ROOT = Path(__file__).resolve().parents[2]
NS_PER_INSTR = 8  # beearm.rig.emulate.ICOUNT_SHIFT = 3


def _berkeley(elf) -> tuple[int, int, int]:
    berk = subprocess.run(["arm-none-eabi-size", str(elf)], capture_output=True, text=True, check=True).stdout
    text, data, bss = (int(x) for x in berk.splitlines()[1].split()[:3])
    return text, data, bss


def _sym_size(elf: Path, name: str) -> int:
    out = subprocess.run(["arm-none-eabi-nm", "-S", str(elf)], capture_output=True, text=True, check=True).stdout
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[3] == name:
            return int(parts[1], 16)
    return 0


def _sizes() -> str:
    from beearm.native import build
    from beearm.rig import emulate

    de1 = build("none-eabi", "image", "image-hil", "fw-arm")
    build("none-eabi", "fw-arm", "HIL=1")
    emu = emulate.build_images()
    rows = []
    for where, d, label in (("DE1-SoC", de1, "build/fw/none-eabi"), ("emulated", emu, "build/emu")):
        for name, what in (("beearm-baremetal.elf", "kernel-less, MMIO HAL"),
                           ("beearm-baremetal-hil.elf", "kernel-less, HIL (SIL HAL, plant on the UART)"),
                           ("beearm-freertos.elf", "FreeRTOS V11.3.0, MMIO HAL (production)"),
                           ("beearm-freertos-hil.elf", "FreeRTOS V11.3.0, HIL")):
            t, da, b = _berkeley(d / name)
            rows.append(f"| {where} | `{label}/{name}` ({what}) | {t} | {da} | {b} |")
    elf = de1 / "beearm-freertos.elf"
    tt, rt = _sym_size(elf, "tt"), _sym_size(elf, "rt")
    lib = subprocess.run(["arm-none-eabi-size", "-t", str(de1 / "libbeearm.a")], capture_output=True,
                         text=True, check=True).stdout.splitlines()[-1].split()[:3]
    return (
        "`arm-none-eabi-gcc -O3 -mcpu=cortex-a9 -mfpu=neon -mfloat-abi=hard`, newlib; "
        "`make -C fw VARIANT=none-eabi image image-hil fw-arm` (+ `HIL=1`), `make emu`.  The kernel is "
        "../shared/third_party/FreeRTOS-Kernel (V11.3.0).\n\n"
        "| board | image | text (B) | data (B) | bss (B) |\n| --- | --- | ---: | ---: | ---: |\n"
        + "\n".join(rows) + "\n"
        f"| — | `libbeearm.a` (portable core: kinematics, trajectory, control law, tables, protocol) | "
        f"{lib[0]} | {lib[1]} | {lib[2]} |\n\n"
        f"Static RAM that dominates bss (FreeRTOS DE1-SoC image, `nm -S`): the MMU translation table "
        f"`tt` {tt} B (4096 section descriptors, 16 KiB-aligned: up to 16 KiB of alignment padding "
        f"before it), the runtime `rt` {rt} B (two controller tables, the table download buffer, two "
        "trajectory slots); the rest is the task stacks, the exception-mode stacks (`.stacks`) and the "
        "kernel's objects.  There is no heap.\n"
    )


def _instructions() -> str:
    from beearm import tables
    from beearm.rig import emulate, hil
    from beearm.rig import experiments as E
    from beearm.wire import mux as hilmux

    if not shutil.which(emulate.QEMU):
        return "qemu-system-arm not installed: instructions per tick not measured.\n"
    import tempfile

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for kind, label in (("fopid", "ABC-fuzzy FOPID (tuned)"), ("fuzzy_pid", "fuzzy-PID (tuned)"),
                            ("pid", "PID (tuned)")):
            spec = E.circle_spec(kind, radius_mm=20.0, period_s=1.0, settle_s=0.1,
                                 table_image=tables.build(tables.TUNED_FILES[kind]))
            spec = dataclasses.replace(spec, ticks=E.MOTION_TICK + 1300)
            with emulate.Emulator("baremetal") as emu, hilmux.HilMux(emu.url) as mux:
                r = hil.run(spec, on_plant_ready=mux, workdir=Path(tmp) / kind)
            assert not r.meta["faults"], r.meta["faults"]
            mean = np.asarray(r.log["exec_mean_ns"], float)
            mx = np.asarray(r.log["exec_max_ns"], float)
            # exec_mean is the running mean since boot over n = row + 1 ticks (floored to
            # 1 ns): the mean over ticks a+1..b is (mean_b·n_b − mean_a·n_a) / (b − a),
            # exact to (n_a + n_b) / (b − a) ns

            def window(a: int, b: int) -> float:
                return (mean[b] * (b + 1) - mean[a] * (a + 1)) / (b - a) / NS_PER_INSTR

            hold = window(E.ARM_TICK + 10, E.MOTION_TICK - 10)
            circ = window(E.MOTION_TICK + 100, len(mean) - 1)
            rows.append(f"| {label} | {hold:.0f} | {circ:.0f} | {np.nanmax(mx) / NS_PER_INSTR:.0f} |")
    return (
        "Kernel-less HIL image on QEMU npcm750-evb, `-icount shift=3` (8 ns per instruction), against the "
        "MuJoCo plant in lockstep: a 20 mm circle of 1 s (the IK stream runs every tick) after the "
        "approach, 1700 ticks, telemetry every tick.  Means over a window from the firmware's own "
        "running `exec_mean_ns` (ticks 12–390 holding armed, 500–1699 on the circle); `max` is "
        "`exec_max_ns` over the whole run (the first ticks included).\n\n"
        "| controller | instructions / tick, holding (mean) | on the circle (mean) | max |\n"
        "| --- | ---: | ---: | ---: |\n" + "\n".join(rows) + "\n\n"
        "Instructions per whole `bk_rt_tick` on the Cortex-A9 image; `make bench BENCH=control` gives "
        "the controller (`bk_ctrl_step`) alone.  docs/runtime.md turns these into the tick's cycle "
        "budget on the DE1-SoC.\n"
    )


def run() -> str:
    if not shutil.which("arm-none-eabi-gcc"):
        return "arm-none-eabi-gcc not installed: not measured.\n"
    return _sizes() + "\n" + _instructions()
