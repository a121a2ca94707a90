"""cocotb benches of the shipped core (beearm_core): AXI4-Lite bank, tick timer and
snapshot, watchdog — driven through cocotbext-axi's AxiLiteMaster with random pause
generators on all five channels, every access checked by the scoreboard
(``regmodel.BankModel``, built from hw/regmap.py, not from the Amaranth code).

Sampling convention: monitors sample on the falling edge (half a cycle after the edge
where the design registers); ``Cycles.n`` counts falling edges since reset, so "k
cycles later" below is exact.  Latencies asserted here are the ones documented in
hw/tick.py, hw/watchdog.py and hw/bank.py.
"""

from __future__ import annotations

import random

import cocotb
from cocotb.triggers import ClockCycles, FallingEdge
from cocotbext.axi import AxiLiteBus, AxiLiteMaster
from regmodel import SLVERR, BankModel
from tbutil import record, reset, start_clock

from beearm.hw import regmap

RM = regmap.MAP
A = {r.name: r.offset for r in RM.registers}
NP, NQ = RM.n_pwm, RM.n_qep


def sig(dut, name):
    return int(getattr(dut, name).value)


def pause(p: float):
    while True:
        yield random.random() < p


class Cycles:
    """Falling-edge counter plus a log of events the monitors see."""

    def __init__(self, dut):
        self.dut = dut
        self.n = 0
        self.aw, self.w, self.b_rise, self.irq_rise, self.irq_fall = [], [], [], [], []
        self.b_stall = self.r_stall = 0
        self.en_fall = []
        self.irq_cursor = 0
        cocotb.start_soon(self._run())

    def skip_irqs(self):
        self.irq_cursor = len(self.irq_rise)

    async def _run(self):
        d = self.dut
        prev_b = prev_irq = 0
        prev_en = 0
        while True:
            await FallingEdge(d.clk)
            self.n += 1
            if sig(d, "s_axi_awvalid") and sig(d, "s_axi_awready"):
                self.aw.append(self.n)
            if sig(d, "s_axi_wvalid") and sig(d, "s_axi_wready"):
                self.w.append(self.n)
            b = sig(d, "s_axi_bvalid")
            if b and not prev_b:
                self.b_rise.append(self.n)
            if b and not sig(d, "s_axi_bready"):
                self.b_stall += 1
            if sig(d, "s_axi_rvalid") and not sig(d, "s_axi_rready"):
                self.r_stall += 1
            prev_b = b
            irq = sig(d, "irq")
            if irq and not prev_irq:
                self.irq_rise.append(self.n)
            if prev_irq and not irq:
                self.irq_fall.append(self.n)
            prev_irq = irq
            en = sig(d, "drv_en")
            if prev_en and not en:
                self.en_fall.append(self.n)
            prev_en = en


class Bus:
    """AxiLiteMaster + scoreboard: every read and write is checked against the model."""

    def __init__(self, dut):
        self.dut = dut
        self.axi = AxiLiteMaster(AxiLiteBus.from_prefix(dut, "s_axi"), dut.clk, dut.rst,
                                 reset_active_level=True)
        self.model = BankModel(RM)
        self.checks = {}   # register name -> predicate(value) for values the model can't know
        self.n_checked = 0

    def pauses(self, aw=0.0, w=0.0, b=0.0, ar=0.0, r=0.0):
        wi, ri = self.axi.write_if, self.axi.read_if
        for ch, p in ((wi.aw_channel, aw), (wi.w_channel, w), (wi.b_channel, b),
                      (ri.ar_channel, ar), (ri.r_channel, r)):
            if p:
                ch.set_pause_generator(pause(p))
            else:
                # Killing a generator mid-pause leaves the channel paused: release it.
                ch.clear_pause_generator()
                ch.pause = False

    async def write(self, addr: int, value: int, nbytes: int = 4):
        exp = self.model.write(addr, value, nbytes)
        res = await self.axi.write(addr, (value & ((1 << 8 * nbytes) - 1)).to_bytes(nbytes, "little"))
        assert int(res.resp) == exp, f"write {addr:#x}={value:#x}/{nbytes}: resp {int(res.resp)} != {exp}"
        self.n_checked += 1
        return int(res.resp)

    async def read(self, addr: int) -> int:
        res = await self.axi.read(addr & ~3, 4)
        val = int.from_bytes(res.data, "little")
        self.check_read(addr, int(res.resp), val)
        return val

    def check_read(self, addr, resp, val):
        exp_resp, exp_val = self.model.expect_read(addr)
        r = self.model.reg(addr)
        assert resp == exp_resp, f"read {addr:#x}: resp {resp} != {exp_resp}"
        if r is not None and r.name in self.checks:
            assert self.checks[r.name](val), f"read {r.name}: {val:#x} fails its check"
        else:
            assert val == exp_val, f"read {addr:#x} ({r.name if r else 'unmapped'}): {val:#010x} != {exp_val:#010x}"
        self.n_checked += 1


