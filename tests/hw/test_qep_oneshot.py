"""QEPn_INDEX_CTRL.ONESHOT (homing) in Amaranth's simulator, cycle by cycle against a
small Python reference model of the documented semantics (hw/qep.py, "One-shot";
hw/bank.py, ``hw_clr``; docs/regmap.md).

The DUT is one register bank (map with one encoder) and one QEPChannel wired by the
core's own ``connect_qep``, driven at the AXI4-Lite port and the encoder pins.  The model:

* an index event acts when LATCH or CLEAR is set, using INDEX_CTRL as it was *before*
  the clock edge: LATCH copies the count before the edge to INDEX_COUNT, CLEAR makes the
  count 0 after it;
* an acting event with ONESHOT set clears LATCH, CLEAR and ONESHOT at that same edge;
* a bus write performed at that edge wins, bit by bit, where its strobes cover the bit.

Every cycle the stored INDEX_CTRL bits are compared with the model, and after every edge
INDEX_COUNT and COUNT.  A/B walk forward all the time, so the count never repeats and a
latch or clear that should not have happened shows.  Index events must come exactly
``K`` cycles after each rising Z edge (one event per pulse) — the latency in hw/qep.py
(count changes on the (4 + L·S + φ)-th edge after a pin change; the event is the cycle
before that edge; L = 0, S = 1 here) — which is what lets the bench place bus writes in
the very cycle of an event.
"""

from __future__ import annotations

from amaranth import Elaboratable, Module, Signal
from amaranth.sim import Simulator
from hypothesis import given, settings
from hypothesis import strategies as st

from beearm.hw import regmap
from beearm.hw.bank import RegisterBank
from beearm.hw.core import connect_qep
from beearm.hw.qep import QEPChannel

RM = regmap.build_map(1, 1)
CTRL = RM["QEP0_INDEX_CTRL"]
STATUS = RM["QEP0_STATUS"]
LATCH, CLEAR, ONESHOT = (CTRL.field(n).mask for n in ("LATCH", "CLEAR", "ONESHOT"))
ALL = LATCH | CLEAR | ONESHOT
K = 3            # Z pin change (set before cycle t) -> index_event in cycle t + K
AB_EVERY = 4     # one forward quadrature step every AB_EVERY cycles (>= 2: unfiltered limit)
GRAY = [(0, 0), (1, 0), (1, 1), (0, 1)]


def s32(v: int) -> int:
    v &= 0xFFFFFFFF
    return v - (1 << 32) if v >> 31 else v


def byte_mask(strb: int) -> int:
    return sum(0xFF << (8 * i) for i in range(4) if strb >> i & 1)


def model_step(ctrl: int, event: bool, write: tuple[int, int] | None):
    """(next INDEX_CTRL, latched?, cleared?) for one clock edge."""
    latch = bool(event and ctrl & LATCH)
    clear = bool(event and ctrl & CLEAR)
    nxt = ctrl
    if (latch or clear) and ctrl & ONESHOT:
        nxt &= ~ALL
    if write is not None:
        data, strb = write
        wm = byte_mask(strb) & ALL
        nxt = (nxt & ~wm) | (data & wm)
    return nxt, latch, clear


class _Top(Elaboratable):
    def __init__(self):
        self.bank = RegisterBank(RM)
        self.q = QEPChannel()

    def elaborate(self, platform):
        m = Module()
        m.submodules.bank = self.bank
        m.submodules.qep = self.q
        timebase = Signal(32)
        m.d.sync += timebase.eq(timebase + 1)
        connect_qep(m, self.bank, 0, self.q, timebase)
        return m


