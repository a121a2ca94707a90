"""cocotb bench of one PWM channel (hw/pwm.py) at its pins, on the shipped Verilog.

Measurement: a monitor samples pins A, B, EN on every falling clock edge (pins change
only on rising edges, or combinationally with force_off/arm), so widths and periods are
exact cycle counts.  The expected waveform is derived from the module's contract: the
registers are sampled at the last cycle of a period, pins follow two cycles later, pin A
is high for t ∈ [lo, hi) of each period (``beearm.hw.pwm.pulse_window``).
"""

from __future__ import annotations

import random

import cocotb
from cocotb.triggers import FallingEdge, RisingEdge, Timer
from tbutil import CLK_NS, param, record, reset, start_clock

from beearm.hw.pwm import Align, Mode, pulse_window

DUTY_BITS = 17


def set_duty(dut, value: int) -> None:
    dut.duty.value = value & ((1 << DUTY_BITS) - 1)


class Monitor:
    """Per-cycle samples of (A, B, EN) taken at falling edges, with their cycle index."""

    def __init__(self, dut):
        self.dut = dut
        self.samples: list[tuple[int, int, int]] = []
        self.cycle = 0
        self.task = cocotb.start_soon(self._run())

    async def _run(self):
        while True:
            await FallingEdge(self.dut.clk)
            d = self.dut
            self.samples.append((int(d.out_a.value), int(d.out_b.value), int(d.enable.value)))
            self.cycle += 1

    def stop(self):
        self.task.cancel()


def runs(bits: list[int], level: int = 1) -> list[tuple[int, int]]:
    """(start index, length) of every maximal run of ``level`` in ``bits``."""
    out, start = [], None
    for i, b in enumerate(bits):
        if b == level and start is None:
            start = i
        elif b != level and start is not None:
            out.append((start, i - start))
            start = None
    if start is not None:
        out.append((start, len(bits) - start))
    return out


async def setup(dut, **cfg):
    dut.arm.value = 0
    dut.hold.value = 0
    dut.force_off.value = 0
    dut.period.value = cfg.get("period", 2500)
    set_duty(dut, cfg.get("duty", 0))
    dut.mode.value = cfg.get("mode", 0)
    dut.align.value = cfg.get("align", 0)
    dut.deadtime.value = cfg.get("deadtime", 0)
    await reset(dut)
    await FallingEdge(dut.clk)


@cocotb.test()
async def safe_out_of_reset(dut):
    """All pins low from reset (even with a full duty programmed) until armed."""
    start_clock(dut.clk)
    await setup(dut, period=100, duty=100, mode=Mode.LAP)
    mon = Monitor(dut)
    for _ in range(300):
        await FallingEdge(dut.clk)
    mon.stop()
    assert all(s == (0, 0, 0) for s in mon.samples), "a pin moved before arm"
    assert int(dut.running.value) == 0


@cocotb.test()
async def period_duty_alignment_modes(dut):
    """Every mode × alignment at 20 kHz default and at random periods: period, width,
    pulse position, DIR/IN2/complement encodings, dead time."""
    start_clock(dut.clk)
    cases = [(2500, 1, Mode.PWM_DIR, Align.EDGE, 0), (2500, 2499, Mode.PWM_DIR, Align.CENTRE, 0),
             (2500, -1250, Mode.IN1_IN2, Align.CENTRE, 0)]
    for _ in range(param("cases", 6)):
        p = random.randint(8, 300)
        cases.append((p, random.randint(-p - 5, p + 5), random.choice(list(Mode)),
                      random.choice(list(Align)), random.randint(0, 7)))
    for period, duty, mode, align, dt in cases:
        await setup(dut, period=period, duty=duty, mode=mode, align=align, deadtime=dt)
        mon = Monitor(dut)
        dut.arm.value = 1
        n_periods = 3
        for _ in range(n_periods * period + 10):
            await FallingEdge(dut.clk)
        mon.stop()
        dut.arm.value = 0
        a = [s[0] for s in mon.samples]
        b = [s[1] for s in mon.samples]
        en = [s[2] for s in mon.samples]
        start = en.index(1)  # EN rises with the first cycle of the first period
        assert all(en[start:]), "EN dropped while armed"
        lo, hi, neg = pulse_window(period, duty, mode, align)
        what = f"P={period} duty={duty} mode={mode.name} align={align.name} dt={dt}"
        n = n_periods * period
        ideal = [int(lo <= t % period < hi) for t in range(n)]
        pa, pb = a[start:start + n], b[start:start + n]
        if mode == Mode.PWM_DIR:
            assert pa == ideal, f"pin A wrong: {what}"
            assert set(pb) == {int(neg)}, f"DIR wrong: {what}"
        elif mode == Mode.IN1_IN2:
            assert pa == ([0] * n if neg else ideal), f"IN1 wrong: {what}"
            assert pb == (ideal if neg else [0] * n), f"IN2 wrong: {what}"
        else:
            # dead time = on-delay of dt cycles on each pin's raw level (raw B = not A);
            # before the first period both raw levels are 0.
            def on_delay(raw):
                return [int(all(i - j >= 0 and raw[i - j] for j in range(dt + 1))) for i in range(n)]

            assert pa == on_delay(ideal), f"LAP pin A wrong: {what}"
            assert pb == on_delay([1 - x for x in ideal]), f"LAP pin B wrong: {what}"
            assert not any(x and y for x, y in zip(pa, pb)), f"shoot-through: {what}"
        if period == 2500:
            record(f"period_ns_{mode.name}_{align.name}", period * CLK_NS)
        await RisingEdge(dut.clk)


