"""Build the firmware core in each toolchain variant and run every C unit-test program.

Natively, under ASan+UBSan, and cross-compiled for the HPS's Cortex-A9 (armhf, NEON,
hard float) under qemu-arm-static; the bare-metal arm-none-eabi build must compile with
-Werror.  One pytest case per (variant, program) so failures point at the concept.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from support import ROOT, fw_build, require_tool, run_c_test

TEST_PROGRAMS = sorted(p.stem for p in (ROOT / "fw" / "tests").glob("test_*.c"))


@pytest.mark.parametrize("program", TEST_PROGRAMS)
def test_native(program):
    out = fw_build("host")
    run_c_test(out / "tests" / program)


@pytest.mark.parametrize("program", TEST_PROGRAMS)
def test_sanitized(program):
    out = fw_build("sanitize")
    run_c_test(out / "tests" / program)


@pytest.mark.parametrize("program", TEST_PROGRAMS)
def test_armhf_under_qemu(program):
    require_tool("arm-linux-gnueabihf-gcc")
    qemu = require_tool("qemu-arm-static")
    out = fw_build("armhf")
    run_c_test(out / "tests" / program, runner=[qemu])


def test_bare_metal_core_compiles():
    require_tool("arm-none-eabi-gcc")
    out = fw_build("none-eabi")
    assert (out / "libbeearm.a").stat().st_size > 0


def test_bare_metal_image_links_without_heap():
    """The kernel-less Cortex-A9 image (control path + MMIO HAL + UART) links with
    -Werror, contains the control path, and uses no heap (no malloc/free/sbrk)."""
    require_tool("arm-none-eabi-gcc")
    nm = require_tool("arm-none-eabi-nm")
    out = fw_build("none-eabi", "image")
    elf = out / "beearm-baremetal.elf"
    syms = subprocess.run([nm, str(elf)], capture_output=True, text=True, check=True).stdout
    names = {line.split()[-1] for line in syms.splitlines() if line.strip()}
    for needed in ("_start", "main", "bk_rt_tick", "bk_ctrl_step", "bk_table_parse", "bk_decoder_feed", "bk_rt_host_bytes"):
        assert needed in names, needed
    for banned in ("malloc", "free", "_sbrk", "_malloc_r"):
        assert banned not in names, f"{banned} linked into the image"


@pytest.mark.parametrize("hil", [False, True], ids=["mmio", "hil"])
def test_freertos_de1soc_image_builds_from_the_shared_kernel(hil):
    """The production FreeRTOS image for the DE1-SoC (and its HIL build) compiles with
    -Werror against the FreeRTOS-Kernel V11 in ../shared/third_party (the default
    FREERTOS_KERNEL_PATH) — before this, V11's FreeRTOS.h stopped the build with two
    #errors — links the kernel's tick handler and the FPU-safe IRQ handler, no heap."""
    require_tool("arm-none-eabi-gcc")
    nm = require_tool("arm-none-eabi-nm")
    kernel = ROOT.parent / "shared" / "third_party" / "FreeRTOS-Kernel"
    if not (kernel / "tasks.c").exists():
        pytest.fail(f"no FreeRTOS kernel at {kernel.name} beside the checkout (shared/third_party)")
    out = fw_build("none-eabi", "fw-arm", *(["HIL=1"] if hil else []))
    elf = out / ("beearm-freertos-hil.elf" if hil else "beearm-freertos.elf")
    syms = subprocess.run([nm, str(elf)], capture_output=True, text=True, check=True).stdout
    names = {line.split()[-1] for line in syms.splitlines() if line.strip()}
    for needed in ("_start", "bk_cpu_init", "vTaskStartScheduler", "FreeRTOS_Tick_Handler", "FreeRTOS_IRQ_Handler",
                   "vApplicationFPUSafeIRQHandler", "vApplicationIRQHandler", "bk_gic_init", "bk_rt_tick"):
        assert needed in names, needed
    for banned in ("malloc", "free", "_sbrk", "_malloc_r", "pvPortMalloc"):
        assert banned not in names, f"{banned} linked into the image"
    linked = (elf.with_suffix(".map")).read_text()
    assert ("hal_sil.o" in linked) == hil and ("hal_mmio.o" in linked) == (not hil)


