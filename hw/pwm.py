"""PWM channel for one H-bridge drive (Amaranth 0.5), double-buffered, safe by default.

Math, units, limits
-------------------
Clock f_clk = 50 MHz (CLOCK_50).  All times are in clock cycles (20 ns).

* Period P (``period``, unsigned, ``period_bits`` = 16): the PWM period is P cycles in
  *both* alignments, f_pwm = f_clk / P.  Default P = 2500 → 20 kHz.  Valid 2 ≤ P ≤ 65535
  (763 Hz .. 25 MHz); P < 2 is a configuration error (see *Safe state*).
* Duty (``duty``, signed two's complement, ``period_bits`` + 1 = 17 bits): full scale is
  ±P in every mode (+P = 100 % forward, −P = 100 % reverse); |duty| > P is clamped to P.
  The pulse width D (cycles of pin-A high per period) is
    - PWM+DIR and IN1/IN2: D = min(|duty|, P)                  (2P+1 states over ±100 %)
    - locked antiphase:    D = (P + clamp(duty, −P, P)) >> 1   (P+1 states: one step of D
      moves the mean bridge voltage by 2/P of the supply — inherent to antiphase)
* Resolution: one clock of pulse width, i.e. log2(P) bits: 11.29 bits at 20 kHz,
  ≥ 11 bits for every f_pwm ≤ 24.4 kHz (P ≥ 2048).
* Alignment (``align``): EDGE (0) — pin A high for t ∈ [0, D) of the period counter
  t = 0..P−1; CENTRE (1) — high for t ∈ [lo, lo + D) with lo = (P − D) >> 1.
  How centre alignment keeps ≥ 11 bits: a classic up/down (triangle) counter makes each
  count worth two clocks of pulse width, which halves the resolution (20 kHz centre-
  aligned from 50 MHz = 1250 counts = 10.3 bits).  Here the counter still runs up only,
  and the centred window [lo, lo + D) is computed once per period, so the width keeps
  1-clock resolution; the cost is that for odd P − D the pulse centre sits half a clock
  (10 ns) before the period's centre, which no bridge or motor can see.
* Dead time (``deadtime``, cycles, ``deadtime_bits`` = 8, locked antiphase only): each
  of the complementary pins A, B rises ``deadtime`` cycles after its raw edge (on-delay),
  so both are low for ``deadtime`` cycles around every transition.  Each high pulse is
  shortened by ``deadtime``; a raw pulse not longer than ``deadtime`` never appears (no
  runt).  Ignored in the other modes (one pin is static or low there).

Double buffering: ``period``, ``duty``, ``mode``, ``align`` and ``deadtime`` are inputs
(the register bank's registers are the buffer); they are sampled only at a period
boundary (the last cycle of a period, or when the channel starts), so every period has
exactly one programmed P and every pulse exactly one programmed width — no runt or
stretched pulses on updates.  While ``hold`` is 1 nothing is sampled (the active
configuration continues), so firmware can change several registers atomically.

Output modes and pins (all pins active-high; invert in the top level for a bridge that
needs active-low inputs):

=================  ======================  ======================  =========  ========
mode (``mode``)    pin A (``out_a``)       pin B (``out_b``)       ``enable``  inactive
=================  ======================  ======================  =========  ========
0 PWM_DIR          PWM, width D            DIR: 1 = duty < 0       1 running  A=B=EN=0
1 LAP (antiphase)  PWM, width D            NOT A (with dead time)  1 running  A=B=EN=0
2 IN1_IN2          PWM if duty > 0 else 0  PWM if duty < 0 else 0  1 running  A=B=EN=0
3 (reserved)       configuration error → inactive
=================  ======================  ======================  =========  ========

IN1/IN2 is drive/coast (fast decay) on bridges like the DRV8833/L298 (both low = coast).
DIR changes only at a period boundary, together with the duty it belongs to.

Safe state: every pin is low (A = B = EN = 0) from reset (the registers' power-up values
are 0 too) until ``arm`` is 1; ``force_off`` (the watchdog bite) forces all three pins
low in the same cycle, combinationally, and stops the channel.  Dropping ``arm`` does the
same.  A pulse cut short that way is the only runt the design produces, by intent.  When
armed with an invalid configuration (P < 2 or mode 3) the channel stays inactive and
``cfg_error`` is 1 (it reflects the last configuration sampled).  Re-arming (or
releasing ``force_off`` while armed) starts a full new period with freshly sampled
registers.  Latency: pins follow the configuration 2 cycles after the boundary cycle
(registered outputs, glitch-free pins).
"""

from __future__ import annotations

import enum as _enum
import math

from amaranth import Module, Mux, Signal, signed
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

CLK_HZ = 50_000_000
DEFAULT_PERIOD = 2500  # 20 kHz at 50 MHz
MIN_PERIOD = 2
PERIOD_BITS = 16
DEADTIME_BITS = 8


class Mode(_enum.IntEnum):
    PWM_DIR = 0
    LAP = 1
    IN1_IN2 = 2


class Align(_enum.IntEnum):
    EDGE = 0
    CENTRE = 1


def resolution_bits(f_pwm_hz: float, clk_hz: int = CLK_HZ) -> float:
    """Duty resolution in bits at PWM frequency ``f_pwm_hz`` (either alignment)."""

    return math.log2(clk_hz / f_pwm_hz)


