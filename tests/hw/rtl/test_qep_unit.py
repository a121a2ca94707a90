"""QEP channel in Amaranth's simulator: checks that are cheaper here than in cocotb.

* x4 decoding of arbitrary (A, B) sequences, illegal jumps included, against the Gray
  code truth (hypothesis), with a filter setting drawn at random;
* edge_period saturation after 2^32 - 1 timebase units without an edge (the timebase
  is an input, so 86 s of timebase are simulated by starting it just before the wrap).
"""

from __future__ import annotations

from amaranth.sim import Simulator
from hypothesis import given, settings
from hypothesis import strategies as st

from beearm.hw.qep import QEPChannel, min_edge_interval

GRAY = [(0, 0), (1, 0), (1, 1), (0, 1)]


def s32(v: int) -> int:
    v &= 0xFFFFFFFF
    return v - (1 << 32) if v & 0x80000000 else v


def simulate(bench):
    dut = QEPChannel()
    sim = Simulator(dut)
    sim.add_clock(1e-6)

    async def tb(ctx):
        await bench(ctx, dut)

    sim.add_testbench(tb)
    sim.run()


@settings(max_examples=12, deadline=None)
@given(
    moves=st.lists(st.sampled_from([1, -1, 1, -1, 2, -2]), min_size=1, max_size=25),
    div=st.integers(0, 2),
    length=st.integers(0, 3),
    start=st.integers(0, 3),
)
def test_decoding_matches_gray_truth(moves, div, length, start):
    """Each move is applied to the pins and held ≥ the documented minimum interval;
    ±1 moves count, ±2 moves (both phases at once) count nothing and set the error."""
    hold = min_edge_interval(div, length)

    async def bench(ctx, dut):
        a, b = GRAY[start]
        ctx.set(dut.a, a)
        ctx.set(dut.b, b)
        ctx.set(dut.filter_div, div)
        ctx.set(dut.filter_len, length)
        await ctx.tick().repeat(hold + 5)
        pos, want, err = start, 0, 0
        for mv in moves:
            pos += mv
            ctx.set(dut.a, GRAY[pos % 4][0])
            ctx.set(dut.b, GRAY[pos % 4][1])
            if abs(mv) == 1:
                want += mv
            else:
                err = 1
            await ctx.tick().repeat(hold + div + 1)
        await ctx.tick().repeat(2 * hold + 5)
        assert s32(ctx.get(dut.count)) == want
        assert ctx.get(dut.error) == err

    simulate(bench)


def test_edge_period_saturates():
    async def bench(ctx, dut):
        ctx.set(dut.timebase, 1000)
        await ctx.tick().repeat(10)
        assert ctx.get(dut.edge_period) == 2**32 - 1  # no edge yet
        tb = 1000

        async def step(pos, n=20):
            nonlocal tb
            ctx.set(dut.a, GRAY[pos % 4][0])
            ctx.set(dut.b, GRAY[pos % 4][1])
            for _ in range(n):
                tb = (tb + 1) & 0xFFFFFFFF
                ctx.set(dut.timebase, tb)
                await ctx.tick()

        await step(1)
        await step(2, 50)
        assert ctx.get(dut.edge_period) == 20  # the pins changed 20 timebase units apart
        t_edge = ctx.get(dut.edge_time)
        # jump to 5 units short of a full wrap since that edge, then run past it
        tb = (t_edge - 6) & 0xFFFFFFFF
        await step(2, 10)
        await step(3)
        assert ctx.get(dut.edge_period) == 2**32 - 1, "period must saturate after 2^32-1 units"
        await step(4, 30)
        assert ctx.get(dut.edge_period) == 20  # and recover on the next pair of edges

    simulate(bench)
