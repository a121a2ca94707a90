"""cocotb bench of one quadrature encoder channel (hw/qep.py) at its pins.

Stimulus is asynchronous: pin edges land at random picosecond instants relative to the
50 MHz clock.  The truth is the stimulus itself (the encoder's real position); the bench
compares ``count`` with it.  Filter settings (S = DIV+1 clocks per sample, L+1 equal
samples per level) and the documented limits come from beearm.hw.qep.
"""

from __future__ import annotations

import random

import cocotb
from cocotb.triggers import FallingEdge, Timer
from tbutil import CLK_NS, param, record, reset, start_clock

from beearm.hw.qep import min_edge_interval

PS = 1000 * CLK_NS  # one clock in ps
GRAY = [(0, 0), (1, 0), (1, 1), (0, 1)]  # forward (A leads B) sequence of (A, B)


def s32(v: int) -> int:
    v &= 0xFFFFFFFF
    return v - (1 << 32) if v & 0x80000000 else v


class Encoder:
    """The encoder: its true position and its pins."""

    def __init__(self, dut, pos: int = 0):
        self.dut = dut
        self.pos = pos
        self.apply()

    def apply(self):
        a, b = GRAY[self.pos % 4]
        self.dut.a.value = a
        self.dut.b.value = b

    def step(self, d: int):
        self.pos += d
        self.apply()


class Timebase:
    """Free-running timebase input: the cycle number, changed at falling edges."""

    def __init__(self, dut):
        self.dut = dut
        self.n = 0
        dut.timebase.value = 0
        self.task = cocotb.start_soon(self._run())

    async def _run(self):
        while True:
            await FallingEdge(self.dut.clk)
            self.n = (self.n + 1) & 0xFFFFFFFF
            self.dut.timebase.value = self.n


async def setup(dut, div=0, length=0, a=0, b=0, z=0):
    dut.a.value = a
    dut.b.value = b
    dut.z.value = z
    dut.filter_div.value = div
    dut.filter_len.value = length
    for name in ("latch_on_index", "clear_on_index", "oneshot", "index_clear", "error_clear", "load"):
        getattr(dut, name).value = 0
    dut.load_value.value = 0
    await reset(dut)
    for _ in range(5):
        await FallingEdge(dut.clk)


def count(dut) -> int:
    return s32(int(dut.count.value))


async def strobe(dut, sig, value=None):
    await FallingEdge(dut.clk)
    if value is not None:
        dut.load_value.value = value & 0xFFFFFFFF
    sig.value = 1
    await FallingEdge(dut.clk)
    sig.value = 0


async def settle(dut, div, length):
    """Wait out the input latency (synchroniser + filter + decoder) and then some."""
    for _ in range(min_edge_interval(div, length) + 2 * (div + 1) + 6):
        await FallingEdge(dut.clk)


async def random_walk(dut, enc, n_edges, te_ps, jitter=1.0, p_rev=0.3):
    """``n_edges`` edges, successive edges ≥ ``te_ps`` apart (up to (1+jitter)·te_ps),
    at random sub-clock phases; direction reverses with probability ``p_rev``."""
    d = random.choice((1, -1))
    await Timer(random.randint(1, PS - 1), "ps")
    for _ in range(n_edges):
        if random.random() < p_rev:
            d = -d
        enc.step(d)
        await Timer(int(te_ps * (1 + jitter * random.random())) if jitter else te_ps, "ps")


FILTERS = [(0, 0), (0, 3), (1, 1), (4, 3), (2, 15)]


