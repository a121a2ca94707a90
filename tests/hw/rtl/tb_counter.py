"""cocotb bench of the harness's own example: a counter with enable (checks the harness).

Stimulus is driven and outputs are sampled on the falling edge, half a period away
from the rising edge where the design registers, so neither simulator races."""

import random

import cocotb
from cocotb.triggers import ClockCycles, FallingEdge
from tbutil import param, record, reset, start_clock


@cocotb.test()
async def counts_when_enabled(dut):
    width = param("width")
    start_clock(dut.clk)
    dut.en.value = 0
    await reset(dut)
    expect = 0
    for _ in range(300):
        await FallingEdge(dut.clk)
        assert int(dut.count.value) == expect, (int(dut.count.value), expect)
        en = random.random() < 0.7
        dut.en.value = int(en)
        if en:
            expect = (expect + 1) % (1 << width)
    record("final", expect)


@cocotb.test()
async def wraps(dut):
    width = param("width")
    start_clock(dut.clk)
    dut.en.value = 0
    await reset(dut)
    await FallingEdge(dut.clk)
    dut.en.value = 1
    await ClockCycles(dut.clk, (1 << width) + 1, rising=False)
    assert int(dut.count.value) == 1, int(dut.count.value)
