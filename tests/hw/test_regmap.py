"""The register map's derived forms (JSON, C header, Markdown) agree with the data.

The header is checked by *compiling* it and printing every macro from C, so the values a
firmware build sees are compared with hw/regmap.py, not a regex of the text.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beearm.hw import regmap
from beearm.paths import ROOT
from support import require_tool

RM = regmap.MAP


def test_self_describing_registers_come_first():
    first = [r.name for r in sorted(RM.registers, key=lambda r: r.offset)[:5]]
    assert first == ["ID", "VERSION", "CAPABILITY", "CLK_HZ", "SCRATCH"]
    assert RM["ID"].reset == regmap.ID_MAGIC
    cap = RM["CAPABILITY"]
    assert (cap.reset >> cap.field("PWM_CHANNELS").lsb) & 0xFF == 6
    assert (cap.reset >> cap.field("QEP_CHANNELS").lsb) & 0xFF == 6
    assert RM["CLK_HZ"].reset == 50_000_000


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 8), st.integers(1, 8), st.integers(1, 2**32 - 1))
def test_any_channel_count_is_a_valid_map(n_pwm, n_qep, clk):
    rm = regmap.build_map(n_pwm, n_qep, clk)
    offs = [r.offset for r in rm.registers]
    assert len(offs) == len(set(offs))
    assert all(0 <= o < regmap.SPAN and o % 4 == 0 for o in offs)
    for a in rm.arrays:
        n = n_pwm if a.name == "PWM" else n_qep
        assert a.count == n
        for ch in range(n):
            for t in a.registers:
                assert rm.chan(a.name, ch, t.name).offset == a.base + ch * a.stride + t.offset
    for r in rm.registers:
        used = 0
        for f in r.fields:
            assert not used & f.mask
            used |= f.mask


@pytest.mark.parametrize("args", [(0, 6), (6, 9)])
def test_bad_channel_counts_are_refused(args):
    with pytest.raises(ValueError):
        regmap.build_map(*args)


def test_bad_field_is_refused():
    with pytest.raises(ValueError):
        regmap.Field("X", 30, 4, "RW")
    with pytest.raises(ValueError):
        regmap.Field("X", 0, 2, "RW", reset=4)
    with pytest.raises(ValueError):
        regmap.Register("R", 0x2, "misaligned", (regmap.Field("X", 0, 1, "RO"),))
    with pytest.raises(ValueError):
        regmap.Register("R", 0x0, "overlap", (regmap.Field("X", 0, 2, "RO"), regmap.Field("Y", 1, 1, "RO")))


def test_json_matches_data():
    out = subprocess.run([sys.executable, "-m", "beearm.hw.regmap", "--json"],
                         capture_output=True, text=True, check=True).stdout
    d = json.loads(out)
    assert d["base"] == 0xFF200000
    assert len(d["registers"]) == len(RM.registers)
    for jr, r in zip(d["registers"], RM.registers):
        assert (jr["name"], jr["offset"], jr["access"], jr["reset"]) == (r.name, r.offset, r.access, r.reset)
        assert [(f["name"], f["lsb"], f["width"], f["access"]) for f in jr["fields"]] == \
               [(f.name, f.lsb, f.width, f.access) for f in r.fields]


def test_json_cli_rejects_bad_counts():
    p = subprocess.run([sys.executable, "-m", "beearm.hw.regmap", "--json", "--pwm", "0"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "error" in p.stderr


def _c_macros(tmp_path) -> dict[str, int]:
    """Compile a program printing every macro of the committed header; return name->value."""
    cc = require_tool("gcc")  # skip locally, fail under CI (tests/support.py)
    header = ROOT / "fw/include/beearm/gen/regmap.h"
    names = re.findall(r"^#define (BEEARM_\w+) ", header.read_text(), re.M)
    funcs = re.findall(r"^#define (BEEARM_\w+)\(ch\)", header.read_text(), re.M)
    src = ['#include <stdio.h>', '#include "beearm/gen/regmap.h"', "int main(void) {"]
    for n in names:
        src.append(f'  printf("{n} %lu\\n", (unsigned long)({n}));')
    for n in funcs:
        for ch in range(6):
            src.append(f'  printf("{n}({ch}) %lu\\n", (unsigned long)({n}({ch})));')
    src += ["  return 0;", "}"]
    c = tmp_path / "dump.c"
    c.write_text("\n".join(src) + "\n")
    exe = tmp_path / "dump"
    subprocess.run([cc, "-std=c11", "-Wall", "-Wextra", "-Werror", "-Wconversion",
                    "-I", str(ROOT / "fw/include"), str(c), "-o", str(exe)], check=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    return {k: int(v) for k, v in (line.split() for line in out.splitlines())}


def test_c_header_matches_data(tmp_path):
    mac = _c_macros(tmp_path)
    assert mac["BEEARM_REG_BASE"] == regmap.HPS_LW_BRIDGE_BASE
    assert mac["BEEARM_ID_MAGIC"] == regmap.ID_MAGIC
    assert mac["BEEARM_WDOG_PET_MAGIC"] == regmap.WDOG_PET_MAGIC
    checked = 0
    for r in RM.registers:
        if r.group:
            a = RM.array(r.group)
            assert mac[f"BEEARM_{a.name}_{r.base_name}({r.channel})"] == r.offset
            prefix = f"BEEARM_{a.name}_{r.base_name}"
        else:
            assert mac[f"BEEARM_{r.name}_OFFSET"] == r.offset
            prefix = f"BEEARM_{r.name}"
        assert mac[f"{prefix}_RESET"] == r.reset
        for f in r.fields:
            assert mac[f"{prefix}_{f.name}_MASK"] == f.mask
            assert mac[f"{prefix}_{f.name}_SHIFT"] == f.lsb
            for vname, v in f.values:
                assert mac[f"{prefix}_{f.name}_{vname}"] == v
        checked += 1
    assert checked == len(RM.registers)
    for a in RM.arrays:
        assert mac[f"BEEARM_{a.name}_CHANNELS"] == a.count
        assert mac[f"BEEARM_{a.name}_STRIDE"] == a.stride


def test_markdown_lists_every_register_and_field():
    md = (ROOT / "docs/regmap.md").read_text()
    rows = {}
    for line in md.splitlines():
        m = re.match(r"\| `\+?(0x[0-9a-f]+)` \| (\w+) \| (\w+) \| `(0x[0-9a-f]+)` \|", line)
        if m:
            rows[m.group(2)] = (int(m.group(1), 16), m.group(3), int(m.group(4), 16))
    for r in RM.registers:
        key = f"{r.group}n_{r.base_name}" if r.group else r.name
        off = r.offset - RM.array(r.group).base - r.channel * RM.array(r.group).stride if r.group else r.offset
        assert rows[key] == (off, r.access, r.reset), key
        for f in r.fields:
            assert re.search(rf"\| {f.name} \| {f.access} \|", md), (key, f.name)
