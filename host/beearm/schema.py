"""The schema framework every layout shared between hw, fw and host is written in.

Three single sources describe bytes and bits that C, Python, RTL and the docs must agree
on: the wire protocol's messages (``beearm.wire.spec``), the controller table image
(``beearm.tables``) and the FPGA register map (``beearm.hw.regmap``).  They are written
with the same four pieces, defined here once:

``Field``     a little-endian scalar (or ``count`` consecutive scalars) of a ``KINDS``
              kind, with its unit or Q-format, documentation, an optional inclusive range
              and enumeration, and a validity rule in words; kind ``"bytes"`` is a
              variable-length tail (protocol bodies only);
``Layout``    fields packed back to back with no padding — a protocol body, a table block:
              offsets, size, ``struct`` format, pack/unpack, a JSON description;
``BitField``  a bit range of a 32-bit register with its access type and reset value;
``Enum``      named integer values with their meanings (NAK reasons, states, encodings).

Each single source keeps its own emitters (the C header and the Markdown tables it
generates differ in what they need), but they read these objects, so an offset, a size
or a range has exactly one definition.  ``python -m beearm.codegen --schemas`` dumps all
three as JSON.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import NamedTuple


class Kind(NamedTuple):
    code: str   # struct format code
    ctype: str  # C type
    size: int   # bytes
    min: int
    max: int


KINDS: dict[str, Kind] = {
    "u8": Kind("B", "uint8_t", 1, 0, 0xFF),
    "i8": Kind("b", "int8_t", 1, -0x80, 0x7F),
    "u16": Kind("H", "uint16_t", 2, 0, 0xFFFF),
    "i16": Kind("h", "int16_t", 2, -0x8000, 0x7FFF),
    "u32": Kind("I", "uint32_t", 4, 0, 0xFFFFFFFF),
    "i32": Kind("i", "int32_t", 4, -0x80000000, 0x7FFFFFFF),
    "u64": Kind("Q", "uint64_t", 8, 0, 0xFFFFFFFFFFFFFFFF),
    "i64": Kind("q", "int64_t", 8, -0x8000000000000000, 0x7FFFFFFFFFFFFFFF),
}
BYTES = "bytes"  # a variable-length byte tail (last field of a layout only)


@dataclass(frozen=True)
class Field:
    """``count`` consecutive little-endian scalars of ``kind`` (or a byte tail)."""

    name: str
    kind: str
    unit: str = ""       # physical unit or Q-format ("rad Q16.16", "Q2.30", "ns", "—")
    doc: str = ""
    count: int = 1
    lo: int | None = None  # inclusive range every element must lie in (default: the kind's)
    hi: int | None = None
    enum: str | None = None  # name of the Enum the values must belong to
    valid: str = ""          # a validity rule in words, where a range does not say it

    def __post_init__(self):
        if self.kind != BYTES and self.kind not in KINDS:
            raise ValueError(f"field {self.name}: kind {self.kind!r} not in {sorted(KINDS)} or 'bytes'")
        if self.count < 1:
            raise ValueError(f"field {self.name}: count {self.count} < 1")

    @property
    def size(self) -> int:
        """Bytes of the fixed part (0 for a byte tail)."""
        return 0 if self.kind == BYTES else KINDS[self.kind].size * self.count

    @property
    def ctype(self) -> str:
        return "uint8_t" if self.kind == BYTES else KINDS[self.kind].ctype

    @property
    def struct_code(self) -> str:
        """``struct`` format of the field (no byte order prefix; "" for a tail)."""
        return "" if self.kind == BYTES else f"{self.count}{KINDS[self.kind].code}"

    @property
    def bounds(self) -> tuple[int, int]:
        """Inclusive range every element must lie in (the kind's range if none given)."""
        if self.kind == BYTES:
            return (0, 0xFF)
        k = KINDS[self.kind]
        return (k.min if self.lo is None else self.lo, k.max if self.hi is None else self.hi)

    def to_dict(self) -> dict:
        d = {"name": self.name, "kind": self.kind, "count": self.count, "size": self.size,
             "unit": self.unit, "doc": self.doc}
        if self.kind != BYTES:
            d["range"] = list(self.bounds)
        if self.enum:
            d["enum"] = self.enum
        if self.valid:
            d["valid"] = self.valid
        return d


@dataclass(frozen=True)
class Layout:
    """Fields packed back to back, little-endian, no padding (``cstruct``: the C struct
    the firmware decodes it into, where there is one)."""

    name: str
    fields: tuple[Field, ...]
    cstruct: str = ""

    def __post_init__(self):
        names = [f.name for f in self.fields]
        if len(set(names)) != len(names):
            raise ValueError(f"layout {self.name}: duplicate field names")
        if any(f.kind == BYTES for f in self.fields[:-1]):
            raise ValueError(f"layout {self.name}: a byte tail must be the last field")

    def offsets(self) -> list[tuple[Field, int]]:
        out, off = [], 0
        for f in self.fields:
            out.append((f, off))
            off += f.size
        return out

    @property
    def size(self) -> int:
        """Bytes of the fixed part."""
        return sum(f.size for f in self.fields)

    @property
    def has_tail(self) -> bool:
        return bool(self.fields) and self.fields[-1].kind == BYTES

    @property
    def struct_format(self) -> str:
        """``struct`` format of the fixed part (little-endian, no padding)."""
        return "<" + "".join(f.struct_code for f in self.fields)

    def pack(self, values: dict) -> bytes:
        """The fixed part from ``values`` (name → scalar, or a sequence for count > 1)."""
        out = bytearray()
        for f in self.fields:
            if f.kind == BYTES:
                continue
            v = values[f.name]
            vs = list(v) if f.count > 1 else [v]
            if len(vs) != f.count:
                raise ValueError(f"{self.name}.{f.name}: {len(vs)} values, schema has {f.count}")
            out += struct.pack("<" + f.struct_code, *vs)
        return bytes(out)

    def unpack(self, buf: bytes, off: int = 0) -> dict:
        """name → scalar (or list for count > 1) of the fixed part at ``buf[off:]``."""
        vals = {}
        for f, o in self.offsets():
            if f.kind == BYTES:
                continue
            vs = struct.unpack_from("<" + f.struct_code, buf, off + o)
            vals[f.name] = list(vs) if f.count > 1 else vs[0]
        return vals

    def to_dict(self) -> dict:
        d = {"name": self.name, "size": self.size,
             "fields": [{**f.to_dict(), "offset": o} for f, o in self.offsets()]}
        if self.cstruct:
            d["cstruct"] = self.cstruct
        return d


REGISTER_BITS = 32
ACCESS = ("RO", "RW", "W1C", "WO")


@dataclass(frozen=True)
class BitField:
    """Bits [lsb, lsb + width) of a 32-bit register."""

    name: str
    lsb: int
    width: int
    access: str  # ACCESS
    reset: int = 0
    desc: str = ""
    signed: bool = False
    values: tuple[tuple[str, int], ...] = ()  # enumerated encodings (name, value)
    hw_clear: bool = False  # RW field that hardware may clear (beearm.hw.regmap)

    def __post_init__(self):
        if self.access not in ACCESS:
            raise ValueError(f"field {self.name}: access {self.access!r} not in {ACCESS}")
        if self.hw_clear and self.access != "RW":
            raise ValueError(f"field {self.name}: only an RW field can be hardware-cleared")
        if not (0 <= self.lsb and self.width >= 1 and self.lsb + self.width <= REGISTER_BITS):
            raise ValueError(f"field {self.name}: bits [{self.lsb}+:{self.width}] outside 32")
        if not 0 <= self.reset < (1 << self.width):
            raise ValueError(f"field {self.name}: reset {self.reset:#x} does not fit {self.width} bits")
        for vname, v in self.values:
            if not 0 <= v < (1 << self.width):
                raise ValueError(f"field {self.name}: value {vname}={v} does not fit")

    @property
    def mask(self) -> int:
        return ((1 << self.width) - 1) << self.lsb

    def to_dict(self) -> dict:
        d = {"name": self.name, "lsb": self.lsb, "width": self.width, "access": self.access,
             "reset": self.reset, "signed": self.signed, "hw_clear": self.hw_clear,
             "description": self.desc}
        if self.values:
            d["values"] = dict(self.values)
        return d


@dataclass(frozen=True)
class Enum:
    """Named values (C: ``BK_<NAME>_<VALUE>``) with what each means."""

    name: str
    doc: str
    values: tuple[tuple[str, int, str], ...] = field(default_factory=tuple)

    def by_value(self) -> dict[int, tuple[str, str]]:
        return {v: (n, d) for n, v, d in self.values}

    def to_dict(self) -> dict:
        return {"name": self.name, "doc": self.doc,
                "values": [{"name": n, "value": v, "doc": d} for n, v, d in self.values]}