def run(pulses, writes, n_tail=12):
    """Simulate Z pulses ``pulses`` = [(gap_low, high)] (cycles, from cycle 20 on) and
    bus writes ``writes`` = {cycle performed: (data, strb)} against the model.

    Returns the trace: a list of per-cycle dicts (ctrl, event, write, latched, cleared).
    """
    top = _Top()
    b, q = top.bank, top.q
    ic = b["QEP0_INDEX_CTRL"]
    rises, t = [], 20
    z_at = {}
    for low, high in pulses:
        t += low
        rises.append(t)
        for k in range(high):
            z_at[t + k] = 1
        t += high
    n_cycles = max([t, *writes]) + K + n_tail
    present = {w - 1: wv for w, wv in writes.items()}  # AW+W together one cycle earlier
    assert all(w >= 2 for w in writes) and all(b2 - a >= 2 for a, b2 in zip(sorted(writes), sorted(writes)[1:])), \
        "writes need >= 2 cycles between them (one AXI write per 2 clocks at best)"
    trace = []
    failures = []
    sim = Simulator(top)
    sim.add_clock(1e-6)

    async def bench(ctx):
        ctrl = CTRL.reset
        ctx.set(b.s_axi_bready, 1)
        ctx.set(b.s_axi_awaddr, CTRL.offset)
        pos = 0
        prev_bvalid = 0
        for cyc in range(n_cycles):
            if cyc >= 10 and cyc % AB_EVERY == 0:
                pos += 1
            ctx.set(q.a, GRAY[pos % 4][0])
            ctx.set(q.b, GRAY[pos % 4][1])
            ctx.set(q.z, z_at.get(cyc, 0))
            if cyc in present:
                data, strb = present[cyc]
                ctx.set(b.s_axi_wdata, data)
                ctx.set(b.s_axi_wstrb, strb)
            ctx.set(b.s_axi_awvalid, int(cyc in present))
            ctx.set(b.s_axi_wvalid, int(cyc in present))
            if cyc in present:
                assert ctx.get(b.s_axi_awready) and ctx.get(b.s_axi_wready)
            bvalid = ctx.get(b.s_axi_bvalid)
            # a write performed in cycle c shows as B valid from c + 1
            if bvalid and not prev_bvalid and cyc - 1 not in writes:
                failures.append(f"cycle {cyc}: a write was performed at {cyc - 1}, not scheduled")
            if cyc - 1 in writes and not (bvalid and not prev_bvalid):
                failures.append(f"cycle {cyc}: the write scheduled at {cyc - 1} was not performed then")
            prev_bvalid = bvalid
            got = sum(ctx.get(ic.f(n)) << CTRL.field(n).lsb for n in ("LATCH", "CLEAR", "ONESHOT"))
            if got != ctrl:
                failures.append(f"cycle {cyc}: INDEX_CTRL {got:#x}, model {ctrl:#x}")
                break
            event = bool(ctx.get(q.index_event))
            want_event = any(cyc == r + K for r in rises)
            if event != want_event:
                failures.append(f"cycle {cyc}: index_event {event}, expected {want_event} "
                                f"(Z rises at {rises}, K = {K})")
                break
            count0, icount0 = s32(ctx.get(q.count)), s32(ctx.get(q.index_count))
            w = writes.get(cyc)
            nxt, latched, cleared = model_step(ctrl, event, w)
            trace.append(dict(cycle=cyc, ctrl=ctrl, event=event, write=w, latched=latched,
                              cleared=cleared, count=count0))
            await ctx.tick()
            count1, icount1 = s32(ctx.get(q.count)), s32(ctx.get(q.index_count))
            if icount1 != (count0 if latched else icount0):
                failures.append(f"cycle {cyc}: INDEX_COUNT {icount1}, expected "
                                f"{count0 if latched else icount0} (latch {latched})")
                break
            if cleared and count1 != 0:
                failures.append(f"cycle {cyc}: count {count1} after an acting CLEAR")
                break
            if not cleared and count1 not in (count0, count0 + 1):
                failures.append(f"cycle {cyc}: count {count0} -> {count1} with no CLEAR acting")
                break
            ctrl = nxt
        # and over the bus: INDEX_CTRL reads what the model says, STATUS.INDEX is set
        ctx.set(b.s_axi_awvalid, 0)
        ctx.set(b.s_axi_wvalid, 0)
        await ctx.tick().repeat(3)
        for reg, want in ((CTRL, ctrl), (STATUS, None)):
            ctx.set(b.s_axi_araddr, reg.offset)
            ctx.set(b.s_axi_arvalid, 1)
            ctx.set(b.s_axi_rready, 1)
            await ctx.tick()
            ctx.set(b.s_axi_arvalid, 0)
            rd = ctx.get(b.s_axi_rdata)
            if want is not None and rd != want:
                failures.append(f"bus read of INDEX_CTRL {rd:#x}, model {want:#x}")
            if want is None and pulses and not rd & STATUS.field("INDEX").mask:
                failures.append("STATUS.INDEX not set after index pulses")
            await ctx.tick()

    sim.add_testbench(bench)
    sim.run()
    assert not failures, failures
    return trace


def events(trace):
    return [r for r in trace if r["event"]]


# -- random index trains, settings and writes (some in the very cycle of an event) --------

@st.composite
def scenario(draw):
    pulses = draw(st.lists(st.tuples(st.integers(1, 25), st.integers(1, 4)), min_size=3, max_size=8))
    rises, t = [], 20
    for low, high in pulses:
        t += low
        rises.append(t)
        t += high
    end = t + K + 4
    # first write arms: random LATCH/CLEAR/ONESHOT (ONESHOT more often), all bytes strobed
    first = draw(st.integers(0, 7)) | (ONESHOT if draw(st.booleans()) else 0)
    writes = {5: (first | draw(st.integers(0, 2**32 - 1)) & ~0xFF, 0xF)}
    for _ in range(draw(st.integers(0, 6))):
        if draw(st.booleans()):   # aimed at an event cycle, or next to it
            at = draw(st.sampled_from(rises)) + K + draw(st.integers(-2, 2))
        else:
            at = draw(st.integers(8, end))
        if all(abs(at - w) >= 2 for w in writes) and at >= 8:
            writes[at] = (draw(st.integers(0, 2**32 - 1)), draw(st.integers(0, 15)))
    return pulses, writes


@settings(max_examples=40, deadline=None)
@given(scenario())
def test_oneshot_matches_model(sc):
    pulses, writes = sc
    trace = run(pulses, writes)
    assert len(events(trace)) == len(pulses)