async def setup(dut):
    start_clock(dut.clk)
    for n in ("enc_a", "enc_b", "enc_z"):
        getattr(dut, n).value = 0
    bus = Bus(dut)
    await reset(dut, 5)
    cyc = Cycles(dut)
    await ClockCycles(dut.clk, 2)
    # TIMEBASE is the only register that moves in the quiet state: check it is counting.
    last = {"tb": None}

    def tb_ok(v):
        ok = last["tb"] is None or 0 < ((v - last["tb"]) & 0xFFFFFFFF) < 100_000
        last["tb"] = v
        return ok

    bus.checks["TIMEBASE"] = tb_ok
    return bus, cyc


QUIET_SKIP = {"CONTROL", "TICK_CONTROL"}  # writes that start hardware activity
# Registers whose value a write to the key register changes (so no read may race it).
EFFECTS = {"WDOG_PET": {"WDOG_STATUS"}, **{f"QEP{c}_LOAD": {f"QEP{c}_COUNT"} for c in range(NQ)}}


def model_effects(model):
    def pet(m, w):
        if w != regmap.WDOG_PET_MAGIC:
            m.hw_flag("WDOG_STATUS", "BAD_PET")
    model.on_write["WDOG_PET"] = pet
    for c in range(NQ):
        model.on_write[f"QEP{c}_LOAD"] = (lambda c: lambda m, w: m.hw.__setitem__(f"QEP{c}_COUNT", w))(c)


@cocotb.test()
async def reset_values(dut):
    """Every register reads its documented reset value (ID, VERSION, CAPABILITY, ...)."""
    bus, _ = await setup(dut)
    for r in RM.registers:
        await bus.read(r.offset)
    assert await bus.read(A["ID"]) == regmap.ID_MAGIC
    assert sig(dut, "drv_a") == sig(dut, "drv_b") == sig(dut, "drv_en") == 0
    assert sig(dut, "irq") == 0


def random_access(rng: random.Random):
    """One random access: (kind, addr, value, nbytes), unmapped offsets included."""
    if rng.random() < 0.1:
        addr = rng.randrange(0, regmap.SPAN, 4)
    else:
        r = rng.choice(RM.registers)
        while r.name in QUIET_SKIP:
            r = rng.choice(RM.registers)
        addr = r.offset
    if rng.random() < 0.5:
        return "r", addr, 0, 4
    lane = rng.randrange(4)
    nbytes = rng.randint(1, 4 - lane)
    return "w", addr + lane, rng.getrandbits(32), nbytes