def _board_facts(board: str) -> dict:
    """Compile the board header on the host and print what it says (the X-macro map)."""
    cc = require_tool("cc")
    src = r'''
#include <stdio.h>
#include "board.h"
#include "beearm/gen/regmap.h"
#define X(first, n, kind) printf("map %u %u %s\n", (unsigned)(first), (unsigned)(n), #kind);
int main(void) {
    BK_BOARD_MEMORY_MAP(X)
    printf("periphbase %u\nuart %u\nl2c %u\nbridge %u\nregbase %u\nlevels %u\n",
           (unsigned)BK_BOARD_PERIPHBASE, (unsigned)BK_BOARD_UART_BASE, (unsigned)BK_BOARD_L2C_BASE,
           (unsigned)BK_BOARD_BRIDGE_BASE, (unsigned)BEEARM_REG_BASE, (unsigned)BK_BOARD_GIC_PRIORITY_LEVELS);
    return 0;
}
'''
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        c, exe = Path(d) / "b.c", Path(d) / "b"
        c.write_text(src)
        subprocess.run([cc, "-I", str(ROOT / "fw" / "board" / board), "-I", str(ROOT / "fw" / "include"),
                        "-o", str(exe), str(c)], check=True)
        out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    facts: dict = {"map": []}
    for line in out.splitlines():
        k, *v = line.split()
        if k == "map":
            facts["map"].append((int(v[0]), int(v[1]), v[2]))
        else:
            facts[k] = int(v[0])
    return facts


@pytest.mark.parametrize("board", ["de1soc", "emu"])
def test_board_memory_map_covers_what_the_firmware_touches(board):
    """Every address the firmware uses lies in a mapped section of the right kind: the
    image (linked at 0x00100000) and its RAM Normal, the MPCore region, the UART, the L2
    controller and the register bank (regmap.h's BEEARM_REG_BASE) Device; the first MiB
    faults (NULL); no section is mapped twice; the GIC has 32 priority levels (the port
    asserts the count it reads back)."""
    f = _board_facts(board)
    kind_of: dict[int, str] = {}
    for first, n, kind in f["map"]:
        for mb in range(first, first + n):
            assert mb not in kind_of, f"section {mb:#x} mapped twice"
            kind_of[mb] = kind
    assert 0 not in kind_of
    assert kind_of.get(0x001) == "NORMAL"
    for name in ("periphbase", "uart", "l2c", "bridge", "regbase"):
        assert kind_of.get(f[name] >> 20) == "DEVICE", name
    assert f["bridge"] == f["regbase"] == 0xFF200000
    assert f["levels"] == 32
    if board == "de1soc":
        assert sum(n for _, n, k in f["map"] if k == "NORMAL") == 1023  # 1 GiB DDR3 less the NULL MiB


def test_every_file_the_port_comments_name_exists():
    """Comments and configs of the board image (fw/port/{hps,freertos,baremetal,posix},
    fw/board) name files (FreeRTOSConfig.h once
    named a hps_tick.c that never existed): each named .c/.h/.S/.ld is in the tree."""
    import re

    names = {p.name for p in ROOT.rglob("*") if p.suffix in (".c", ".h", ".S", ".ld") and ".venv" not in p.parts}
    names |= {"FreeRTOS.h", "task.h", "queue.h", "semphr.h", "port.c", "portASM.S", "portmacro.h", "tasks.c"}
    # (the kernel's; system headers in #include <…> are not checked)
    dirs = [ROOT / "fw" / "port" / d for d in ("hps", "freertos", "baremetal", "posix")] + [ROOT / "fw" / "board"]
    for path in (p for d in dirs for p in d.rglob("*")):
        if path.is_file():
            for m in re.finditer(r"(?<![<\w/.-])([\w-]+\.(?:c|h|S|ld))\b", path.read_text()):
                assert m[1] in names, f"{path.relative_to(ROOT)} names {m[1]}, which does not exist"
