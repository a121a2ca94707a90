"""AXI4-Lite slave + register bank, generated from the register map (hw/regmap.py).

Bus contract (32-bit data, ``regmap.ADDR_BITS``-bit byte addresses, no AxPROT: the HPS
bridge's protection bits carry no meaning here, Platform Designer ties them off):

* Write: AW and W are each taken into a one-entry buffer (``awready = !aw_full``,
  ``wready = !w_full``), so they may arrive in either order or in the same cycle.  When
  both buffers are full and no response is waiting, the write is performed (one clock)
  and B is raised; B stays valid until ``bready`` (back-pressure honoured).  One write is
  performed per AW/W pair: never lost, never duplicated.  WSTRB selects the bytes
  written; for a W1C field a 1 is only seen in a strobed byte.
* Read: ``arready = !rvalid``; the register is sampled at the AR handshake edge and R
  holds that value until ``rready``.  A read and a write handshaked in the same cycle
  see the value before the write (AXI orders nothing between the channels).
* Response: an offset with no register answers SLVERR (read data 0, write ignored); a
  write to a register with no writable field answers SLVERR and changes nothing.
  Everything else answers OKAY.  Address bits [1:0] are ignored (the strobes say
  which bytes).
* Reads have no side effects (see regmap).

Per-register hardware port (:class:`RegPort`), one Signal per field, for the peripherals:

``f(name)``       stored value of an RW or W1C field (bank output).
``ro(name)``      what an RO field reads — and every field of an ``external`` register
                  (bank input; drive it).
``set_bit(name)`` W1C set pulse (input); a set wins over a same-cycle clear.
``clr_bit(name)`` W1C bits being cleared this cycle (output, combinational); for an
                  ``external`` register this is the clear request to the flag's owner.
``hw_clr(name)``  hardware clear of an RW field flagged ``hw_clear`` in the map (input,
                  field-wide bit mask): the masked bits become 0 at this clock edge.  A
                  bus write performed in the same cycle wins bit by bit where its strobes
                  cover the bit: q' = (q & ~hw_clr & ~strobed) | (wdata & strobed).
``wstb``          one-cycle pulse the cycle after a write to a WO register or to an
                  ``external`` register with RW fields, with ``wfield(name)`` = the
                  written field merged under WSTRB with the current value (``ro`` for
                  external, 0 for WO).  The bank's own storage updates at the same edge,
                  so stored values and ``wstb`` become visible together.
"""

from __future__ import annotations

from amaranth import Cat, Const, Module, Mux, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from beearm.hw import regmap as rmod

OKAY, SLVERR = 0b00, 0b10


def axil_members(addr_bits: int = rmod.ADDR_BITS, prefix: str = "s_axi") -> dict:
    """Flat AXI4-Lite slave ports, named as cocotbext-axi and Platform Designer expect."""
    p = prefix + "_"
    return {
        p + "awaddr": In(addr_bits), p + "awvalid": In(1), p + "awready": Out(1),
        p + "wdata": In(32), p + "wstrb": In(4), p + "wvalid": In(1), p + "wready": Out(1),
        p + "bresp": Out(2), p + "bvalid": Out(1), p + "bready": In(1),
        p + "araddr": In(addr_bits), p + "arvalid": In(1), p + "arready": Out(1),
        p + "rdata": Out(32), p + "rresp": Out(2), p + "rvalid": Out(1), p + "rready": In(1),
    }


def connect_axil(m: Module, outer, inner, prefix: str = "s_axi") -> None:
    """Wire the flat AXI4-Lite ports of ``outer`` (a port owner) to ``inner``."""
    for name, member in axil_members(prefix=prefix).items():
        o, i = getattr(outer, name), getattr(inner, name)
        if member.flow == In:
            m.d.comb += i.eq(o)
        else:
            m.d.comb += o.eq(i)