@cocotb.test()
async def random_traffic_scoreboard(dut):
    """Random reads/writes (all sizes and byte lanes, unmapped offsets, W1C, WO, RO)
    under random back-pressure on AW/W/B/AR/R; reads and writes overlap in flight."""
    bus, cyc = await setup(dut)
    model_effects(bus.model)
    rng = random.Random(random.getrandbits(32))
    patterns = [dict(aw=0.8), dict(w=0.8), dict(aw=0.3, w=0.3, b=0.6, ar=0.3, r=0.6),
                dict(), dict(b=0.9, r=0.9), dict(aw=0.5, w=0.5, b=0.5, ar=0.5, r=0.5)]
    for pat in patterns:
        bus.pauses(**pat)
        for _ in range(12):
            ops = [random_access(rng) for _ in range(rng.randint(1, 6))]
            # Writes go in order (one AXI write queue); reads in flight at the same time
            # only touch registers that no write of this batch touches.
            written = {a & ~3 for k, a, _, _ in ops if k == "w"}
            for a in list(written):
                r = RM.by_offset.get(a)
                written |= {A[n] for n in EFFECTS.get(r.name if r else "", ())}
            pending_w, pending_r = [], []
            for kind, addr, val, n in ops:
                if kind == "w":
                    exp = bus.model.write(addr, val, n)
                    data = (val & ((1 << 8 * n) - 1)).to_bytes(n, "little")
                    pending_w.append((addr, exp, cocotb.start_soon(bus.axi.write(addr, data))))
                elif addr & ~3 not in written:
                    pending_r.append((addr, cocotb.start_soon(bus.axi.read(addr, 4))))
            for addr, exp, t in pending_w:
                res = await t
                assert int(res.resp) == exp, f"write {addr:#x}: resp {int(res.resp)} != {exp}"
                bus.n_checked += 1
            for addr, t in pending_r:
                res = await t
                bus.check_read(addr, int(res.resp), int.from_bytes(res.data, "little"))
            # Read-after-write: every register written in this batch reads back now.
            for a in sorted(written):
                await bus.read(a)
    bus.pauses()
    # The random patterns must actually have produced each AW/W ordering and stalls.
    n = min(len(cyc.aw), len(cyc.w))
    order = {"aw_first": 0, "together": 0, "w_first": 0}
    for a, w in zip(cyc.aw[:n], cyc.w[:n]):
        order["aw_first" if a < w else "w_first" if w < a else "together"] += 1
    assert len(cyc.aw) == len(cyc.w) == len(cyc.b_rise), (len(cyc.aw), len(cyc.w), len(cyc.b_rise))
    assert all(v >= 3 for v in order.values()), order
    assert cyc.b_stall > 10 and cyc.r_stall > 10, (cyc.b_stall, cyc.r_stall)
    record("bank_accesses_checked", bus.n_checked)
    record("aw_w_order", order)


@cocotb.test()
async def wstrb_and_w1c(dut):
    """Byte strobes on SCRATCH; W1C only clears strobed 1s; WO reads 0; RO write SLVERR."""
    bus, _ = await setup(dut)
    await bus.write(A["SCRATCH"], 0x11223344)
    for lane in range(4):
        await bus.write(A["SCRATCH"] + lane, 0xA0 + lane, 1)
        await bus.read(A["SCRATCH"])
    await bus.write(A["SCRATCH"] + 2, 0xBEEF, 2)
    assert await bus.read(A["SCRATCH"]) == 0xBEEFA1A0
    # A wrong cookie is no pet but sets the sticky BAD_PET flag (hardware set).
    await bus.write(A["WDOG_PET"], 0x12345678)
    bus.model.hw_flag("WDOG_STATUS", "BAD_PET")
    await bus.read(A["WDOG_STATUS"])
    await bus.write(A["WDOG_STATUS"] + 1, 0xFF, 1)   # 1s outside byte 0: no clear
    await bus.write(A["WDOG_STATUS"], 0x0, 4)        # 0s: no clear
    assert await bus.read(A["WDOG_STATUS"]) & 2
    await bus.write(A["WDOG_STATUS"], 0x2, 1)        # 1 in a strobed byte: clears
    assert await bus.read(A["WDOG_STATUS"]) == 0
    assert await bus.write(A["ID"], 0) == SLVERR
    assert await bus.write(A["TIMEBASE"] + 1, 0, 1) == SLVERR
    assert await bus.write(0xFFC, 0) == SLVERR
    await bus.read(0xFFC)
    await bus.read(A["QEP0_LOAD"])


async def wait_irq(dut, cyc, timeout):
    """Cycle of the next IRQ rising edge not consumed yet (waits up to ``timeout``)."""
    for _ in range(timeout):
        if len(cyc.irq_rise) > cyc.irq_cursor:
            cyc.irq_cursor += 1
            return cyc.irq_rise[cyc.irq_cursor - 1]
        await FallingEdge(dut.clk)
    raise AssertionError("no IRQ")


