"""Tick timer and coherent snapshot: the heartbeat of the control loop.

Timing (cycles of the core clock, 50 MHz => 20 ns):

* While ``enable`` is high a counter runs 0 .. P-1 and a one-cycle ``tick`` pulse is
  produced every P cycles, P = max(period, ``regmap.TICK_PERIOD_MIN``).  The first tick
  comes P cycles after ``enable`` rises.  A new period is taken at the next tick (or at
  enable), so a period write never produces a short or a doubled tick.  Default
  P = 50 000 (1 kHz); P = 5 000 is 10 kHz; the floor of 500 cycles is 100 kHz.
* Each tick: ``set_pending``; ``set_overrun`` too if PENDING was still set and is not
  being acknowledged in this same cycle (an ack racing the next tick is not an overrun).
  ``count`` (ticks since enable) increments.
* IRQ: ``irq = pending & irq_enable``, registered (a glitch-free level for the HPS GIC):
  it rises 1 cycle after the tick pulse's edge sets PENDING, i.e. in the cycle after
  the snapshot registers change, and falls 1 cycle after the ack clears PENDING.

:class:`Snapshot` latches a list of live values on ``latch`` with one ``m.If``: every
value is taken at the SAME clock edge by construction (the benches check it anyway).
"""


from amaranth import Const, Module, Mux, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from beearm.hw.regmap import TICK_PERIOD_MIN


class TickTimer(wiring.Component):
    enable: In(1)
    period: In(32)
    irq_enable: In(1)
    pending: In(1)       # PENDING as stored (bank W1C)
    ack: In(1)           # PENDING being cleared this cycle
    tick: Out(1)
    set_pending: Out(1)
    set_overrun: Out(1)
    count: Out(32)
    irq: Out(1)

    def elaborate(self, platform):
        m = Module()
        ctr = Signal(32)
        cur = Signal(32, init=TICK_PERIOD_MIN)  # period in force
        was_en = Signal()
        clamped = Signal(32)
        pmin = Const(TICK_PERIOD_MIN, 32)
        m.d.comb += clamped.eq(Mux(self.period < pmin, pmin, self.period))
        m.d.sync += was_en.eq(self.enable)
        end = Signal()
        m.d.comb += end.eq(ctr == (cur - 1)[:32])
        with m.If(~self.enable):
            m.d.sync += [ctr.eq(0), cur.eq(clamped)]
        with m.Elif(~was_en):
            m.d.sync += [ctr.eq(0), cur.eq(clamped), self.count.eq(0)]
        with m.Elif(end):
            m.d.sync += [ctr.eq(0), cur.eq(clamped), self.count.eq(self.count + 1)]
        with m.Else():
            m.d.sync += ctr.eq(ctr + 1)
        m.d.comb += [
            self.tick.eq(self.enable & was_en & end),
            self.set_pending.eq(self.tick),
            self.set_overrun.eq(self.tick & self.pending & ~self.ack),
        ]
        m.d.sync += self.irq.eq(self.pending & self.irq_enable)
        return m


class Snapshot(wiring.Component):
    """``n`` words latched together on ``latch``: ``d[i]`` in, ``q[i]`` out."""

    def __init__(self, n: int, width: int = 32):
        self.n = n
        super().__init__({"latch": In(1), "d": In(width).array(n), "q": Out(width).array(n)})

    def elaborate(self, platform):
        m = Module()
        with m.If(self.latch):
            m.d.sync += [self.q[i].eq(self.d[i]) for i in range(self.n)]
        return m
