"""The one schema framework (beearm.schema) under the protocol, the table image and the
register map: layouts pack and unpack what they describe, the three sources are written
in it, and its JSON dump agrees with the C the firmware is built from (offsets, sizes,
masks read back out of the generated headers, not recomputed)."""

from __future__ import annotations

import json
import re
import struct
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beearm import schema, tables
from beearm.hw import regmap
from beearm.paths import FW_INCLUDE_GEN
from beearm.wire import spec as protocol_spec

LAYOUTS = [tables.HEADER, tables.CONTROLLER, tables.LIMITS, tables.FUZZY] + [m.body for m in protocol_spec.MESSAGES]


def _defines(header: str) -> dict[str, int]:
    text = (FW_INCLUDE_GEN / header).read_text()
    return {m[1]: int(m[2], 0) for m in re.finditer(r"#define (\w+) (0x[0-9A-Fa-f]+|\d+)u?\b", text)}


def test_the_three_sources_use_the_framework():
    assert all(isinstance(f, schema.Field) for m in protocol_spec.MESSAGES for f in m.fields)
    assert all(isinstance(b, schema.Layout) for b in LAYOUTS)
    assert all(isinstance(f, schema.BitField) for r in regmap.MAP.registers for f in r.fields)
    assert all(isinstance(e, schema.Enum) for e in protocol_spec.ENUMS.values())


@pytest.mark.parametrize("layout", LAYOUTS, ids=lambda b: b.name)
def test_offsets_are_contiguous_and_match_struct(layout):
    off = 0
    for f, o in layout.offsets():
        assert o == off
        off += f.size
    assert off == layout.size == struct.calcsize(layout.struct_format)


@settings(max_examples=60, deadline=None)
@given(data=st.data(), index=st.integers(0, len(LAYOUTS) - 1))
def test_pack_unpack_round_trip(data, index):
    layout = LAYOUTS[index]
    values = {}
    for f in layout.fields:
        if f.kind == schema.BYTES:
            continue
        k = schema.KINDS[f.kind]
        draw = [data.draw(st.integers(k.min, k.max)) for _ in range(f.count)]
        values[f.name] = draw if f.count > 1 else draw[0]
    raw = layout.pack(values)
    assert len(raw) == layout.size
    assert raw == struct.pack(layout.struct_format, *[x for f in layout.fields if f.kind != schema.BYTES
                                                      for x in (values[f.name] if f.count > 1 else [values[f.name]])])
    assert layout.unpack(b"\x55" + raw, 1) == values


def test_field_and_layout_rules():
    with pytest.raises(ValueError):
        schema.Field("x", "u128")
    with pytest.raises(ValueError):
        schema.Layout("l", (schema.Field("a", "u8"), schema.Field("a", "u8")))
    with pytest.raises(ValueError):
        schema.Layout("l", (schema.Field("t", schema.BYTES), schema.Field("a", "u8")))
    with pytest.raises(ValueError):
        schema.BitField("x", 31, 2, "RW")
    assert schema.Field("q", "i32", lo=-5).bounds == (-5, 2**31 - 1)


def test_json_dump_agrees_with_the_generated_c():
    """Every number in ``python -m beearm.codegen --schemas`` that the firmware also holds is
    the number in the generated headers: table header offsets and sizes, body lengths of
    every message, register offsets."""
    out = subprocess.run([sys.executable, "-m", "beearm.codegen", "--schemas"], capture_output=True, text=True,
                         check=True).stdout
    d = json.loads(out)
    tl = _defines("table_layout.h")
    head = next(b for b in d["table"]["blocks"] if b["name"] == "header")
    assert head["size"] == tl["BK_TABLE_HEADER_SIZE"]
    for f in head["fields"]:
        assert tl[f"BK_TABLE_H_{f['name'].upper()}"] == f["offset"], f["name"]
    pid = _defines("protocol_ids.h")
    for m in d["protocol"]["messages"]:
        n = m["name"].upper()
        assert pid[f"BK_MSG_{n}_MIN_LEN"] == m["size"] + (1 if m["tail_max"] else 0), n
        assert pid[f"BK_MSG_{n}_MAX_LEN"] == m["size"] + m["tail_max"], n
    rm = _defines("regmap.h")
    text = (FW_INCLUDE_GEN / "regmap.h").read_text()
    per_channel = {m[1]: (m[2], int(m[4], 0)) for m in re.finditer(
        r"#define BEEARM_(\w+)\(ch\) \(BEEARM_(\w+)_BASE \+ \(unsigned\)\(ch\) \* BEEARM_(\w+)_STRIDE \+ (0x[0-9A-Fa-f]+)u\)",
        text)}
    regs = {r.name: r for r in regmap.MAP.registers}
    assert d["regmap"]["registers"]
    for rd in d["regmap"]["registers"]:
        r = regs[rd["name"]]
        if r.group:  # an array register: the per-channel macro's base + channel·stride + offset
            g, rel = per_channel[f"{r.group}_{r.base_name}"]
            c_off = rm[f"BEEARM_{g}_BASE"] + r.channel * rm[f"BEEARM_{g}_STRIDE"] + rel
            name = f"{r.group}_{r.base_name}"
        else:
            c_off, name = rm[f"BEEARM_{r.name}_OFFSET"], r.name
        assert c_off == rd["offset"], rd["name"]
        for f in rd["fields"]:
            mask = ((1 << f["width"]) - 1) << f["lsb"]
            assert rm[f"BEEARM_{name}_{f['name']}_MASK"] == mask, (name, f["name"])
    assert np.all([len(e["values"]) > 0 for e in d["protocol"]["enums"]])