@cocotb.test()
async def tick_irq_timing_and_overrun(dut):
    bus, cyc = await setup(dut)
    P = 600
    await bus.write(A["TICK_PERIOD"], P)
    bus.checks.update({n: (lambda v: True) for n in ("TICK_COUNT", "SNAP_TIMEBASE", "SNAP_SEQ",
                                                     "STATUS")})
    await bus.write(A["TICK_CONTROL"], 0b11)
    snaps, seqs = [], []
    acks = []
    for k in range(6):
        await wait_irq(dut, cyc, 2 * P)
        seq = await bus.read(A["SNAP_SEQ"])
        assert seq == await bus.read(A["TICK_COUNT"]) == k + 1, (seq, k)
        snaps.append(await bus.read(A["SNAP_TIMEBASE"]))
        seqs.append(seq)
        if k == 3:
            await bus.write(A["TICK_PERIOD"], 800)   # in force from the next tick on
        bus.model.hw_flag("TICK_STATUS", "PENDING")
        assert await bus.read(A["TICK_STATUS"]) == 1
        nb = len(cyc.b_rise)
        await bus.write(A["TICK_STATUS"], 1)
        acks.append(cyc.b_rise[nb])
        await FallingEdge(dut.clk)
        await FallingEdge(dut.clk)
        assert sig(dut, "irq") == 0
    rises = cyc.irq_rise[-6:]
    iv = [b - a for a, b in zip(rises, rises[1:])]
    assert iv == [P, P, P, P, 800], iv
    assert [b - a for a, b in zip(snaps, snaps[1:])] == iv
    assert len({r - s for r, s in zip(rises, snaps)}) == 1, "snapshot not at a fixed offset from the IRQ"
    falls = cyc.irq_fall[-6:]
    assert [f - a for f, a in zip(falls, acks)] == [1] * 6, (falls, acks)
    # Overrun: no ack for more than a period: IRQ stays high, OVERRUN sticks.
    cyc.skip_irqs()
    await wait_irq(dut, cyc, 2000)
    nf = len(cyc.irq_fall)
    await ClockCycles(dut.clk, 2 * 800 + 50)
    assert len(cyc.irq_fall) == nf, "IRQ dropped without an ack"
    bus.model.hw_flag("TICK_STATUS", "PENDING")
    bus.model.hw_flag("TICK_STATUS", "OVERRUN")
    await bus.read(A["TICK_STATUS"])
    await bus.write(A["TICK_CONTROL"], 0b10)        # stop the timer, keep IRQ enabled
    await bus.write(A["TICK_STATUS"], 1)            # ack PENDING only
    assert await bus.read(A["TICK_STATUS"]) == 2    # OVERRUN is sticky
    await bus.write(A["TICK_STATUS"], 2)
    assert await bus.read(A["TICK_STATUS"]) == 0
    # Period below the floor is clamped to TICK_PERIOD_MIN (register keeps the value).
    await bus.write(A["TICK_PERIOD"], 7)
    assert await bus.read(A["TICK_PERIOD"]) == 7
    cyc.skip_irqs()
    await bus.write(A["TICK_CONTROL"], 0b11)
    r0 = len(cyc.irq_rise)
    for _ in range(3):
        await wait_irq(dut, cyc, 2000)
        bus.model.hw_flag("TICK_STATUS", "PENDING")
        await bus.write(A["TICK_STATUS"], 1)
        await ClockCycles(dut.clk, 3, rising=False)
    rr = cyc.irq_rise[r0:]
    assert [b - a for a, b in zip(rr, rr[1:])] == [regmap.TICK_PERIOD_MIN] * 2, rr
    await bus.write(A["TICK_CONTROL"], 0)
    record("tick_intervals", iv)


QUAD = [(0, 0), (1, 0), (1, 1), (0, 1)]


