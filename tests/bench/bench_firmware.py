"""Firmware image sizes for the HPS (arm-none-eabi-size of the kernel-less image)."""

from __future__ import annotations

import shutil
import subprocess

TITLE = "Firmware image size (Cortex-A9, kernel-less control path)"


def _berkeley(elf) -> tuple[int, int, int]:
    berk = subprocess.run(["arm-none-eabi-size", str(elf)], capture_output=True, text=True, check=True).stdout
    text, data, bss = (int(x) for x in berk.splitlines()[1].split()[:3])
    return text, data, bss


def run() -> str:
    from beearm.native import build

    if not shutil.which("arm-none-eabi-gcc"):
        return "arm-none-eabi-gcc not installed: not measured.\n"
    out = build("none-eabi", "image")
    elf = out / "beearm-baremetal.elf"
    sz = subprocess.run(["arm-none-eabi-size", "-A", str(elf)], capture_output=True, text=True, check=True).stdout
    sz = "\n".join(l for l in sz.splitlines() if not l.startswith((".debug", ".comment", ".ARM.attributes")))
    sz = sz.replace(str(out) + "/", "build/fw/none-eabi/")  # no machine paths in docs
    text, data, bss = _berkeley(elf)
    hil = build("none-eabi", "image-hil") / "beearm-baremetal-hil.elf"
    htext, hdata, hbss = _berkeley(hil)
    lib = subprocess.run(["arm-none-eabi-size", "-t", str(out / "libbeearm.a")], capture_output=True,
                         text=True, check=True).stdout.splitlines()[-1].split()[:3]
    return (
        "`arm-none-eabi-gcc -O3 -mcpu=cortex-a9 -mfpu=neon -mfloat-abi=hard`, newlib, "
        "`make -C fw VARIANT=none-eabi image image-hil`.  The FreeRTOS image adds the kernel "
        "(not measurable here: no kernel sources).\n\n"
        "| object | text (B) | data (B) | bss (B) |\n| --- | ---: | ---: | ---: |\n"
        f"| `beearm-baremetal.elf` (runtime + control core + newlib libm/libc parts) | {text} | {data} | {bss} |\n"
        f"| `beearm-baremetal-hil.elf` (the same as a board in HIL mode: SIL HAL + shared-line plant link) | {htext} | {hdata} | {hbss} |\n"
        f"| `libbeearm.a` (portable core: kinematics, trajectory, control law, tables, protocol) | {lib[0]} | {lib[1]} | {lib[2]} |\n\n"
        "bss holds two 6 KiB controller tables, the 6 KiB download buffer, two trajectory "
        "slots and the exception stacks; there is no heap.\n\n"
        f"<details><summary>sections</summary>\n\n```\n{sz.strip()}\n```\n</details>\n"
    )
