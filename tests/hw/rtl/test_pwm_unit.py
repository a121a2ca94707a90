"""PWM channel in Amaranth's simulator against an executable statement of its spec.

The model below is the module docstring of hw/pwm.py written as a per-cycle Python
state machine (period counter, sampling at the boundary, registered pins, on-delay for
dead time, combinational force_off).  Hypothesis drives random configurations, random
register updates at random cycles, hold, arm and force_off; every pin is compared on
every cycle.  Pin-level measurements on the shipped Verilog are in test_pwm_rtl.py.
"""

from __future__ import annotations

import random

from amaranth.sim import Simulator
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beearm.hw.pwm import MIN_PERIOD, Align, Mode, PWMChannel, pulse_window, resolution_bits


class Model:
    def __init__(self):
        self.running = False
        self.t = 0
        self.cfg = None  # (P, lo, hi, mode, neg, dt)
        self.reg = [0, 0, 0]
        self.cnt = [0, 0]
        self.cfg_error = 0

    def step(self, i):
        """Pins seen in this cycle (a, b, en), then advance one clock."""
        go = i["arm"] and not i["force_off"]
        pins = tuple(r & go for r in self.reg)
        # raw outputs from the state at this cycle
        if self.running:
            P, lo, hi, mode, neg, dt = self.cfg
            pulse = lo <= self.t < hi
            if mode == Mode.PWM_DIR:
                raw = [pulse, neg]
            elif mode == Mode.LAP:
                raw = [pulse, not pulse]
            else:
                raw = [pulse and not neg, pulse and neg]
        else:
            dt = self.cfg[5] if self.cfg else 0
            raw = [False, False]
        new_reg = [int(raw[k] and self.cnt[k] >= dt and go) for k in range(2)]
        new_reg.append(int(self.running and go))
        for k in range(2):
            self.cnt[k] = 0 if not raw[k] else (self.cnt[k] + 1 if self.cnt[k] < dt else self.cnt[k])
        self.reg = new_reg
        boundary = (not self.running) or self.t == self.cfg[0] - 1
        if not go:
            self.running, self.t = False, 0
        elif boundary and not i["hold"]:
            P, mode = i["period"], i["mode"]
            valid = P >= MIN_PERIOD and mode != 3
            self.t = 0
            self.running = valid
            self.cfg_error = int(not valid)
            if valid:
                lo, hi, neg = pulse_window(P, i["duty"], mode, i["align"])
                self.cfg = (P, lo, hi, mode, neg, i["deadtime"] if mode == Mode.LAP else 0)
            else:
                self.cfg = (max(P, 1), 0, 0, mode, False, self.cfg[5] if self.cfg else 0)
        elif boundary:
            self.t = 0
        else:
            self.t += 1
        return pins


def run_against_model(seq):
    dut = PWMChannel(period_bits=8, deadtime_bits=4)
    sim = Simulator(dut)
    sim.add_clock(1e-6)
    mismatches = []

    async def bench(ctx):
        model = Model()
        for n, i in enumerate(seq):
            for k in ("period", "duty", "mode", "align", "deadtime", "arm", "hold", "force_off"):
                ctx.set(getattr(dut, k), i[k])
            got = (ctx.get(dut.out_a), ctx.get(dut.out_b), ctx.get(dut.enable))
            want = model.step(i)
            if got != want and len(mismatches) < 5:
                mismatches.append((n, i, got, want))
            await ctx.tick()

    sim.add_testbench(bench)
    sim.run()
    assert not mismatches, mismatches


@st.composite
def stimulus(draw):
    rnd = random.Random(draw(st.integers(0, 2**32)))
    n = draw(st.integers(100, 600))
    cur = dict(period=rnd.randint(2, 40), duty=0, mode=rnd.choice([0, 1, 2]), align=rnd.randint(0, 1),
               deadtime=rnd.randint(0, 5), arm=0, hold=0, force_off=0)
    seq = []
    p_change = draw(st.sampled_from([0.02, 0.1, 0.3]))
    for c in range(n):
        if c == 5:
            cur["arm"] = 1
        if rnd.random() < p_change:
            k = rnd.choice(["duty", "duty", "duty", "period", "mode", "align", "hold", "force_off", "arm", "deadtime"])
            if k == "duty":
                cur["duty"] = rnd.randint(-cur["period"] - 3, cur["period"] + 3)
            elif k == "period":
                cur["period"] = rnd.choice([0, 1, 2, 3]) if rnd.random() < 0.1 else rnd.randint(2, 40)
            elif k == "mode":
                cur["mode"] = rnd.choice([0, 1, 2, 2, 1, 0, 3])
            elif k == "deadtime":
                cur["deadtime"] = rnd.randint(0, 6)
            elif k in ("hold", "force_off", "arm"):
                cur[k] ^= 1 if (k != "arm" or rnd.random() < 0.3) else 0
            else:
                cur[k] ^= 1
        seq.append(dict(cur))
    return seq


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(stimulus())
def test_pins_match_spec_model(seq):
    run_against_model(seq)


def test_reset_state_is_inactive():
    """From reset, with every input at its worst (duty full, mode valid), nothing moves
    until arm; force_off drops all pins in the very cycle it rises."""
    dut = PWMChannel()
    sim = Simulator(dut)
    sim.add_clock(1e-6)

    async def bench(ctx):
        ctx.set(dut.duty, 2000)
        for _ in range(50):
            assert (ctx.get(dut.out_a), ctx.get(dut.out_b), ctx.get(dut.enable)) == (0, 0, 0)
            await ctx.tick()
        ctx.set(dut.arm, 1)
        for _ in range(10):
            await ctx.tick()
        assert ctx.get(dut.enable) == 1 and ctx.get(dut.out_a) == 1
        ctx.set(dut.force_off, 1)
        assert (ctx.get(dut.out_a), ctx.get(dut.out_b), ctx.get(dut.enable)) == (0, 0, 0)

    sim.add_testbench(bench)
    sim.run()


def test_window_math():
    assert pulse_window(2500, 1250, Mode.PWM_DIR, Align.EDGE) == (0, 1250, False)
    assert pulse_window(2500, -1250, Mode.PWM_DIR, Align.CENTRE) == (625, 1875, True)
    assert pulse_window(2500, 0, Mode.LAP, Align.EDGE) == (0, 1250, False)
    assert pulse_window(2500, 9999, Mode.IN1_IN2, Align.CENTRE) == (0, 2500, False)
    assert resolution_bits(20e3) > 11.0