@cocotb.test()
async def snapshot_coherence(dut):
    """All six encoders see the same edges (odd channels reversed, each pre-loaded with
    its own offset): every snapshot has all channels at the same edge count, taken at a
    fixed offset from the IRQ, while the counts move every few cycles."""
    bus, cyc = await setup(dut)
    offs = [ch * 100_000 - 250_000 for ch in range(NQ)]
    for ch in range(NQ):
        await bus.write(A[f"QEP{ch}_LOAD"], offs[ch] & 0xFFFFFFFF)
    history = []          # stimulus position after each falling edge
    pos = {"p": 0, "run": True}

    async def drive():
        rng = random.Random(random.getrandbits(32))
        quiet = 0
        while pos["run"]:
            await FallingEdge(dut.clk)
            quiet += 1
            # >= 3 cycles between edges: inside the unfiltered encoder's edge-rate limit
            # (hw/qep.py: Te_min = 2 cycles at DIV = LEN = 0).
            if quiet >= 3 and rng.random() < 0.5:
                pos["p"] += 1 if rng.random() < 0.8 else -1
                quiet = 0
            a, b = QUAD[pos["p"] % 4]
            fwd = sum(1 << ch for ch in range(NQ) if ch % 2 == 0)
            dut.enc_a.value = (a * fwd) | (b * (~fwd & ((1 << NQ) - 1)))
            dut.enc_b.value = (b * fwd) | (a * (~fwd & ((1 << NQ) - 1)))
            history.append((cyc.n, pos["p"]))

    cocotb.start_soon(drive())
    await bus.write(A["TICK_PERIOD"], 700)
    await bus.write(A["TICK_CONTROL"], 0b11)
    lags = None
    seen = set()
    for _ in range(8):
        t_irq = await wait_irq(dut, cyc, 2000)
        seq0 = int.from_bytes((await bus.axi.read(A["SNAP_SEQ"], 4)).data, "little")
        vals = []
        for ch in range(NQ):
            raw = int.from_bytes((await bus.axi.read(A[f"QEP{ch}_SNAP_COUNT"], 4)).data, "little")
            v = raw - (1 << 32) if raw >> 31 else raw
            vals.append((v - offs[ch]) * (1 if ch % 2 == 0 else -1))
        times = [int.from_bytes((await bus.axi.read(A[f"QEP{ch}_SNAP_TIME"], 4)).data, "little")
                 for ch in range(NQ)]
        seq1 = int.from_bytes((await bus.axi.read(A["SNAP_SEQ"], 4)).data, "little")
        assert seq0 == seq1, "a tick came while reading: the test itself is too slow"
        assert len(set(vals)) == 1, f"channels latched at different edges: {vals}"
        assert len(set(times)) == 1, f"edge timestamps differ: {times}"
        seen.add(vals[0])
        # Which stimulus cycles have that position?  The synchroniser/filter latency L is
        # fixed, so one L must explain every snapshot.
        # (The sign convention of "forward" is the encoder's: accept either, consistently.)
        cand = {(sgn, t_irq - c) for c, p in history for sgn in (1, -1)
                if sgn * p == vals[0] and 0 <= t_irq - c < 40}
        lags = cand if lags is None else lags & cand
        assert lags, (f"no fixed latency explains the snapshots ({vals[0]} at {t_irq}; "
                      f"stimulus {[h for h in history if 0 <= t_irq - h[0] < 40]})")
        await bus.axi.write(A["TICK_STATUS"], (1).to_bytes(4, "little"))
    pos["run"] = False
    assert len(seen) >= 6, f"counts did not move between ticks: {seen}"
    await bus.write(A["TICK_CONTROL"], 0)
    record("snapshot_lags", sorted(lags))


async def arm_with_pwm(bus, dut, timeout):
    await bus.write(A["PWM0_PERIOD"], 100)
    await bus.write(A["PWM0_DUTY"], 40)
    await bus.write(A["PWM0_CONFIG"], 1)
    await bus.write(A["WDOG_TIMEOUT"], timeout)
    await bus.write(A["CONTROL"], 1)


