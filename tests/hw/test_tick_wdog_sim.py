"""Tick timer and watchdog alone in the Amaranth simulator, cycle by cycle against
plain-Python reference models of the rules in their docstrings, on random stimulus
(hypothesis): periods incl. below the floor, acks at any time incl. the tick's own
cycle; pets good and bad, arm/disarm requests, BITTEN clears, any timeout incl. 0."""

from __future__ import annotations

from amaranth.sim import Simulator
from hypothesis import given, settings
from hypothesis import strategies as st

from beearm.hw.regmap import TICK_PERIOD_MIN, WDOG_PET_MAGIC
from beearm.hw.tick import TickTimer
from beearm.hw.watchdog import Watchdog


@settings(max_examples=6, deadline=None)
@given(period=st.one_of(st.integers(0, TICK_PERIOD_MIN), st.integers(TICK_PERIOD_MIN, 700)),
       ack_delays=st.lists(st.integers(0, 900), min_size=3, max_size=3),
       irq_en=st.booleans())
def test_tick_timer_matches_model(period, ack_delays, irq_en):
    dut = TickTimer()
    sim = Simulator(dut)
    sim.add_clock(1e-6)
    P = max(period, TICK_PERIOD_MIN)
    errors = []

    async def bench(ctx):
        ctx.set(dut.period, period)
        ctx.set(dut.irq_enable, int(irq_en))
        ctx.set(dut.enable, 1)
        pending = 0
        prev_irq_expect = 0
        ticks = []
        acks = list(ack_delays)
        since = None
        for cyc in range(3 * P + 20):
            # The bank's PENDING flop and the firmware's ack, modelled here.
            ack = int(pending and since is not None and acks and since >= acks[0])
            ctx.set(dut.pending, pending)
            ctx.set(dut.ack, ack)
            tick = ctx.get(dut.tick)
            if ctx.get(dut.set_overrun) != int(tick and pending and not ack):
                errors.append(f"cycle {cyc}: overrun flag wrong")
            if ctx.get(dut.irq) != prev_irq_expect:
                errors.append(f"cycle {cyc}: irq {ctx.get(dut.irq)} != {prev_irq_expect}")
            prev_irq_expect = int(pending and irq_en)
            if tick:
                ticks.append(cyc)
            if ack:
                acks.pop(0)
                since = None
            pending = int((pending and not ack) or tick)
            if pending and since is None:
                since = 0
            elif since is not None:
                since += 1
            await ctx.tick()
        gaps = [b - a for a, b in zip(ticks, ticks[1:])]
        if not ticks or ticks[0] != P or any(g != P for g in gaps):
            errors.append(f"ticks at {ticks[:6]}, want every {P} from {P}")
        if ctx.get(dut.count) != len(ticks):
            errors.append(f"count {ctx.get(dut.count)} != {len(ticks)}")

    sim.add_testbench(bench)
    sim.run()
    assert not errors, errors[:5]


EVENTS = st.sampled_from(["none"] * 6 + ["pet", "badpet", "arm1", "arm0", "clear"])


@settings(max_examples=20, deadline=None)
@given(timeout=st.integers(0, 40), events=st.lists(EVENTS, min_size=50, max_size=300))
def test_watchdog_matches_model(timeout, events):
    dut = Watchdog()
    sim = Simulator(dut)
    sim.add_clock(1e-6)
    errors = []

    async def bench(ctx):
        ctx.set(dut.timeout, timeout)
        armed = count = bitten = 0
        for cyc, ev in enumerate(events):
            pet = ev in ("pet", "badpet")
            arm = ev in ("arm1", "arm0")
            ctx.set(dut.pet_stb, int(pet))
            ctx.set(dut.pet_data, WDOG_PET_MAGIC if ev == "pet" else WDOG_PET_MAGIC ^ (1 << (cyc % 32)))
            ctx.set(dut.arm_stb, int(arm))
            ctx.set(dut.arm_data, int(ev == "arm1"))
            ctx.set(dut.bitten, bitten)
            bite = int(armed and count >= timeout)
            got = (ctx.get(dut.armed), ctx.get(dut.count), ctx.get(dut.bite), ctx.get(dut.bad_pet),
                   ctx.get(dut.outputs_ok))
            want = (armed, count, bite, int(ev == "badpet"), int(armed and not bitten))
            if got != want:
                errors.append(f"cycle {cyc} ({ev}): got {got}, want {want}")
                break
            # Reference rules (hw/watchdog.py docstring).
            if bite:
                armed, count = 0, 0
            elif ev == "arm1" and not bitten and not armed:
                armed, count = 1, 0
            elif ev == "arm0":
                armed, count = 0, 0
            elif armed:
                count = 0 if ev == "pet" else count + 1
            # The bank's sticky BITTEN: set by a bite, cleared by firmware (set wins).
            bitten = int((bitten and ev != "clear") or bite)
            await ctx.tick()

    sim.add_testbench(bench)
    sim.run()
    assert not errors, errors


def test_watchdog_model_sees_bites_and_refusals():
    """The random test above is only worth something if bites happen: one fixed case."""
    dut = Watchdog()
    sim = Simulator(dut)
    sim.add_clock(1e-6)
    seen = {}

    async def bench(ctx):
        ctx.set(dut.timeout, 5)
        ctx.set(dut.arm_stb, 1)
        ctx.set(dut.arm_data, 1)
        await ctx.tick()
        ctx.set(dut.arm_stb, 0)
        for cyc in range(10):
            if ctx.get(dut.bite):
                seen["bite"] = cyc
            await ctx.tick()
        ctx.set(dut.bitten, 1)
        ctx.set(dut.arm_stb, 1)
        await ctx.tick()
        ctx.set(dut.arm_stb, 0)
        seen["refused"] = not ctx.get(dut.armed)

    sim.add_testbench(bench)
    sim.run()
    assert seen == {"bite": 5, "refused": True}
