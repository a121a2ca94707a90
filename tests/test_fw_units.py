"""Build the firmware core in each toolchain variant and run every C unit-test program.

Natively, under ASan+UBSan, and cross-compiled for the HPS's Cortex-A9 (armhf, NEON,
hard float) under qemu-arm-static; the bare-metal arm-none-eabi build must compile with
-Werror.  One pytest case per (variant, program) so failures point at the concept.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from conftest import ROOT, fw_build, require_tool, run_c_test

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