class RegPort:
    """Hardware side of one register, one Signal per field (no unused bits).

    Set/clear/write-strobe signals are created on first use, so a register's Verilog
    carries only the wires a peripheral actually connects.
    """

    def __init__(self, reg: rmod.Register):
        self.reg = reg
        self.n = reg.name.lower()
        self.q_f: dict[str, Signal] = {}
        self.r_f: dict[str, Signal] = {}
        self.set_f: dict[str, Signal] = {}
        self.clr_f: dict[str, Signal] = {}
        self.hwclr_f: dict[str, Signal] = {}
        self.w_f: dict[str, Signal] = {}
        self.wstb = Signal(name=f"{self.n}_wstb")
        for f in reg.fields:
            fn = f"{self.n}_{f.name.lower()}"
            if f.access in ("RW", "W1C") and not reg.external:
                self.q_f[f.name] = Signal(f.width, name=fn, init=f.reset)
            elif f.access in ("RO", "RW", "W1C"):
                self.r_f[f.name] = Signal(f.width, name=f"{fn}_r")

    def _field(self, name):
        return self.reg.field(name)

    def f(self, name: str) -> Signal:
        """Stored value of RW/W1C field ``name``."""
        if name not in self.q_f:
            raise KeyError(f"{self.reg.name}.{name} has no stored value in the bank")
        return self.q_f[name]

    def ro(self, name: str) -> Signal:
        """The signal field ``name`` reads from (drive it): RO fields, external registers."""
        if name not in self.r_f:
            raise KeyError(f"{self.reg.name}.{name} is not read from hardware")
        return self.r_f[name]

    def set_bit(self, name: str) -> Signal:
        fl = self._field(name)
        assert fl.access == "W1C" and not self.reg.external, f"{self.reg.name}.{name}"
        return self.set_f.setdefault(name, Signal(fl.width, name=f"{self.n}_{name.lower()}_set"))

    def clr_bit(self, name: str) -> Signal:
        fl = self._field(name)
        assert fl.access == "W1C", f"{self.reg.name}.{name}"
        return self.clr_f.setdefault(name, Signal(fl.width, name=f"{self.n}_{name.lower()}_clr"))

    def hw_clr(self, name: str) -> Signal:
        fl = self._field(name)
        assert fl.hw_clear and not self.reg.external, f"{self.reg.name}.{name} is not hw_clear"
        return self.hwclr_f.setdefault(name, Signal(fl.width, name=f"{self.n}_{name.lower()}_hwclr"))

    def wfield(self, name: str) -> Signal:
        fl = self._field(name)
        assert fl.access == "WO" or self.reg.external, f"{self.reg.name}.{name}"
        return self.w_f.setdefault(name, Signal(fl.width, name=f"{self.n}_{name.lower()}_w"))

    def read_value(self):
        """The 32-bit word a read returns."""
        parts = []
        pos = 0
        for fl in sorted(self.reg.fields, key=lambda x: x.lsb):
            if fl.lsb > pos:
                parts.append(Const(0, fl.lsb - pos))
            if fl.name in self.q_f:
                parts.append(self.q_f[fl.name])
            elif fl.name in self.r_f:
                parts.append(self.r_f[fl.name])
            else:  # WO
                parts.append(Const(0, fl.width))
            pos = fl.lsb + fl.width
        if pos < 32:
            parts.append(Const(0, 32 - pos))
        return Cat(*parts)