@cocotb.test()
async def counts_at_max_edge_rate(dut):
    """Random quadrature walks (reversals included) at the documented maximum edge rate
    for several filter settings: count equals the true position, no error."""
    start_clock(dut.clk)
    Timebase(dut)
    n = param("edges", 300)
    for div, length in FILTERS:
        await setup(dut, div, length)
        enc = Encoder(dut)
        te = min_edge_interval(div, length) * PS
        # half at exactly the limit, half with random extra spacing
        await random_walk(dut, enc, n // 2, te, jitter=0)
        await random_walk(dut, enc, n // 2, te, jitter=1.0)
        await settle(dut, div, length)
        assert int(dut.error.value) == 0, f"false quadrature error, filter {div}/{length}"
        assert count(dut) == enc.pos, f"count {count(dut)} != position {enc.pos}, filter {div}/{length}"


@cocotb.test()
async def glitches(dut):
    """Pulses shorter than L·S − 1 clocks on A, B, Z (and on A and B together) change
    nothing; pulses of at least (L+1)·S + 1 clocks are counted (A) / seen (Z)."""
    start_clock(dut.clk)
    Timebase(dut)
    for div, length in [(0, 3), (1, 2), (3, 5), (0, 15)]:
        await setup(dut, div, length)
        enc = Encoder(dut)
        s = div + 1
        # In simulation sampling is exact (no metastability), so every pulse shorter
        # than L·S clocks covers at most L samples and must be rejected; half the trials
        # sit in the last clock below that bound (silicon keeps 1 clock of margin).
        short_max = length * s * PS - 1
        for trial in range(param("glitches", 16)):
            pins = random.choice([(dut.a,), (dut.b,), (dut.z,), (dut.a, dut.b)])
            c0 = count(dut)
            # (never exactly on a rising edge: that instant is a race by definition)
            await Timer(random.choice([random.randint(1, PS // 2 - 1), random.randint(PS // 2 + 1, PS - 1)]), "ps")
            for p in pins:
                p.value = 1 - int(p.value)
            lo = max(1, short_max - PS) if trial % 2 else 1
            await Timer(random.randint(lo, short_max), "ps")
            for p in pins:
                p.value = 1 - int(p.value)
            await settle(dut, div, length)
            assert count(dut) == c0, f"glitch counted: filter {div}/{length}"
            assert int(dut.error.value) == 0 and int(dut.index_seen.value) == 0, \
                f"glitch flagged: filter {div}/{length}"
        # long pulses pass: A toggles out and back, Z pulses
        long_ps = (min_edge_interval(div, length)) * PS
        for d in (1, -1):
            c0 = count(dut)
            seen = []

            async def watch():
                while True:
                    await FallingEdge(dut.clk)
                    seen.append(count(dut))

            w = cocotb.start_soon(watch())
            await Timer(random.randint(1, PS - 1), "ps")
            enc.step(d)
            await Timer(long_ps + random.randint(0, PS), "ps")
            enc.step(-d)
            await settle(dut, div, length)
            w.cancel()
            assert c0 + d in seen, f"long pulse not counted: filter {div}/{length}"
            assert count(dut) == c0 and int(dut.error.value) == 0
        dut.z.value = 1
        await Timer(long_ps + random.randint(0, PS), "ps")
        dut.z.value = 0
        await settle(dut, div, length)
        assert int(dut.index_seen.value) == 1, f"index pulse not seen: filter {div}/{length}"
        assert int(dut.error.value) == 0


@cocotb.test()
async def illegal_transitions(dut):
    """Both phases changing in one sample sets the sticky error without counting;
    error_clear clears it; a legal walk afterwards counts again."""
    start_clock(dut.clk)
    Timebase(dut)
    for div, length in [(0, 0), (2, 1)]:
        await setup(dut, div, length)
        enc = Encoder(dut)
        for _ in range(param("illegal", 6)):
            await random_walk(dut, enc, 10, min_edge_interval(div, length) * PS)
            await settle(dut, div, length)
            c0 = count(dut)
            assert int(dut.error.value) == 0
            # jump two Gray steps at once: both pins change at the same instant
            await Timer(random.randint(1, PS - 1), "ps")
            enc.pos += 2 * random.choice((1, -1))
            enc.apply()
            await settle(dut, div, length)
            assert int(dut.error.value) == 1, "illegal transition not flagged"
            assert count(dut) == c0, "illegal transition counted"
            await strobe(dut, dut.load, enc.pos)
            await strobe(dut, dut.error_clear)
            await FallingEdge(dut.clk)
            assert int(dut.error.value) == 0, "error_clear did not clear"
            # sticky: stays set through legal motion until cleared
        await random_walk(dut, enc, 20, min_edge_interval(div, length) * PS)
        await settle(dut, div, length)
        assert count(dut) == enc.pos


@cocotb.test()
async def index_latch_and_clear(dut):
    start_clock(dut.clk)
    Timebase(dut)
    div, length = 1, 1
    await setup(dut, div, length)
    enc = Encoder(dut)
    te = min_edge_interval(div, length) * PS
    pulse = te + PS

    async def index_pulse():
        events = 0
        dut.z.value = 1
        for _ in range(-(-pulse // PS)):
            await FallingEdge(dut.clk)  # index_event is sampled once per clock
            events += int(dut.index_event.value)
        dut.z.value = 0
        for _ in range(4 * min_edge_interval(div, length)):
            await FallingEdge(dut.clk)
            events += int(dut.index_event.value)
        return events

    # latch on index: INDEX_COUNT = position at the pulse; count untouched
    dut.latch_on_index.value = 1
    for _ in range(3):
        await random_walk(dut, enc, random.randint(5, 40), te)
        await settle(dut, div, length)
        assert await index_pulse() == 1, "index_event must be one strobe per pulse"
        assert s32(int(dut.index_count.value)) == enc.pos
        assert count(dut) == enc.pos and int(dut.index_seen.value) == 1
        await strobe(dut, dut.index_clear)
        assert int(dut.index_seen.value) == 0
    dut.latch_on_index.value = 0
    held = s32(int(dut.index_count.value))
    await random_walk(dut, enc, 7, te)
    await settle(dut, div, length)
    await index_pulse()
    assert s32(int(dut.index_count.value)) == held, "latched without latch_on_index"
    # clear on index: position 0 at the pulse, counting continues from there
    dut.clear_on_index.value = 1
    await random_walk(dut, enc, 25, te)
    await settle(dut, div, length)
    await index_pulse()
    dut.clear_on_index.value = 0
    assert count(dut) == 0
    home = enc.pos
    await random_walk(dut, enc, 30, te)
    await settle(dut, div, length)
    assert count(dut) == enc.pos - home


@cocotb.test()
async def index_disarm_strobe(dut):
    """One-shot at the channel's pins (the bank clears the enables, tests/hw/rtl/tb_bank.py):
    ``index_disarm`` is high exactly in the cycle of an index event that acts while
    ``oneshot`` is set, for LATCH, CLEAR or both; never with oneshot alone or without it."""
    start_clock(dut.clk)
    Timebase(dut)
    await setup(dut, 0, 1)
    cases = [(1, 1, 0, 1), (1, 0, 1, 1), (1, 1, 1, 1), (1, 0, 0, 0), (0, 1, 1, 0)]
    for oneshot, latch, clear, want in cases * 2:
        dut.oneshot.value, dut.latch_on_index.value, dut.clear_on_index.value = oneshot, latch, clear
        await Timer(random.randint(1, PS - 1), "ps")
        dut.z.value = 1
        events = disarms = 0
        for k in range(30):
            if k == 5:
                dut.z.value = 0
            await FallingEdge(dut.clk)
            ev, dis = int(dut.index_event.value), int(dut.index_disarm.value)
            assert dis <= ev, "index_disarm outside an index event"
            events += ev
            disarms += dis
        assert (events, disarms) == (1, want), (oneshot, latch, clear, events, disarms)


@cocotb.test()
async def index_direction(dut):
    """An index gated like the co-simulated encoder's (Z high while the position is on the
    index, so its edge coincides with the A/B edge entering it) crossed moving up and
    moving down, at random sub-clock phases and for two filters: INDEX_COUNT is the count
    before the edge (index - 1 up, index + 1 down), ``index_dir`` the crossing's direction,
    so index = index_count + (index_dir ? -1 : +1) both ways.  A pulse with no coincident
    edge takes the last counted edge's direction."""
    start_clock(dut.clk)
    Timebase(dut)
    for div, length in ((0, 0), (1, 1)):
        await setup(dut, div, length)
        dut.latch_on_index.value = 1
        index = 8
        enc = Encoder(dut, 0)
        te = min_edge_interval(div, length) * PS

        def put():
            enc.apply()
            dut.z.value = int(enc.pos == index)

        for start, d in ((0, 1), (16, -1), (3, 1), (13, -1)):
            # jump to start (pins and a load; Z stays low: start is off the index)
            dut.z.value = 0
            enc.pos = start
            put()
            await settle(dut, div, length)
            await strobe(dut, dut.load, enc.pos)
            await strobe(dut, dut.error_clear)
            await Timer(random.randint(1, PS - 1), "ps")
            await settle(dut, div, length)
            assert count(dut) == enc.pos
            while enc.pos != index + 2 * d:
                enc.pos += d
                put()
                await Timer(te + random.randint(0, PS), "ps")
            await settle(dut, div, length)
            assert count(dut) == enc.pos and int(dut.index_seen.value) == 1
            latched, down = s32(int(dut.index_count.value)), int(dut.index_dir.value)
            assert (latched, down) == (index - d, int(d < 0)), (div, length, start, d, latched, down)
            assert latched + (-1 if down else 1) == index
            await strobe(dut, dut.index_clear)
        # a pulse with no coincident edge: the last counted edge's direction (down here)
        enc.pos -= 1
        put()
        await settle(dut, div, length)
        dut.z.value = 1
        await settle(dut, div, length)
        dut.z.value = 0
        await settle(dut, div, length)
        assert s32(int(dut.index_count.value)) == enc.pos and int(dut.index_dir.value) == 1


@cocotb.test()
async def wraps_at_2_pow_31(dut):
    """Preload near ±2^31 with the load port and count across: two's complement wrap."""
    start_clock(dut.clk)
    Timebase(dut)
    await setup(dut)
    enc = Encoder(dut)
    te = min_edge_interval(0, 0) * PS * 2
    for start, d in ((2**31 - 3, 1), (-(2**31) + 2, -1)):
        await strobe(dut, dut.load, start)
        await FallingEdge(dut.clk)
        assert count(dut) == start
        seen = []
        for _ in range(6):
            enc.step(d)
            await Timer(te, "ps")
            await settle(dut, 0, 0)
            seen.append(count(dut))
        want = [s32(start + d * (k + 1)) for k in range(6)]
        assert seen == want, (seen, want)
        for _ in range(6):
            enc.step(-d)
            await Timer(te, "ps")
        await settle(dut, 0, 0)
        assert count(dut) == start


@cocotb.test()
async def edge_timestamps(dut):
    """edge_time/edge_period against the timebase: with S = 1 and edges at clock-aligned
    instants the period is the exact spacing and the latency is constant; with S > 1 and
    random phases the period is within S - 1 clocks.  Direction flags follow the walk."""
    start_clock(dut.clk)
    tb = Timebase(dut)
    await setup(dut, 0, 2)
    enc = Encoder(dut)
    assert int(dut.edge_period.value) == 2**32 - 1, "period must read 'no edge yet' (saturated)"
    lat = set()
    last_n, last_d = None, None
    for k in range(param("stamps", 40)):
        gap = random.randint(min_edge_interval(0, 2), 200)
        for _ in range(gap):
            await FallingEdge(dut.clk)
        await Timer(3, "ns")
        d = random.choice((1, -1))
        enc.step(d)
        n = tb.n
        await settle(dut, 0, 2)
        lat.add((int(dut.edge_time.value) - n) & 0xFFFFFFFF)
        if last_n is not None:
            assert int(dut.edge_period.value) == n - last_n, (int(dut.edge_period.value), n - last_n)
            assert int(dut.same_dir.value) == int(d == last_d)
        assert int(dut.dir.value) == int(d < 0)
        last_n, last_d = n, d
    # n is the timebase seen by the first rising edge after the pin change (edge 1);
    # the count register loads on edge 4 + L (hw/qep.py, Latency), L = 2 here
    assert lat == {3 + 2}, f"edge latency {lat} clocks, documented 3 + L = 5"
    record("edge_latency_clocks_L2_S1", lat.pop())
    # S > 1, asynchronous phases
    div = 3
    await setup(dut, div, 1)
    enc = Encoder(dut)
    prev = None
    for k in range(20):
        for _ in range(random.randint(min_edge_interval(div, 1), 300)):
            await FallingEdge(dut.clk)
        await Timer(random.randint(1, PS - 1), "ps")
        enc.step(1)
        n = tb.n
        await settle(dut, div, 1)
        if prev is not None:
            err = int(dut.edge_period.value) - (n - prev)
            assert abs(err) <= div + 1, f"period error {err} clocks with S={div + 1}"
        prev = n


@cocotb.test()
async def primed_after_reset(dut):
    """Pins already high (any Gray state) at reset: no count, no error."""
    start_clock(dut.clk)
    Timebase(dut)
    for a, b in ((1, 1), (1, 0), (0, 1)):
        await setup(dut, 0, 0, a=a, b=b, z=1)
        assert count(dut) == 0 and int(dut.error.value) == 0 and int(dut.index_seen.value) == 0


@cocotb.test(skip=param("sweep", 0) == 0)
async def max_rate_sweep(dut):
    """Bench only (BEEARM_SWEEP=1): per filter setting and motion kind, the smallest
    uniform edge spacing, in whole clocks scanned down from the documented limit, such
    that it and every larger spacing counted ``walks`` walks of ``edges`` edges exactly,
    with no error.  Motion kinds: monotone (no reversals: every edge must be counted, a
    lost one leaves the count behind or raises the error) and random walk (reversal
    probability 0.5; the filter may legitimately absorb a dither shorter than itself)."""
    start_clock(dut.clk)
    dut.timebase.value = 0  # timestamps play no part here
    n = param("edges", 200)
    walks = param("walks", 2)

    async def passes(div, length, te_ns, p_rev):
        await setup(dut, div, length)
        enc = Encoder(dut)
        await random_walk(dut, enc, n, te_ns * 1000, jitter=0, p_rev=p_rev)
        await settle(dut, div, length)
        return count(dut) == enc.pos and int(dut.error.value) == 0

    out = {}
    for div, length in [(0, 0), (0, 3), (1, 1), (3, 0), (4, 3), (2, 15)]:
        doc_clk = min_edge_interval(div, length)
        res = {"doc_ns": doc_clk * CLK_NS}
        for kind, p_rev in (("monotone", 0.0), ("random", 0.5)):
            best = None
            for te in range(doc_clk, 0, -1):
                ok = True
                for _ in range(walks):
                    ok = ok and await passes(div, length, te * CLK_NS, p_rev)
                if not ok:
                    break
                best = te
            res[kind] = {"min_ns": None if best is None else best * CLK_NS,
                         "fails_ns": None if best == 1 else (best or doc_clk + 1) * CLK_NS - CLK_NS}
        out[f"{div}/{length}"] = res
    record("sweep", out)
