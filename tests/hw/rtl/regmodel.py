"""Python model of the AXI4-Lite register bank, built from the same data (hw/regmap.py).

The scoreboard of the RTL benches: every access the bench makes goes through
:meth:`BankModel.write` / :meth:`BankModel.expect_read` first, which say what the
hardware must answer (response code and, where the value is determined, the data).
It knows nothing of the Amaranth code: only the access rules documented in the map
(RW merge under byte strobes, W1C, WO reads 0, SLVERR for unmapped offsets and for
writes to registers without a writable field).

Registers whose content is driven by the peripherals (``volatile`` RO fields, external
registers) are answered from ``hw`` — a dict the bench keeps up to date with what the
hardware must show in the quiet state it sets up — or checked by a predicate.
"""

from __future__ import annotations

from beearm.hw import regmap

OKAY, SLVERR = 0, 2


def strobe_of(addr: int, nbytes: int) -> int:
    lane = addr & 3
    if not 1 <= nbytes <= 4 - lane:
        raise ValueError("an access must stay inside one 32-bit word")
    return ((1 << nbytes) - 1) << lane


def byte_mask(strb: int) -> int:
    return sum(0xFF << (8 * i) for i in range(4) if strb >> i & 1)


class BankModel:
    def __init__(self, rm: regmap.RegMap = regmap.MAP):
        self.rm = rm
        self.stored = {r.offset: r.reset & r.mask_of("RW", "W1C") for r in rm.registers}
        self.hw: dict[str, int] = {}      # value of RO/external bits, by register name
        self.on_write = {}                # name -> callback(model, merged_word) for effects

    def reg(self, addr: int):
        return self.rm.by_offset.get(addr & (regmap.SPAN - 4))

    def write(self, addr: int, data: int, nbytes: int = 4) -> int:
        """Apply a write of ``nbytes`` bytes at byte ``addr``; returns the expected BRESP."""
        strb = strobe_of(addr, nbytes)
        word = (data << (8 * (addr & 3))) & byte_mask(strb)
        r = self.reg(addr)
        if r is None or not r.writable:
            return SLVERR
        bm = byte_mask(strb)
        if r.external or r.mask_of("WO"):
            base = self.value(r) if r.external else 0
            merged = (base & ~bm) | word
            if r.name in self.on_write:
                self.on_write[r.name](self, merged)
            return OKAY
        old = self.stored[r.offset]
        rw, w1c = r.mask_of("RW"), r.mask_of("W1C")
        new = (old & ~(bm & rw)) | (word & rw)
        new &= ~(word & w1c)
        self.stored[r.offset] = new
        return OKAY

    def value(self, r: regmap.Register) -> int:
        live = self.hw.get(r.name, r.reset & r.mask_of("RO"))
        if r.external:
            return live & r.mask_of("RW", "RO", "W1C")
        return (self.stored[r.offset] & r.mask_of("RW", "W1C")) | (live & r.mask_of("RO"))

    def expect_read(self, addr: int) -> tuple[int, int]:
        """(RRESP, RDATA word) the hardware must return for a read at ``addr``."""
        r = self.reg(addr)
        if r is None:
            return SLVERR, 0
        return OKAY, self.value(r)

    def hw_set(self, name: str, field: str, value: int) -> None:
        """Record that hardware now shows ``value`` in RO field ``name.field``."""
        r = self.rm[name]
        f = r.field(field)
        cur = self.hw.get(name, r.reset & r.mask_of("RO"))
        self.hw[name] = (cur & ~f.mask) | ((value << f.lsb) & f.mask)

    def hw_flag(self, name: str, field: str) -> None:
        """Hardware set W1C flag ``name.field``."""
        r = self.rm[name]
        self.stored[r.offset] |= r.field(field).mask
