"""The shipped core (hw/core.py → beearm_core.v) on both simulators: AXI4-Lite bank with
scoreboard under random back-pressure, tick/IRQ/snapshot, watchdog, one-shot index homing
(tests/hw/rtl/tb_bank.py);
Verilator -Wall lint of the whole core.  The bank alone is also checked, more cheaply and
on many more random cases, in the Amaranth simulator: tests/hw/test_bank_sim.py."""

from __future__ import annotations

import harness
import lintcheck
import pytest
from amaranth import Module, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from beearm.hw import regmap
from beearm.hw.core import Core

pytestmark = pytest.mark.rtl

CASES = ["reset_values", "random_traffic_scoreboard", "wstrb_and_w1c",
         "tick_irq_timing_and_overrun", "snapshot_coherence", "watchdog_bite_and_rearm",
         "oneshot_index_homing"]


@pytest.fixture(scope="module")
def core_v():
    return harness.verilog(Core(), "beearm_core")


def test_core_benches(sim, core_v):
    # -O0: the C++ compile of this design costs far more than the few seconds it saves
    # in simulation (measured: ~2 min at -Os on the 2-core machine).
    res = harness.run(sim, core_v, "beearm_core", "tb_bank", cxx_opt="-O0")
    assert [c.name for c in res.cases] == CASES
    rec = res.records
    assert rec["bite_latency_cycles"] == 400 + 2
    assert rec["tick_intervals"] == [600, 600, 600, 600, 800]
    assert rec["bank_accesses_checked"] > 300
    assert rec["oneshot_index_pulses"] == 6


def test_core_lint_clean(core_v):
    bad, aliases = lintcheck.findings(core_v, "beearm_core")
    assert not bad, "verilator -Wall findings on the core:\n" + "\n".join(bad)
    assert aliases > 0  # the filter did see (and prove) Amaranth's debug aliases


class _DeadLogic(wiring.Component):
    def __init__(self):
        super().__init__({"a": In(4), "b": In(4), "y": Out(4)})

    def elaborate(self, platform):
        m = Module()
        dead = Signal(4)
        m.d.comb += [dead.eq(self.a & self.b), self.y.eq(self.a)]
        return m


def test_lint_filter_still_catches_dead_logic(tmp_path):
    from beearm.hw.verilog import emit

    v = emit(_DeadLogic(), "lint_dead", tmp_path)
    bad, _ = lintcheck.findings(v, "lint_dead")
    assert any("'dead'" in b or "'b'" in b for b in bad), bad


def test_core_ports_match_the_map():
    c = Core()
    c._MustUse__silence = True  # inspected, never elaborated
    names = set(c.signature.members.keys())
    for n in ("s_axi_awaddr", "s_axi_wstrb", "s_axi_rdata", "irq", "drv_a", "drv_b", "drv_en",
              "enc_a", "enc_b", "enc_z"):
        assert n in names
    assert len(c.drv_a) == regmap.MAP.n_pwm
    assert len(c.enc_z) == regmap.MAP.n_qep
    assert len(c.s_axi_awaddr) == regmap.ADDR_BITS
