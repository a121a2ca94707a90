"""The register bank alone in Amaranth's simulator (cheaper than RTL for many random
cases): hypothesis draws access sequences — any register or unmapped offset, 1–4 bytes at
any lane, AW before/after/with W, random B and R back-pressure — and every response is
checked against the Python model built from the regmap data (tests/hw/rtl/regmodel.py)."""

from __future__ import annotations

import sys
from pathlib import Path

from amaranth import Elaboratable, Module
from amaranth.sim import Simulator
from hypothesis import given, settings
from hypothesis import strategies as st

from beearm.hw import regmap
from beearm.hw.bank import RegisterBank

sys.path.insert(0, str(Path(__file__).resolve().parent / "rtl"))
from regmodel import BankModel, strobe_of  # noqa: E402

RM = regmap.MAP


class _Top(Elaboratable):
    """The bank with every hardware-side input held at the register's reset value."""

    def __init__(self):
        self.bank = RegisterBank(RM)

    def elaborate(self, platform):
        m = Module()
        m.submodules.bank = self.bank
        for reg in RM.registers:
            p = self.bank[reg.name]
            for f in reg.fields:
                if f.name in p.r_f:
                    m.d.comb += p.r_f[f.name].eq(f.reset if f.access == "RO" else 0)
        return m


addresses = st.one_of(st.sampled_from([r.offset for r in RM.registers]),
                      st.integers(0, regmap.SPAN // 4 - 1).map(lambda w: 4 * w))


@st.composite
def access(draw):
    addr = draw(addresses)
    if draw(st.booleans()):
        return ("r", addr, 0, 4, draw(st.integers(0, 3)), 0)
    lane = draw(st.integers(0, 3))
    n = draw(st.integers(1, 4 - lane))
    skew = draw(st.integers(-3, 3))  # W this many cycles after AW (negative: before)
    return ("w", addr + lane, draw(st.integers(0, 2**32 - 1)), n, draw(st.integers(0, 3)), skew)


@settings(max_examples=6, deadline=None)
@given(st.lists(access(), min_size=20, max_size=60))
def test_bank_matches_model(ops):
    top = _Top()
    b = top.bank
    model = BankModel(RM)
    sim = Simulator(top)
    sim.add_clock(1e-6)
    errors = []

    async def bench(ctx):
        for kind, addr, val, n, stall, skew in ops:
            if kind == "w":
                exp = model.write(addr, val, n)
                data = (val & ((1 << 8 * n) - 1)) << (8 * (addr & 3))
                aw_at, w_at = max(0, -skew), max(0, skew)
                aw_done = w_done = False
                t = 0
                while not (aw_done and w_done):
                    ctx.set(b.s_axi_awvalid, int(not aw_done and t >= aw_at))
                    ctx.set(b.s_axi_awaddr, addr)
                    ctx.set(b.s_axi_wvalid, int(not w_done and t >= w_at))
                    ctx.set(b.s_axi_wdata, data)
                    ctx.set(b.s_axi_wstrb, strobe_of(addr, n))
                    aw_hs = ctx.get(b.s_axi_awvalid) and ctx.get(b.s_axi_awready)
                    w_hs = ctx.get(b.s_axi_wvalid) and ctx.get(b.s_axi_wready)
                    await ctx.tick()
                    aw_done |= bool(aw_hs)
                    w_done |= bool(w_hs)
                    t += 1
                ctx.set(b.s_axi_awvalid, 0)
                ctx.set(b.s_axi_wvalid, 0)
                for _ in range(stall):
                    await ctx.tick()
                ctx.set(b.s_axi_bready, 1)
                while not ctx.get(b.s_axi_bvalid):
                    await ctx.tick()
                if ctx.get(b.s_axi_bresp) != exp:
                    errors.append(f"write {addr:#x}/{n}: bresp {ctx.get(b.s_axi_bresp)} != {exp}")
                await ctx.tick()
                ctx.set(b.s_axi_bready, 0)
            else:
                exp_resp, exp_val = model.expect_read(addr)
                ctx.set(b.s_axi_araddr, addr)
                ctx.set(b.s_axi_arvalid, 1)
                while not ctx.get(b.s_axi_arready):
                    await ctx.tick()
                await ctx.tick()
                ctx.set(b.s_axi_arvalid, 0)
                for _ in range(stall):
                    await ctx.tick()
                ctx.set(b.s_axi_rready, 1)
                while not ctx.get(b.s_axi_rvalid):
                    await ctx.tick()
                got = (ctx.get(b.s_axi_rresp), ctx.get(b.s_axi_rdata))
                if got != (exp_resp, exp_val):
                    errors.append(f"read {addr:#x}: {got} != {(exp_resp, exp_val)}")
                await ctx.tick()
                ctx.set(b.s_axi_rready, 0)

    sim.add_testbench(bench)
    sim.run()
    assert not errors, errors
