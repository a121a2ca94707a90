"""The beearm register map: defined ONCE here, as Python data.

Everything else is derived from :data:`MAP` (or :func:`build_map` for other channel
counts): the Amaranth AXI4-Lite register bank (``beearm.hw.bank``), the firmware's C
header ``fw/include/beearm/gen/regmap.h``, the Markdown table ``docs/regmap.md`` and the
JSON dump ``python -m beearm.hw.regmap --json``.  Host tools and tests import this module
itself as the Python map (there is no separate generated Python file).

Bus: one AXI4-Lite slave, 32-bit data, byte addresses, 4 KiB window (12 address bits),
on the HPS lightweight HPS-to-FPGA bridge at HPS address ``0xFF200000``
(:data:`HPS_LW_BRIDGE_BASE`).  Every register is 32 bits wide at a word-aligned offset.

Units: every period, timeout and timestamp is in cycles of the core clock
(``CLOCK_50``, :data:`CLK_HZ` = 50 MHz, i.e. 20 ns per count); counts are encoder
quadrature edges (x4).  Signed quantities are two's complement.

Access kinds (per field; a register's access is that of its fields, or ``MIXED``):

``RO``   read-only; writes ignored.
``RW``   read/write; reset value given.
``W1C``  sticky flag set by hardware, cleared by writing 1 (writing 0 leaves it); a
         hardware set in the same cycle as a clear wins, so no event is ever lost.
``WO``   write-only action register: reads return 0; every write (any byte strobe) is
         one action.

An ``RW`` field flagged ``hw_clear`` is self-clearing: hardware may set it to 0 (the
bank's per-field hardware-clear input, ``RegPort.hw_clr``); a bus write in the same cycle
wins for the bytes it strobes, the bits of unstrobed bytes take the clear.  Used by
QEPn_INDEX_CTRL's one-shot homing mode.  Its register is ``volatile``.

A register flagged ``external`` keeps its state in the peripheral, not in the bank
(the bank forwards the write and reads the peripheral's value back): used where a write
is a request that hardware may refuse (CONTROL.ARM after a watchdog bite) and for the
encoder's sticky flags, which live in the encoder channel (W1C still means W1C).

Reads have NO side effects anywhere in the map (a snapshot is latched by the tick, not by
reading), so a retried or speculative read is harmless.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass, field
from typing import Iterable

from beearm import schema

HPS_LW_BRIDGE_BASE = 0xFF20_0000
ADDR_BITS = 12
SPAN = 1 << ADDR_BITS
DATA_BITS = schema.REGISTER_BITS  # the AXI4-Lite data width = the register width

ID_MAGIC = 0x4245_4541  # ASCII "BEEA" read as a big-endian word
VERSION_MAJOR = 1
VERSION_MINOR = 2  # 1: QEPn_INDEX_CTRL.ONESHOT; 2: QEPn_STATUS.INDEX_DIR
CLK_HZ = 50_000_000

WDOG_PET_MAGIC = 0x5EED_F00D
TICK_PERIOD_MIN = 500       # 100 kHz at 50 MHz; smaller values are clamped to this
TICK_PERIOD_DEFAULT = CLK_HZ // 1000
WDOG_TIMEOUT_DEFAULT = CLK_HZ // 10  # 100 ms

# A register's fields are the schema framework's bit fields (beearm.schema.BitField:
# access RO/RW/W1C/WO, reset, encodings, hardware clear), shared vocabulary with the
# protocol and the table image.
ACCESS = schema.ACCESS
Field = schema.BitField


@dataclass(frozen=True)
class Register:
    name: str
    offset: int
    desc: str
    fields: tuple[Field, ...]
    external: bool = False
    volatile: bool = False  # content changes by itself (counters, pins, hw_clear fields)
    group: str = ""          # "" for global registers, else the array name (PWM, QEP)
    channel: int | None = None
    base_name: str = ""      # name within the array (PERIOD for PWM3_PERIOD)

    def __post_init__(self):
        if self.offset % 4 or not 0 <= self.offset < SPAN:
            raise ValueError(f"{self.name}: offset {self.offset:#x} not word-aligned in the window")
        used = 0
        for f in self.fields:
            if used & f.mask:
                raise ValueError(f"{self.name}: field {f.name} overlaps another field")
            used |= f.mask
        names = [f.name for f in self.fields]
        if len(set(names)) != len(names):
            raise ValueError(f"{self.name}: duplicate field names")
        if any(f.hw_clear for f in self.fields) and (self.external or not self.volatile):
            raise ValueError(f"{self.name}: hardware-cleared fields need a volatile, "
                             "bank-stored register")

    @property
    def access(self) -> str:
        kinds = {f.access for f in self.fields}
        return kinds.pop() if len(kinds) == 1 else "MIXED"

    @property
    def reset(self) -> int:
        return sum(f.reset << f.lsb for f in self.fields if f.access != "WO")

    @property
    def writable(self) -> bool:
        return any(f.access in ("RW", "W1C", "WO") for f in self.fields)

    def mask_of(self, *access: str) -> int:
        return sum(f.mask for f in self.fields if f.access in access)

    def field(self, name: str) -> Field:
        for f in self.fields:
            if f.name == name:
                return f
        raise KeyError(f"{self.name} has no field {name}")

    def to_dict(self) -> dict:
        return {"name": self.name, "offset": self.offset, "access": self.access,
                "reset": self.reset, "external": self.external, "volatile": self.volatile,
                "description": self.desc, "fields": [f.to_dict() for f in self.fields]}


@dataclass(frozen=True)
class Array:
    """``count`` copies of ``registers`` (offsets relative) at ``base + ch*stride``."""
    name: str
    base: int
    stride: int
    count: int
    registers: tuple[Register, ...]


@dataclass
class RegMap:
    registers: list[Register]
    arrays: list[Array]
    n_pwm: int
    n_qep: int
    clk_hz: int
    by_name: dict[str, Register] = field(init=False)
    by_offset: dict[int, Register] = field(init=False)

    def __post_init__(self):
        self.by_name = {}
        self.by_offset = {}
        for r in self.registers:
            if r.name in self.by_name:
                raise ValueError(f"register name {r.name} used twice")
            if r.offset in self.by_offset:
                raise ValueError(f"offset {r.offset:#x} used by {self.by_offset[r.offset].name} and {r.name}")
            self.by_name[r.name] = r
            self.by_offset[r.offset] = r

    def __getitem__(self, name: str) -> Register:
        return self.by_name[name]

    def chan(self, group: str, ch: int, base_name: str) -> Register:
        return self.by_name[f"{group}{ch}_{base_name}"]

    def array(self, name: str) -> Array:
        return next(a for a in self.arrays if a.name == name)

    def to_dict(self) -> dict:
        return {
            "name": "beearm", "base": HPS_LW_BRIDGE_BASE, "span": SPAN, "data_bits": DATA_BITS,
            "clk_hz": self.clk_hz, "n_pwm": self.n_pwm, "n_qep": self.n_qep,
            "constants": {k: v for k, v in constants(self).items()},
            "arrays": [{"name": a.name, "base": a.base, "stride": a.stride, "count": a.count}
                       for a in self.arrays],
            "registers": [r.to_dict() for r in self.registers],
        }


def F(name, lsb, width, access, reset=0, desc="", **kw) -> Field:
    return Field(name, lsb, width, access, reset, desc, **kw)


def R(name, offset, desc, *fields, **kw) -> Register:
    return Register(name, offset, desc, tuple(fields), **kw)


PWM_MODES = (("PWM_DIR", 0), ("LAP", 1), ("IN1_IN2", 2))
PWM_ALIGN = (("EDGE", 0), ("CENTRE", 1))

PWM_BASE, PWM_STRIDE = 0x100, 0x10
QEP_BASE, QEP_STRIDE = 0x200, 0x40


def _pwm_regs() -> tuple[Register, ...]:
    # Semantics are those of beearm.hw.pwm.PWMChannel (its docstring has the math).
    return (
        R("PERIOD", 0x0, "PWM period P in clock cycles, both alignments (f = 50 MHz / P); "
          "2..65535, P < 2 is a configuration error (CFG_ERROR, pins inactive). Taken at "
          "the next period boundary. Default 2500 = 20 kHz (11.3 bits).",
          F("VALUE", 0, 16, "RW", 2500, "period, cycles")),
        R("DUTY", 0x4, "Signed duty in clock cycles, full scale +-PERIOD (clamped); sign = "
          "direction. Taken at the next period boundary (double-buffered).",
          F("VALUE", 0, 17, "RW", 0, "duty, cycles, two's complement", signed=True)),
        R("CONFIG", 0x8, "Output mode, alignment, dead time and enable (taken at the next "
          "period boundary).",
          F("ENABLE", 0, 1, "RW", 0, "drive enabled (pins still off unless CONTROL.ARM and no bite)"),
          F("ALIGN", 1, 1, "RW", 0, "pulse alignment", values=PWM_ALIGN),
          F("MODE", 2, 2, "RW", 0, "output encoding on pins A/B (3 = reserved: CFG_ERROR)",
            values=PWM_MODES),
          F("DEADTIME", 8, 8, "RW", 0, "locked antiphase on-delay of each pin, cycles")),
        R("STATUS", 0xC, "Live state of this drive's pins.",
          F("A", 0, 1, "RO", 0, "pin A (PWM / IN1)"),
          F("B", 1, 1, "RO", 0, "pin B (DIR / IN2 / LAP complement)"),
          F("EN", 2, 1, "RO", 0, "enable pin"),
          F("ACTIVE", 3, 1, "RO", 0, "channel is running (enabled, armed, no bite)"),
          F("CFG_ERROR", 4, 1, "RO", 0, "last sampled configuration invalid (P < 2 or MODE 3)"),
          volatile=True),
    )


def _qep_regs() -> tuple[Register, ...]:
    return (
        R("COUNT", 0x00, "Live position: 32-bit signed quadrature count (x4), wraps at 2^32.",
          F("VALUE", 0, 32, "RO", 0, "count, edges", signed=True), volatile=True),
        R("STATUS", 0x04, "Sticky error/event flags (kept in the encoder channel; a new "
          "event in the same cycle as the clear wins) and live (filtered) input levels.",
          F("QERR", 0, 1, "W1C", 0, "illegal transition: both phases changed in one sample"),
          F("INDEX", 1, 1, "W1C", 0, "an index pulse was seen"),
          F("A", 4, 1, "RO", 0, "filtered phase A"),
          F("B", 5, 1, "RO", 0, "filtered phase B"),
          F("Z", 6, 1, "RO", 0, "filtered index"),
          F("DIR", 7, 1, "RO", 0, "direction of the last counted edge (1 = down)"),
          F("SAME_DIR", 8, 1, "RO", 0, "the last two counted edges had the same direction "
            "(only then is EDGE_PERIOD a speed)"),
          F("INDEX_DIR", 9, 1, "RO", 0, "direction at the last latched index (INDEX_CTRL.LATCH): "
            "of the edge counted with it, else of the last counted edge; 1 = down "
            "(INDEX_COUNT = index + 1), 0 = up (INDEX_COUNT = index - 1)"),
          external=True, volatile=True),
        R("INDEX_CTRL", 0x08, "What an index pulse (rising edge of filtered Z) does. With "
          "ONESHOT, the first index that acts (LATCH and/or CLEAR set) clears LATCH, CLEAR "
          "and ONESHOT in hardware at that same clock edge, so exactly one index acts however "
          "many follow (homing). The acting index uses the enables as they were before that "
          "edge; a bus write to INDEX_CTRL at the same edge wins (its strobed bytes are "
          "written). Completion: ONESHOT reads 0 (and STATUS.INDEX is set).",
          F("LATCH", 0, 1, "RW", 0, "latch COUNT into INDEX_COUNT on index", hw_clear=True),
          F("CLEAR", 1, 1, "RW", 0, "clear COUNT to 0 on index", hw_clear=True),
          F("ONESHOT", 2, 1, "RW", 0, "only the next acting index acts: then hardware "
            "clears LATCH, CLEAR and ONESHOT (with LATCH = CLEAR = 0 nothing acts and "
            "ONESHOT stays set)", hw_clear=True),
          volatile=True),
        R("INDEX_COUNT", 0x0C, "COUNT latched at the last index (when INDEX_CTRL.LATCH).",
          F("VALUE", 0, 32, "RO", 0, "count, edges", signed=True), volatile=True),
        R("FILTER", 0x10, "Glitch filter: inputs are sampled every DIV+1 clocks; a level is "
          "accepted after LEN+1 equal samples (saturating counter). 0/0 = no filter "
          "(2-flop synchroniser only).",
          F("DIV", 0, 16, "RW", 0, "sample divider - 1"),
          F("LEN", 16, 4, "RW", 0, "samples - 1 a level must be stable")),
        R("LOAD", 0x14, "Write: set COUNT to the written value (signed).",
          F("VALUE", 0, 32, "WO", 0, "new count", signed=True)),
        R("EDGE_TIME", 0x18, "Live: TIMEBASE at the last counted edge.",
          F("VALUE", 0, 32, "RO", 0, "timebase, cycles"), volatile=True),
        R("EDGE_PERIOD", 0x1C, "Live: cycles between the last two counted edges "
          "(saturates at 2^32-1, its value after reset).",
          F("VALUE", 0, 32, "RO", 0xFFFF_FFFF, "cycles"), volatile=True),
        R("SNAP_COUNT", 0x20, "COUNT latched by the last tick (all channels at the same edge).",
          F("VALUE", 0, 32, "RO", 0, "count, edges", signed=True), volatile=True),
        R("SNAP_TIME", 0x24, "EDGE_TIME latched by the last tick.",
          F("VALUE", 0, 32, "RO", 0, "timebase, cycles"), volatile=True),
        R("SNAP_PERIOD", 0x28, "EDGE_PERIOD latched by the last tick.",
          F("VALUE", 0, 32, "RO", 0, "cycles"), volatile=True),
    )


def build_map(n_pwm: int = 6, n_qep: int = 6, clk_hz: int = CLK_HZ) -> RegMap:
    """The register map for ``n_pwm`` drives and ``n_qep`` encoders (1..8 each)."""
    if not (1 <= n_pwm <= 8 and 1 <= n_qep <= 8):
        raise ValueError("channel counts must be 1..8 (array windows are sized for 8)")
    if not 1 <= clk_hz < 2**32:
        raise ValueError("clk_hz must fit 32 bits")
    regs = [
        R("ID", 0x000, "Magic constant: ASCII 'BEEA'. Software checks it before anything else.",
          F("VALUE", 0, 32, "RO", ID_MAGIC, "0x42454541")),
        R("VERSION", 0x004, "Register-map version: major changes break software.",
          F("MINOR", 0, 16, "RO", VERSION_MINOR, "minor"),
          F("MAJOR", 16, 16, "RO", VERSION_MAJOR, "major")),
        R("CAPABILITY", 0x008, "What this build contains.",
          F("PWM_CHANNELS", 0, 8, "RO", n_pwm, "number of PWM drives"),
          F("QEP_CHANNELS", 8, 8, "RO", n_qep, "number of encoders"),
          F("WATCHDOG", 16, 1, "RO", 1, "watchdog present"),
          F("TICK", 17, 1, "RO", 1, "tick timer present")),
        R("CLK_HZ", 0x00C, "Core clock frequency in Hz (the unit of every period register).",
          F("VALUE", 0, 32, "RO", clk_hz, "Hz")),
        R("SCRATCH", 0x010, "Free read/write word for bus tests.",
          F("VALUE", 0, 32, "RW", 0, "anything")),
        R("CONTROL", 0x014, "Global control. ARM=1 enables the drives; refused (reads 0) while "
          "WDOG_STATUS.BITTEN is set; cleared by a bite.",
          F("ARM", 0, 1, "RW", 0, "drives armed"), external=True),
        R("STATUS", 0x018, "Global status.",
          F("ARMED", 0, 1, "RO", 0, "drives armed and watchdog not bitten"),
          F("TICK_PENDING", 1, 1, "RO", 0, "mirror of TICK_STATUS.PENDING"),
          F("BITTEN", 2, 1, "RO", 0, "mirror of WDOG_STATUS.BITTEN"),
          volatile=True),
        R("PWM_HOLD", 0x020, "One bit per drive: while set the drive keeps its active "
          "configuration (no sampling at boundaries). Set, write several channels, clear: "
          "they all change at their next boundary together.",
          F("MASK", 0, n_pwm, "RW", 0, "bit n holds drive n")),
        R("TIMEBASE", 0x01C, "Free-running cycle counter (wraps at 2^32): the time base of "
          "every timestamp.",
          F("VALUE", 0, 32, "RO", 0, "cycles"), volatile=True),
        R("TICK_PERIOD", 0x040, f"Control period in cycles (taken at the next tick). Values "
          f"below {TICK_PERIOD_MIN} are clamped to {TICK_PERIOD_MIN}.",
          F("VALUE", 0, 32, "RW", TICK_PERIOD_DEFAULT, "cycles (default 1 kHz)")),
        R("TICK_CONTROL", 0x044, "Tick timer control.",
          F("ENABLE", 0, 1, "RW", 0, "timer runs (restarts the period when set)"),
          F("IRQ_ENABLE", 1, 1, "RW", 0, "PENDING drives the f2h IRQ line")),
        R("TICK_STATUS", 0x048, "Tick status. Ack = write 1 to PENDING; the IRQ line is high "
          "while PENDING & IRQ_ENABLE.",
          F("PENDING", 0, 1, "W1C", 0, "a tick happened and was not acknowledged"),
          F("OVERRUN", 1, 1, "W1C", 0, "sticky: a tick arrived while PENDING was still set")),
        R("TICK_COUNT", 0x04C, "Number of ticks since enable (wraps).",
          F("VALUE", 0, 32, "RO", 0, "ticks"), volatile=True),
        R("SNAP_TIMEBASE", 0x050, "TIMEBASE at the last tick (the edge the snapshot was taken).",
          F("VALUE", 0, 32, "RO", 0, "cycles"), volatile=True),
        R("SNAP_SEQ", 0x054, "TICK_COUNT at the last snapshot: read before and after the "
          "snapshot registers; equal values prove one coherent snapshot.",
          F("VALUE", 0, 32, "RO", 0, "ticks"), volatile=True),
        R("WDOG_TIMEOUT", 0x060, "Watchdog timeout in cycles after the last pet (or arm). "
          "0 bites at once: the watchdog cannot be switched off.",
          F("VALUE", 0, 32, "RW", WDOG_TIMEOUT_DEFAULT, "cycles (default 100 ms)")),
        R("WDOG_PET", 0x064, f"Write {WDOG_PET_MAGIC:#010x} to pet. Any other value is no pet "
          "(and sets WDOG_STATUS.BAD_PET).",
          F("COOKIE", 0, 32, "WO", 0, "magic cookie")),
        R("WDOG_STATUS", 0x068, "Watchdog status. Re-arm rule: write 1 to BITTEN, then "
          "CONTROL.ARM=1.",
          F("BITTEN", 0, 1, "W1C", 0, "sticky: the watchdog bit (outputs forced off)"),
          F("BAD_PET", 1, 1, "W1C", 0, "sticky: a write to WDOG_PET had the wrong cookie"),
          F("RUNNING", 2, 1, "RO", 0, "counting (armed)"),
          volatile=True),
        R("WDOG_COUNT", 0x06C, "Cycles since the last pet (or arm) while armed.",
          F("VALUE", 0, 32, "RO", 0, "cycles"), volatile=True),
    ]
    regs.sort(key=lambda r: r.offset)
    arrays = [
        Array("PWM", PWM_BASE, PWM_STRIDE, n_pwm, _pwm_regs()),
        Array("QEP", QEP_BASE, QEP_STRIDE, n_qep, _qep_regs()),
    ]
    for a in arrays:
        if a.base + 8 * a.stride > SPAN:
            raise ValueError(f"array {a.name} does not fit the window")
        for ch in range(a.count):
            for t in a.registers:
                regs.append(Register(
                    f"{a.name}{ch}_{t.name}", a.base + ch * a.stride + t.offset,
                    f"{a.name} channel {ch}: {t.desc}", t.fields, external=t.external,
                    volatile=t.volatile, group=a.name, channel=ch, base_name=t.name))
    return RegMap(regs, arrays, n_pwm, n_qep, clk_hz)


def constants(rm: RegMap) -> dict[str, int]:
    return {
        "ID_MAGIC": ID_MAGIC,
        "VERSION_MAJOR": VERSION_MAJOR,
        "VERSION_MINOR": VERSION_MINOR,
        "CLK_HZ": rm.clk_hz,
        "WDOG_PET_MAGIC": WDOG_PET_MAGIC,
        "TICK_PERIOD_MIN": TICK_PERIOD_MIN,
    }


MAP = build_map()


# -- generators ----------------------------------------------------------------------

def _c_hex(v: int) -> str:
    return f"0x{v:08X}u"


def c_header(rm: RegMap = MAP) -> str:
    out = [
        "/* GENERATED by `make generate` from hw/regmap.py -- do not edit. */",
        "/* beearm FPGA register map: byte offsets from BEEARM_REG_BASE (HPS lightweight",
        " * HPS-to-FPGA bridge), 32-bit registers, field masks/shifts, reset values.",
        " * Access: RO read-only, RW read/write, W1C write-1-to-clear, WO write-only (reads 0).",
        " * Reads have no side effects.  Unmapped offsets answer SLVERR (reads return 0). */",
        "#ifndef BEEARM_GEN_REGMAP_H",
        "#define BEEARM_GEN_REGMAP_H",
        "",
        f"#define BEEARM_REG_BASE {_c_hex(HPS_LW_BRIDGE_BASE)}",
        f"#define BEEARM_REG_SPAN {_c_hex(SPAN)}",
        "",
    ]
    for k, v in constants(rm).items():
        out.append(f"#define BEEARM_{k} {_c_hex(v)}")
    out.append("")
    for a in rm.arrays:
        out += [f"/* {a.name} array: {a.count} channels */",
                f"#define BEEARM_{a.name}_BASE {_c_hex(a.base)}",
                f"#define BEEARM_{a.name}_STRIDE {_c_hex(a.stride)}",
                f"#define BEEARM_{a.name}_CHANNELS {a.count}u"]
        for t in a.registers:
            out.append(f"#define BEEARM_{a.name}_{t.name}(ch) (BEEARM_{a.name}_BASE + "
                       f"(unsigned)(ch) * BEEARM_{a.name}_STRIDE + {_c_hex(t.offset)})")
        out.append("")

    def reg_block(prefix: str, r: Register, offset: str | None) -> list[str]:
        lines = [f"/* {r.name if offset else prefix}: {r.access}. {r.desc} */"]
        if offset is not None:
            lines.append(f"#define BEEARM_{prefix}_OFFSET {offset}")
        lines.append(f"#define BEEARM_{prefix}_RESET {_c_hex(r.reset)}")
        for f in r.fields:
            lines.append(f"#define BEEARM_{prefix}_{f.name}_SHIFT {f.lsb}u")
            lines.append(f"#define BEEARM_{prefix}_{f.name}_MASK {_c_hex(f.mask)}")
            for vname, v in f.values:
                lines.append(f"#define BEEARM_{prefix}_{f.name}_{vname} {v}u")
        return lines

    for r in rm.registers:
        if r.group:
            continue
        out += reg_block(r.name, r, _c_hex(r.offset)) + [""]
    for a in rm.arrays:
        for t in a.registers:
            out += reg_block(f"{a.name}_{t.name}", t, None) + [""]
    out.append("#endif /* BEEARM_GEN_REGMAP_H */")
    return "\n".join(out) + "\n"


def markdown(rm: RegMap = MAP) -> str:
    out = [
        "# Register map",
        "",
        "<!-- GENERATED by `make generate` from hw/regmap.py -- do not edit. -->",
        "",
        f"One AXI4-Lite slave (32-bit) on the HPS lightweight bridge at "
        f"`{HPS_LW_BRIDGE_BASE:#010x}`, window {SPAN:#x} bytes. Core clock "
        f"{rm.clk_hz} Hz: every period/timeout/timestamp is in cycles of it.",
        "",
        "Access: **RO** read-only (writes ignored) · **RW** read/write (marked **HC**: "
        "also cleared by hardware; a bus write in the same cycle wins for the bytes it "
        "strobes) · **W1C** sticky, "
        "write 1 to clear (a hardware set in the same cycle wins) · **WO** write-only "
        "action, reads 0. Reads have no side effects. An offset not listed answers "
        "**SLVERR** (read data 0, write ignored); so does a write to a register with no "
        "writable field.",
        "",
        "Constants: " + ", ".join(f"`{k}` = `{v:#x}`" for k, v in constants(rm).items()) + ".",
        "",
        "## Global registers",
        "",
        "| offset | name | access | reset | description |",
        "| --- | --- | --- | --- | --- |",
    ]

    def fields_table(r: Register) -> list[str]:
        lines = ["| bits | field | access | reset | description |", "| --- | --- | --- | --- | --- |"]
        for f in r.fields:
            bits = f"{f.lsb}" if f.width == 1 else f"{f.lsb + f.width - 1}:{f.lsb}"
            desc = f.desc + (" (signed)" if f.signed else "")
            if f.values:
                desc += "; " + ", ".join(f"{n}={v}" for n, v in f.values)
            if f.hw_clear:
                desc = "**HC** " + desc
            lines.append(f"| {bits} | {f.name} | {f.access} | {f.reset:#x} | {desc} |")
        return lines

    glob = [r for r in rm.registers if not r.group]
    for r in glob:
        out.append(f"| `{r.offset:#05x}` | {r.name} | {r.access} | `{r.reset:#010x}` | {r.desc} |")
    for a in rm.arrays:
        out += ["", f"## {a.name} channels", "",
                f"{a.count} channels; channel `n` register at `{a.base:#05x} + n*{a.stride:#x} + offset`.",
                "", "| offset | name | access | reset | description |", "| --- | --- | --- | --- | --- |"]
        for t in a.registers:
            out.append(f"| `+{t.offset:#04x}` | {a.name}n_{t.name} | {t.access} | `{t.reset:#010x}` | {t.desc} |")
    out += ["", "## Fields", ""]
    for r in glob:
        out += [f"### {r.name} (`{r.offset:#05x}`)", ""] + fields_table(r) + [""]
    for a in rm.arrays:
        for t in a.registers:
            out += [f"### {a.name}n_{t.name} (`+{t.offset:#04x}`)", ""] + fields_table(t) + [""]
    return "\n".join(out).rstrip() + "\n"


def generated_files() -> dict[str, str]:
    """For ``beearm.codegen``: the committed files derived from :data:`MAP`."""
    return {
        "fw/include/beearm/gen/regmap.h": c_header(MAP),
        "docs/regmap.md": markdown(MAP),
    }


def main(argv: Iterable[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m beearm.hw.regmap", description="beearm register map")
    ap.add_argument("--json", action="store_true", help="print the map as JSON")
    ap.add_argument("--pwm", type=int, default=6, help="PWM channel count")
    ap.add_argument("--qep", type=int, default=6, help="QEP channel count")
    args = ap.parse_args(list(argv) if argv is not None else None)
    try:
        rm = build_map(args.pwm, args.qep)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        json.dump(rm.to_dict(), sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(markdown(rm))
    return 0


if __name__ == "__main__":
    sys.exit(main())