class RegisterBank(wiring.Component):
    """The bank for register map ``rm`` behind an AXI4-Lite slave (see module doc)."""

    def __init__(self, rm: rmod.RegMap = rmod.MAP):
        self.rm = rm
        self.ports = {r.name: RegPort(r) for r in rm.registers}
        super().__init__(axil_members())

    def __getitem__(self, name: str) -> RegPort:
        return self.ports[name]

    def elaborate(self, platform):
        m = Module()
        s = self
        ab = rmod.ADDR_BITS

        # -- write path: one-entry AW and W buffers --------------------------------
        aw_full = Signal()
        aw_addr = Signal(ab)
        w_full = Signal()
        w_data = Signal(32)
        w_strb = Signal(4)
        bvalid = s.s_axi_bvalid
        bresp = s.s_axi_bresp
        m.d.comb += [
            s.s_axi_awready.eq(~aw_full),
            s.s_axi_wready.eq(~w_full),
        ]
        with m.If(s.s_axi_awvalid & ~aw_full):
            m.d.sync += [aw_full.eq(1), aw_addr.eq(s.s_axi_awaddr)]
        with m.If(s.s_axi_wvalid & ~w_full):
            m.d.sync += [w_full.eq(1), w_data.eq(s.s_axi_wdata), w_strb.eq(s.s_axi_wstrb)]
        with m.If(bvalid & s.s_axi_bready):
            m.d.sync += bvalid.eq(0)

        # (expressions, not named comb signals: Amaranth would keep a named one as an
        # unused alias wire in the Verilog)
        do_write = aw_full & w_full & ~bvalid
        bmask = Cat(*[w_strb[i].replicate(8) for i in range(4)])
        wword = aw_addr[2:]
        with m.If(do_write):
            m.d.sync += [aw_full.eq(0), w_full.eq(0), bvalid.eq(1), bresp.eq(SLVERR)]

        for reg in self.rm.registers:
            if not reg.writable:
                continue
            p = self.ports[reg.name]
            hit = do_write & (wword == Const(reg.offset // 4, ab - 2))
            with m.If(hit):
                m.d.sync += bresp.eq(OKAY)
            if p.w_f:
                m.d.sync += p.wstb.eq(hit)
            for fl in reg.fields:
                sl = slice(fl.lsb, fl.lsb + fl.width)
                wbits, mbits = w_data[sl], bmask[sl]
                if fl.name in p.w_f:
                    # Merged under WSTRB with the current value (external) or 0 (WO).
                    cur = p.r_f[fl.name] if fl.name in p.r_f else Const(0, fl.width)
                    with m.If(hit):
                        m.d.sync += p.w_f[fl.name].eq((cur & ~mbits) | (wbits & mbits))
                if fl.name in p.clr_f:
                    m.d.comb += p.clr_f[fl.name].eq(Mux(hit, wbits & mbits, 0))
                if fl.name not in p.q_f:
                    continue
                q = p.q_f[fl.name]
                if fl.access == "RW" and fl.name in p.hwclr_f:
                    wm = Mux(hit, mbits, 0)
                    m.d.sync += q.eq((q & ~wm & ~p.hwclr_f[fl.name]) | (wbits & wm))
                elif fl.access == "RW":
                    with m.If(hit):
                        m.d.sync += q.eq((q & ~mbits) | (wbits & mbits))
                elif fl.access == "W1C":
                    clr = Mux(hit, wbits & mbits, 0)
                    setv = p.set_f.get(fl.name, Const(0, fl.width))
                    m.d.sync += q.eq((q & ~clr) | setv)

        # -- read path --------------------------------------------------------------
        rvalid, rdata, rresp = s.s_axi_rvalid, s.s_axi_rdata, s.s_axi_rresp
        m.d.comb += s.s_axi_arready.eq(~rvalid)
        with m.If(rvalid & s.s_axi_rready):
            m.d.sync += rvalid.eq(0)
        with m.If(s.s_axi_arvalid & ~rvalid):
            m.d.sync += [rvalid.eq(1), rdata.eq(0), rresp.eq(SLVERR)]
            with m.Switch(s.s_axi_araddr[2:]):
                for reg in self.rm.registers:
                    with m.Case(reg.offset // 4):
                        m.d.sync += [rdata.eq(self.ports[reg.name].read_value()), rresp.eq(OKAY)]
        return m


def ro_constants(m: Module, bank: RegisterBank) -> None:
    """Drive every RO field of the non-volatile registers with its constant (ID, ...)."""
    for reg in bank.rm.registers:
        if not reg.volatile and not reg.external:
            for fl in reg.fields:
                if fl.access == "RO":
                    m.d.comb += bank[reg.name].ro(fl.name).eq(fl.reset)
