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
