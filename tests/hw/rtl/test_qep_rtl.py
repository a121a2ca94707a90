"""Quadrature encoder channel (hw/qep.py): cocotb benches at the pins of the shipped
Verilog on Verilator and Icarus (tests/hw/rtl/tb_qep.py), and the Verilator -Wall lint."""

from __future__ import annotations

import harness
import pytest

from beearm.hw.qep import QEPChannel

TOP = "beearm_qep"
TESTS = {"counts_at_max_edge_rate", "glitches", "illegal_transitions", "index_latch_and_clear",
         "index_disarm_strobe", "index_direction",
         "wraps_at_2_pow_31", "edge_timestamps", "primed_after_reset"}


@pytest.fixture(scope="module")
def qep_v():
    return harness.verilog(QEPChannel(), TOP)


def test_qep_pins(sim, qep_v):
    res = harness.run(sim, qep_v, TOP, "tb_qep", testcase=sorted(TESTS))
    assert {c.name for c in res.cases if c.passed} == TESTS


def test_qep_lint(qep_v):
    harness.lint(qep_v, TOP)
