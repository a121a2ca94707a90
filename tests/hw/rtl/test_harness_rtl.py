"""The RTL harness itself, on both simulators: a small Amaranth counter goes through
the shipped-Verilog path, passes its cocotb bench, and a deliberately wrong expectation
makes the pytest case fail (so a failing cocotb test can never pass silently)."""

from __future__ import annotations

import harness
import pytest
from amaranth import Module, unsigned
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out


class Counter(wiring.Component):
    def __init__(self, width: int):
        self.width = width
        super().__init__({"en": In(1), "count": Out(unsigned(width))})

    def elaborate(self, platform):
        m = Module()
        with m.If(self.en):
            m.d.sync += self.count.eq(self.count + 1)
        return m


WIDTH = 5


@pytest.fixture(scope="module")
def counter_v():
    return harness.verilog(Counter(WIDTH), "harness_counter")


def test_counter(sim, counter_v):
    res = harness.run(sim, counter_v, "harness_counter", "tb_counter", env={"width": WIDTH})
    assert [c.name for c in res.cases] == ["counts_when_enabled", "wraps"]
    assert all(c.passed for c in res.cases)
    assert "final" in res.records


def test_failure_is_reported(sim, counter_v):
    # Width 4 is wrong for a 5-bit counter: the 'wraps' test must fail, and run() raise.
    with pytest.raises(harness.RtlFailure, match="wraps"):
        harness.run(sim, counter_v, "harness_counter", "tb_counter", env={"width": 4},
                    testcase="wraps", tag="wrong")


def test_emit_is_deterministic(tmp_path):
    a = harness.verilog(Counter(WIDTH), "harness_counter").read_text()
    from beearm.hw.verilog import to_text

    assert to_text(Counter(WIDTH), "harness_counter") == a
    assert str(harness.ROOT) not in a  # no machine-specific source paths


def test_lint_clean(counter_v):
    harness.lint(counter_v, "harness_counter")


class Unused(wiring.Component):
    """A named input nobody reads: the lint must still flag it despite the waivers."""

    def __init__(self):
        super().__init__({"spare": In(4), "o": Out(1)})

    def elaborate(self, platform):
        m = Module()
        m.d.sync += self.o.eq(~self.o)
        return m


def test_lint_waivers_are_narrow():
    v = harness.verilog(Unused(), "harness_unused")
    with pytest.raises(harness.RtlFailure, match="spare"):
        harness.lint(v, "harness_unused")
