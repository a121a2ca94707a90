"""cocotb-side helpers for the benches in tests/hw/rtl (imported inside the simulator).

The pytest side (harness.run) passes parameters as ``BEEARM_<KEY>`` environment variables
and collects measured values from a JSON file named by ``BEEARM_RECORDS``; these helpers
are the other end of that contract.  Clock: 50 MHz (CLOCK_50 of the DE1-SoC), i.e.
20 ns per cycle with the 1 ns/1 ps timescale the harness builds with.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

CLK_NS = 20  # 50 MHz


def param(key: str, default=None, cast=int):
    """Parameter ``key`` passed by harness.run(env={key: ...}); ``default`` if absent."""
    raw = os.environ.get(f"BEEARM_{key.upper()}")
    if raw is None:
        if default is None:
            raise KeyError(f"bench parameter {key!r} (BEEARM_{key.upper()}) not given")
        return default
    return cast(raw)


def simulator() -> str:
    return os.environ.get("BEEARM_SIM", "?")


def record(key: str, value) -> None:
    """Store a measured ``value`` (JSON-able) under ``key`` for the pytest side/benches."""
    path = os.environ.get("BEEARM_RECORDS")
    if not path:
        return
    p = Path(path)
    data = json.loads(p.read_text()) if p.exists() else {}
    data[key] = value
    p.write_text(json.dumps(data, indent=1, sort_keys=True))


def start_clock(clk, period_ns: int = CLK_NS):
    """Start a free-running clock on ``clk`` (cocotb 2.x ``Clock``); call once per test
    (cocotb cancels it when the test ends)."""
    from cocotb.clock import Clock

    clk.value = 0
    Clock(clk, period_ns, unit="ns").start()


async def settle_comb(dut):
    """Make every ``always @*`` block of Amaranth's Verilog evaluate once.

    yosys's Verilog backend makes each ``always @*`` sensitive to a dummy register
    (``$auto$verilog_backend...``) declared ``= 0`` so that simulators evaluate the block
    at time 0.  Icarus applies declaration initialisers before its processes wait, so the
    trick never fires there and a combinational block whose inputs stay constant shows X
    until something changes (hardware has no such state).  Toggling that register does
    what the backend intended; it is a simulation-only poke, the Verilog is unchanged.
    """
    from cocotb.triggers import Timer

    for h in dut:
        if "verilog_backend" in h._name and "dump_module" in h._name:
            h.value = 1
            await Timer(1, "ps")
            h.value = 0
            await Timer(1, "ps")


async def reset(dut, cycles: int = 3):
    """Synchronous reset of an Amaranth design (``rst`` high for ``cycles`` clocks),
    after :func:`settle_comb`."""
    from cocotb.triggers import RisingEdge

    await settle_comb(dut)
    dut.rst.value = 1
    for _ in range(cycles):
        await RisingEdge(dut.clk)
    dut.rst.value = 0