def pulse_window(period: int, duty: int, mode: int, align: int) -> tuple[int, int, bool]:
    """(lo, hi, negative) of pin A's raw pulse t ∈ [lo, hi) for one period (the math above,
    in Python: used by tests, benches and docs)."""
    if mode == Mode.LAP:
        d = max(-period, min(period, duty))
        width = (period + d) >> 1
        neg = False
    else:
        width = min(abs(duty), period)
        neg = duty < 0
    lo = (period - width) >> 1 if align == Align.CENTRE else 0
    return lo, lo + width, neg


class PWMChannel(wiring.Component):
    """One drive: pins ``out_a``, ``out_b``, ``enable``; see the module docstring."""

    def __init__(self, period_bits: int = PERIOD_BITS, deadtime_bits: int = DEADTIME_BITS):
        if not 2 <= period_bits <= 24:
            raise ValueError(f"period_bits must be 2..24, got {period_bits}")
        self.period_bits = period_bits
        self.deadtime_bits = deadtime_bits
        super().__init__({
            "period": In(period_bits, init=min(DEFAULT_PERIOD, 2**period_bits - 1)),
            "duty": In(signed(period_bits + 1)),
            "mode": In(2),
            "align": In(1),
            "deadtime": In(deadtime_bits),
            "arm": In(1),
            "hold": In(1),
            "force_off": In(1),
            "out_a": Out(1),
            "out_b": Out(1),
            "enable": Out(1),
            "running": Out(1),
            "cfg_error": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        pb = self.period_bits

        go = Signal()
        m.d.comb += go.eq(self.arm & ~self.force_off)

        # -- next configuration, from the (buffer) inputs -----------------------------
        p_in = self.period
        d_in = self.duty
        valid = Signal()
        m.d.comb += valid.eq((p_in >= MIN_PERIOD) & (self.mode != 3))
        # (intermediates are expressions, not named signals: no dangling debug aliases
        # in the Verilog for the lint to flag)
        mag = Mux(d_in < 0, -d_in, d_in)
        d_clamped = Signal(signed(pb + 1))
        m.d.comb += d_clamped.eq(Mux(d_in > p_in, p_in, Mux(d_in < -p_in, -p_in, d_in)))
        width = Signal(pb)
        with m.If(self.mode == Mode.LAP):
            m.d.comb += width.eq((p_in + d_clamped).as_unsigned() >> 1)
        with m.Else():
            m.d.comb += width.eq(Mux(mag > p_in, p_in, mag))
        lo_next = Mux(self.align, (p_in - width) >> 1, 0)

        # -- active configuration (taken at the boundary) -----------------------------
        t = Signal(pb)
        act_p = Signal(pb)
        lo = Signal(pb)
        hi = Signal(pb + 1)
        act_mode = Signal(2)
        act_neg = Signal()
        act_dt = Signal(self.deadtime_bits)
        running = self.running
        cfg_error = self.cfg_error

        boundary = Signal()
        m.d.comb += boundary.eq(~running | (t == act_p - 1))

        with m.If(~go):
            m.d.sync += [running.eq(0), t.eq(0)]
        with m.Elif(boundary & ~self.hold):
            m.d.sync += [
                t.eq(0),
                running.eq(valid),
                cfg_error.eq(~valid),
                act_p.eq(p_in),
                lo.eq(lo_next),
                hi.eq(lo_next + width),
                act_mode.eq(self.mode),
                act_neg.eq((d_in < 0) & (self.mode != Mode.LAP)),
                act_dt.eq(Mux(self.mode == Mode.LAP, self.deadtime, 0)),
            ]
        with m.Elif(boundary):
            m.d.sync += t.eq(0)
        with m.Else():
            m.d.sync += t.eq(t + 1)

        # -- pins ----------------------------------------------------------------------
        pulse = Signal()
        m.d.comb += pulse.eq(running & (t >= lo) & (t < hi))
        raw_a, raw_b = Signal(), Signal()
        with m.Switch(act_mode):
            with m.Case(Mode.PWM_DIR):
                m.d.comb += [raw_a.eq(pulse), raw_b.eq(running & act_neg)]
            with m.Case(Mode.LAP):
                m.d.comb += [raw_a.eq(pulse), raw_b.eq(running & ~pulse)]
            with m.Case(Mode.IN1_IN2):
                m.d.comb += [raw_a.eq(pulse & ~act_neg), raw_b.eq(pulse & act_neg)]

        # On-delay (dead time): a pin rises only after its raw level has been high for
        # act_dt cycles; cnt counts consecutive raw-high cycles, saturating at act_dt.
        reg_a, reg_b, reg_en = Signal(), Signal(), Signal()
        for raw, reg in ((raw_a, reg_a), (raw_b, reg_b)):
            cnt = Signal(self.deadtime_bits)
            with m.If(~raw):
                m.d.sync += cnt.eq(0)
            with m.Elif(cnt < act_dt):
                m.d.sync += cnt.eq(cnt + 1)
            m.d.sync += reg.eq(raw & (cnt >= act_dt) & go)
        m.d.sync += reg_en.eq(running & go)

        m.d.comb += [
            self.out_a.eq(reg_a & go),
            self.out_b.eq(reg_b & go),
            self.enable.eq(reg_en & go),
        ]
        return m


if __name__ == "__main__":  # print the Verilog that ships
    import argparse

    from beearm.hw.verilog import to_text

    argparse.ArgumentParser(prog="python -m beearm.hw.pwm",
                            description="Print the PWM channel's Verilog (beearm_pwm).").parse_args()
    print(to_text(PWMChannel(), "beearm_pwm"))