@cocotb.test()
async def glitch_free_updates(dut):
    """Random duty (and period, sign) writes at random sub-cycle times, some right at the
    boundary: every pulse at the pins is exactly one programmed width at the position
    its period's sampled value dictates — no runt, no stretched pulse, ever."""
    start_clock(dut.clk)
    align = random.choice(list(Align))
    mode = random.choice([Mode.PWM_DIR, Mode.IN1_IN2])
    p0 = random.randint(20, 120)
    await setup(dut, period=p0, duty=p0 // 2, mode=mode, align=align)
    mon = Monitor(dut)
    writes: list[tuple[int, int, int]] = []  # (cycle index of the write, period, duty)
    cur_p, cur_d = p0, p0 // 2
    dut.arm.value = 1
    arm_cycle = mon.cycle
    n_cycles = param("cycles", 20000)
    while mon.cycle < arm_cycle + n_cycles:
        # random wait: 1 cycle .. 2 periods, then a random point inside the clock period
        for _ in range(random.randint(1, 2 * cur_p)):
            await FallingEdge(dut.clk)
        # any instant of the clock period except on the rising edge (F + CLK_NS/2)
        delay = random.choice([x for x in range(1, CLK_NS) if x != CLK_NS // 2])
        await Timer(delay, "ns")
        if random.random() < 0.15:
            cur_p = random.randint(20, 120)
            dut.period.value = cur_p
        cur_d = random.choice([random.randint(1, cur_p - 1), -random.randint(1, cur_p - 1)])
        set_duty(dut, cur_d)
        # mon.cycle = j + 1 after falling edge F_j; a write before the next rising edge is
        # taken by that edge (cycle j + 1 in value_at's terms), one after it by the next
        writes.append((mon.cycle + (0 if delay < CLK_NS // 2 else 1), cur_p, cur_d))
    await FallingEdge(dut.clk)
    mon.stop()

    def value_at(cycle_idx):
        """(P, duty) held in the registers at the rising edge after sample ``cycle_idx``."""
        p, d = p0, p0 // 2
        for c, wp, wd in writes:
            if c <= cycle_idx:
                p, d = wp, wd
            else:
                break
        return p, d

    a = [s[0] for s in mon.samples]
    b = [s[1] for s in mon.samples]
    en = [s[2] for s in mon.samples]
    start = en.index(1)
    # Walk the periods: period k shows from sample s on; its values were sampled at the
    # rising edge before sample s - 1 (registered pins: one edge to load the period
    # registers, one to register the pins), i.e. writes recorded at cycle <= s - 1.
    s, k, widths = start, 0, set()
    checked = 0
    while True:
        p, d = value_at(s - 1)
        if s + p > len(a):
            break
        lo, hi, neg = pulse_window(p, d, mode, align)
        ideal = [int(lo <= t < hi) for t in range(p)]
        seg_a, seg_b = a[s:s + p], b[s:s + p]
        if mode == Mode.PWM_DIR:
            ok = seg_a == ideal and set(seg_b) == {int(neg)}
        else:
            ok = seg_a == ([0] * p if neg else ideal) and seg_b == (ideal if neg else [0] * p)
        assert ok, (f"period {k} at sample {s}: P={p} duty={d} {mode.name}/{align.name} wrong at "
                    f"the pins: A runs {runs(seg_a)}, B runs {runs(seg_b)}, want [{lo},{hi}); "
                    f"p0={p0}, writes {[w for w in writes if w[0] <= s + p][-4:]}")
        widths.add(hi - lo)
        s += p
        k += 1
        checked += 1
    # And the plain statement: every high pulse on either pin has a programmed width.
    programmed = {min(abs(d), p) for _, p, d in writes} | {p0 // 2}
    for pin in (a, b) if mode == Mode.IN1_IN2 else (a,):
        for st, n in runs(pin[start:]):
            if st + start + n < len(a):
                assert n in programmed, f"runt/stretched pulse of {n} cycles"
    assert checked > 50 and len(writes) > 50, (checked, len(writes))
    record("glitch_free_periods_checked", checked)
    record("glitch_free_writes", len(writes))


@cocotb.test()
async def force_off_and_disarm(dut):
    """force_off drops A, B and EN in the same instant (no clock edge needed), keeps them
    low, and the channel restarts with a full period afterwards; same for arm."""
    start_clock(dut.clk)
    await setup(dut, period=200, duty=150, mode=Mode.PWM_DIR, align=Align.EDGE)
    set_duty(dut, -150)
    dut.arm.value = 1
    for trial in range(param("trials", 8)):
        for _ in range(random.randint(5, 400)):
            await FallingEdge(dut.clk)
        await Timer(random.randint(1, CLK_NS - 1), "ns")
        sig = dut.force_off if trial % 2 == 0 else dut.arm
        sig.value = 1 if sig is dut.force_off else 0
        await Timer(1, "ns")  # well inside the same clock cycle
        assert (int(dut.out_a.value), int(dut.out_b.value), int(dut.enable.value)) == (0, 0, 0), \
            f"pins not off 1 ns after {'force_off' if sig is dut.force_off else 'disarm'}"
        mon = Monitor(dut)
        for _ in range(random.randint(3, 300)):
            await FallingEdge(dut.clk)
        assert all(x == (0, 0, 0) for x in mon.samples), "pins moved while forced off"
        mon.stop()
        mon = Monitor(dut)
        sig.value = 0 if sig is dut.force_off else 1
        for _ in range(450):
            await FallingEdge(dut.clk)
        mon.stop()
        a = [x[0] for x in mon.samples]
        en = [x[2] for x in mon.samples]
        start = en.index(1)
        assert a[start:start + 150] == [1] * 150 and a[start + 150] == 0, "first period after re-arm not full"
        assert all(x[1] for x in mon.samples[start:]), "DIR missing after re-arm"


@cocotb.test()
async def bad_config_is_safe(dut):
    """Armed with period < 2 or mode 3: pins stay low, cfg_error is set; a good
    configuration then starts cleanly."""
    start_clock(dut.clk)
    for period, mode in ((0, 0), (1, 1), (100, 3)):
        await setup(dut, period=period, duty=50, mode=mode)
        mon = Monitor(dut)
        dut.arm.value = 1
        for _ in range(300):
            await FallingEdge(dut.clk)
        mon.stop()
        assert all(x == (0, 0, 0) for x in mon.samples), f"pins moved with P={period} mode={mode}"
        assert int(dut.cfg_error.value) == 1
        dut.period.value = 100
        dut.mode.value = 0
        for _ in range(5):
            await FallingEdge(dut.clk)
        assert int(dut.cfg_error.value) == 0 and int(dut.enable.value) == 1
        dut.arm.value = 0


@cocotb.test(skip=param("resolution", 0) == 0)
async def measure_resolution(dut):
    """Bench only (BEEARM_RESOLUTION=1): at the periods in BEEARM_PERIODS (comma list)
    measure, at pin A, the period and the widths for duty 1, 2 and P - 1 in both
    alignments — the smallest width step is the resolution."""
    start_clock(dut.clk)
    periods = param("periods", cast=lambda s: [int(x) for x in s.split(",")])
    out = {}
    for p in periods:
        for align in Align:
            got = {}
            for duty in (1, 2, p - 1):
                await setup(dut, period=p, duty=duty, mode=Mode.PWM_DIR, align=align)
                mon = Monitor(dut)
                dut.arm.value = 1
                for _ in range(3 * p + 5):
                    await FallingEdge(dut.clk)
                mon.stop()
                dut.arm.value = 0
                a = [s[0] for s in mon.samples]
                r = runs(a)
                widths = {n for _, n in r[:-1]}
                starts = [s for s, _ in r]
                got[duty] = {"widths": sorted(widths),
                             "periods": sorted({y - x for x, y in zip(starts, starts[1:])})}
            out[f"{p}_{align.name}"] = got
    record("resolution", out)