@cocotb.test()
async def watchdog_bite_and_rearm(dut):
    bus, cyc = await setup(dut)
    armed = {"v": 0}
    bus.model.on_write["CONTROL"] = lambda m, w: None
    bus.checks.update({"CONTROL": lambda v: v == armed["v"], "WDOG_COUNT": lambda v: True,
                       "STATUS": lambda v: True, "WDOG_STATUS": lambda v: True,
                       "PWM0_STATUS": lambda v: True})
    T = 400
    await arm_with_pwm(bus, dut, T)
    armed["v"] = 1
    await bus.read(A["CONTROL"])
    await ClockCycles(dut.clk, 250)
    assert sig(dut, "drv_en") == 1 and await bus.read(A["STATUS"]) & 1
    # Good pets keep it alive well past the timeout; a wrong cookie is no pet.
    for _ in range(8):
        await bus.write(A["WDOG_PET"], regmap.WDOG_PET_MAGIC)
        await ClockCycles(dut.clk, 150)
    assert sig(dut, "drv_en") == 1 and not cyc.en_fall
    nb = len(cyc.b_rise)
    await bus.write(A["WDOG_PET"], regmap.WDOG_PET_MAGIC)
    t_pet = cyc.b_rise[nb]
    await bus.write(A["WDOG_PET"], 0x5EEDF00C)              # wrong cookie: no pet
    await ClockCycles(dut.clk, T + 20)
    armed["v"] = 0
    assert cyc.en_fall, "no bite"
    latency = cyc.en_fall[-1] - t_pet
    assert latency == T + 2, f"bite {latency} cycles after the pet, expected {T + 2}"
    st = await bus.read(A["WDOG_STATUS"])
    assert st & 0b111 == 0b011, f"{st:#x}: want BITTEN|BAD_PET, not RUNNING"
    assert await bus.read(A["STATUS"]) & 0b101 == 0b100
    # Pins safe: all low for a long while, whatever the PWM registers say.
    await bus.write(A["PWM0_DUTY"], 90)
    for _ in range(300):
        await FallingEdge(dut.clk)
        assert sig(dut, "drv_a") == sig(dut, "drv_b") == sig(dut, "drv_en") == 0
    # Re-arm rules: ARM is refused while BITTEN; clearing BITTEN alone does not re-arm.
    await bus.write(A["CONTROL"], 1)
    await bus.read(A["CONTROL"])
    await bus.write(A["WDOG_STATUS"], 0b11)
    await ClockCycles(dut.clk, 200)
    assert sig(dut, "drv_en") == 0
    await bus.read(A["CONTROL"])
    await bus.write(A["CONTROL"], 1)
    armed["v"] = 1
    await ClockCycles(dut.clk, 210)
    assert sig(dut, "drv_en") == 1
    # ARM=1 while armed is not a pet: the bite still comes T+2 after the arming write.
    nb = len(cyc.b_rise)
    await bus.write(A["WDOG_PET"], regmap.WDOG_PET_MAGIC)
    t_pet = cyc.b_rise[nb]
    await ClockCycles(dut.clk, T // 2)
    await bus.write(A["CONTROL"], 1)
    nf = len(cyc.en_fall)
    await ClockCycles(dut.clk, T)
    armed["v"] = 0
    assert len(cyc.en_fall) == nf + 1 and cyc.en_fall[-1] - t_pet == T + 2
    # Timeout 0: bites right after arming.
    await bus.write(A["WDOG_STATUS"], 1)
    await bus.write(A["WDOG_TIMEOUT"], 0)
    await bus.write(A["CONTROL"], 1)
    await ClockCycles(dut.clk, 5)
    assert await bus.read(A["WDOG_STATUS"]) & 1
    record("bite_latency_cycles", latency)


@cocotb.test()
async def oneshot_index_homing(dut):
    """QEPn_INDEX_CTRL.ONESHOT through the bus (hw/qep.py, "One-shot"): four channels see
    the same forward walk and the same four index pulses, the bus is silent in between.
      ch 0 ONESHOT|LATCH|CLEAR: only the first index latches and clears;
      ch 1 LATCH|CLEAR (no one-shot): every index acts (the contrast);
      ch 2 ONESHOT|LATCH: the first latches, the count is never cleared;
      ch 3 ONESHOT alone: nothing acts, ONESHOT stays armed.
    The one-shot channels' INDEX_CTRL reads back 0 and STATUS.INDEX is set."""
    bus, cyc = await setup(dut)
    LATCH, CLEAR, ONESHOT = (RM["QEP0_INDEX_CTRL"].field(n).mask for n in ("LATCH", "CLEAR", "ONESHOT"))
    arm = [ONESHOT | LATCH | CLEAR, LATCH | CLEAR, ONESHOT | LATCH, ONESHOT]
    for ch, v in enumerate(arm):
        await bus.write(A[f"QEP{ch}_INDEX_CTRL"], v)
        await bus.read(A[f"QEP{ch}_INDEX_CTRL"])
    pos = 0
    at_index = []

    async def walk(n):
        nonlocal pos
        for _ in range(n):
            pos += 1
            a, b = QUAD[pos % 4]
            dut.enc_a.value = a * ((1 << NQ) - 1)
            dut.enc_b.value = b * ((1 << NQ) - 1)
            await ClockCycles(dut.clk, 4, rising=False)

    async def index_pulse():
        # A/B still around the pulse: the latched count is the position, exactly
        at_index.append(pos)
        dut.enc_z.value = (1 << NQ) - 1
        await ClockCycles(dut.clk, 3, rising=False)
        dut.enc_z.value = 0
        await ClockCycles(dut.clk, 10, rising=False)

    await walk(5)
    await ClockCycles(dut.clk, 10, rising=False)
    for k in range(4):
        await walk(random.randint(7, 30))
        await ClockCycles(dut.clk, 10, rising=False)
        await index_pulse()
    await walk(9)
    await ClockCycles(dut.clk, 10, rising=False)
    p1, p_last = at_index[0], at_index[-1]
    want = {  # ch: (INDEX_CTRL, INDEX_COUNT, COUNT)
        0: (0, p1, pos - p1),
        1: (LATCH | CLEAR, p_last - at_index[-2], pos - p_last),
        2: (0, p1, pos),
        3: (ONESHOT, 0, pos),
    }
    a_lvl, b_lvl = QUAD[pos % 4]
    for ch, (ctrl, icount, count) in want.items():
        bus.model.stored[A[f"QEP{ch}_INDEX_CTRL"]] = ctrl
        bus.model.hw[f"QEP{ch}_INDEX_COUNT"] = icount & 0xFFFFFFFF
        bus.model.hw[f"QEP{ch}_COUNT"] = count & 0xFFFFFFFF
        bus.model.hw[f"QEP{ch}_STATUS"] = 0
        for f, v in (("INDEX", 1), ("A", a_lvl), ("B", b_lvl), ("DIR", 0), ("SAME_DIR", 1)):
            bus.model.hw_set(f"QEP{ch}_STATUS", f, v)
        for n in ("INDEX_CTRL", "INDEX_COUNT", "COUNT", "STATUS"):
            await bus.read(A[f"QEP{ch}_{n}"])
    # re-arm channel 0 and home again on one more pulse: the one-shot is reusable
    await bus.write(A["QEP0_STATUS"], 2)                 # W1C INDEX
    await bus.write(A["QEP0_INDEX_CTRL"], ONESHOT | CLEAR)
    await walk(11)
    await ClockCycles(dut.clk, 10, rising=False)
    await index_pulse()
    await index_pulse()
    await walk(3)
    await ClockCycles(dut.clk, 10, rising=False)
    bus.model.stored[A["QEP0_INDEX_CTRL"]] = 0
    bus.model.hw["QEP0_COUNT"] = 3
    a_lvl, b_lvl = QUAD[pos % 4]
    for f, v in (("A", a_lvl), ("B", b_lvl)):
        bus.model.hw_set("QEP0_STATUS", f, v)
    for n in ("INDEX_CTRL", "INDEX_COUNT", "COUNT", "STATUS"):
        await bus.read(A[f"QEP0_{n}"])
    record("oneshot_index_pulses", len(at_index))