# -- the cases that matter, pinned ----------------------------------------------------------

TRAIN = [(12, 2), (9, 1), (15, 3), (6, 2), (11, 1)]   # 5 pulses
EV = []  # event cycles of TRAIN
_t = 20
for _low, _high in TRAIN:
    _t += _low
    EV.append(_t + K)
    _t += _high


def test_homing_exactly_one_index_acts():
    """Armed ONESHOT|LATCH|CLEAR, five index pulses with no software in between: only the
    first latches and clears; the enables read 0 from the cycle after it."""
    tr = run(TRAIN, {5: (ONESHOT | LATCH | CLEAR, 0xF)})
    ev = events(tr)
    assert [r["latched"] for r in ev] == [True, False, False, False, False]
    assert [r["cleared"] for r in ev] == [True, False, False, False, False]
    after = [r["ctrl"] for r in tr if r["cycle"] > EV[0]]
    assert after and set(after) == {0}
    assert ev[0]["count"] > 0  # the latched count is a real position, not the reset 0


def test_without_oneshot_every_index_acts():
    tr = run(TRAIN, {5: (LATCH | CLEAR, 0xF)})
    assert [r["latched"] and r["cleared"] for r in events(tr)] == [True] * 5
    assert tr[-1]["ctrl"] == LATCH | CLEAR


def test_oneshot_without_enables_waits():
    """ONESHOT alone: the index does nothing and ONESHOT stays armed; LATCH written later
    makes the next index act (and disarm)."""
    tr = run(TRAIN, {5: (ONESHOT, 0xF), EV[1] + 3: (ONESHOT | LATCH, 0x1)})
    ev = events(tr)
    assert [r["latched"] for r in ev] == [False, False, True, False, False]
    assert not any(r["cleared"] for r in ev)
    assert tr[-1]["ctrl"] == 0


def test_write_in_the_event_cycle_wins():
    """Bus writes performed at the very edge of an acting one-shot event."""
    # re-arm in that cycle: the event acts with the old enables (latch + clear), the
    # register takes the written ONESHOT|LATCH, so the next index latches once more
    tr = run(TRAIN, {5: (ONESHOT | LATCH | CLEAR, 0xF), EV[0]: (ONESHOT | LATCH, 0x1)})
    ev = events(tr)
    assert [(r["latched"], r["cleared"]) for r in ev] == \
        [(True, True), (True, False), (False, False), (False, False), (False, False)]
    assert ev[0]["write"] is not None
    # disarm (write 0) in that cycle: the event still acts, the register reads 0
    tr = run(TRAIN, {5: (ONESHOT | CLEAR, 0xF), EV[0]: (0, 0xF)})
    assert [r["cleared"] for r in events(tr)] == [True, False, False, False, False]
    # a write there whose strobes miss byte 0 changes nothing: the hardware clear applies
    tr = run(TRAIN, {5: (ONESHOT | LATCH, 0xF), EV[0]: (0xFFFFFFFF, 0xE)})
    assert [r["latched"] for r in events(tr)] == [True, False, False, False, False]
    assert tr[-1]["ctrl"] == 0


def test_arming_write_in_an_event_cycle_arms_the_next():
    """Arming at the edge of an index: that index sees the old (disarmed) enables and
    does not act; the next one does, once."""
    tr = run(TRAIN, {EV[1]: (ONESHOT | LATCH | CLEAR, 0xF)})
    ev = events(tr)
    assert [r["latched"] for r in ev] == [False, False, True, False, False]
    assert tr[-1]["ctrl"] == 0


def test_model_is_not_vacuous():
    """The model itself distinguishes the semantics the tests rely on."""
    assert model_step(ONESHOT | LATCH, True, None) == (0, True, False)
    assert model_step(LATCH, True, None) == (LATCH, True, False)
    assert model_step(ONESHOT, True, None) == (ONESHOT, False, False)
    assert model_step(ONESHOT | CLEAR, True, (ONESHOT | LATCH, 0x1)) == (ONESHOT | LATCH, False, True)
    assert model_step(ONESHOT | CLEAR, True, (ALL, 0x2)) == (0, False, True)
    assert model_step(0, False, (0xF8 | LATCH, 0x1)) == (LATCH, False, False)


def test_map_declares_the_hardware_clear():
    """Only RW fields of volatile, bank-stored registers may be hardware-cleared, and the
    map's JSON says which ones are."""
    import pytest

    with pytest.raises(ValueError):
        regmap.Field("X", 0, 1, "W1C", hw_clear=True)
    with pytest.raises(ValueError):
        regmap.Register("R", 0x0, "not volatile", (regmap.Field("X", 0, 1, "RW", hw_clear=True),))
    fields = {f["name"]: f["hw_clear"] for f in CTRL.to_dict()["fields"]}
    assert fields == {"LATCH": True, "CLEAR": True, "ONESHOT": True}
    assert CTRL.volatile and (regmap.VERSION_MAJOR, regmap.VERSION_MINOR) == (1, 2)
    assert not any(f.hw_clear for r in RM.registers if r is not CTRL and r.base_name != "INDEX_CTRL"
                   for f in r.fields)
