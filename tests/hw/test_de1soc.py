"""`make quartus` output, checked without Quartus: files present, every pin a real ball of
the 5CSEMA5F31C6 package and of the board's table, no pin used twice, the Platform
Designer component names exactly the core's ports, the top level wires every conduit."""

from __future__ import annotations

import re

import pytest
from amaranth_boards.de1_soc import DE1SoCPlatform

from beearm.hw import de1soc, regmap
from beearm.hw.core import Core

# FBGA-896 (F31) ball names: rows A..AK without I, O, Q, S, X, Z (JEDEC), columns 1..30.
_ROWS = [r for r in "ABCDEFGHJKLMNPRTUVWY"] + ["A" + r for r in "ABCDEFGHJK"]
BALLS = {f"{r}{c}" for r in _ROWS for c in range(1, 31)}


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    return de1soc.build_project(tmp_path_factory.mktemp("quartus"))


def _qsf_pins(qsf: str) -> dict[str, str]:
    pins = {}
    for m in re.finditer(r'set_location_assignment -to "([^"]+)" PIN_(\w+)', qsf):
        port, pin = m.groups()
        assert port not in pins, f"{port} placed twice"
        pins[port] = pin
    return pins


def _board_pins() -> set[str]:
    plat = DE1SoCPlatform()
    out = set()
    for conn in plat.connectors.values():
        out |= {p for p in conn.mapping.values()}
    for res in plat.resources.values():
        stack = [res]
        while stack:
            x = stack.pop()
            ios = getattr(x, "ios", None)
            if ios:
                stack.extend(ios)
            names = getattr(x, "names", None)
            if names:
                out |= set(names)
    return out


def test_files_generated(project):
    for rel in ("beearm_de1soc.qpf", "beearm_de1soc.qsf", "beearm_de1soc.sdc",
                "beearm_de1soc.v", "README.md", "ip/beearm/beearm_core.v",
                "ip/beearm/beearm_core_hw.tcl"):
        assert (project / rel).stat().st_size > 0, rel
    qsf = (project / "beearm_de1soc.qsf").read_text()
    assert "set_global_assignment -name DEVICE 5CSEMA5F31C6" in qsf
    assert "soc_system.qip" in qsf
    assert 'PROJECT_REVISION = "beearm_de1soc"' in (project / "beearm_de1soc.qpf").read_text()
    sdc = (project / "beearm_de1soc.sdc").read_text()
    assert re.search(r"create_clock .*-period 20\.0", sdc)
    assert "Quartus is not installed" in (project / "README.md").read_text()


def test_every_pin_valid_and_used_once(project):
    pins = _qsf_pins((project / "beearm_de1soc.qsf").read_text())
    board = _board_pins()
    hps = {p for table in (de1soc.HPS_DDR3, de1soc.HPS_IO) for v in table.values() for p in v[0].split()}
    assert len(set(pins.values())) == len(pins), "a ball carries two ports"
    for port, pin in pins.items():
        assert pin in BALLS, f"{port}: {pin} is no F31 ball"
        if port.startswith(("drive_", "encoder_", "clk50_", "button_")):
            assert pin in board, f"{port}: {pin} is not in the DE1-SoC platform table"
        else:
            assert port.startswith(("hps_ddr3_", "hps_io_")) and pin in hps, port
    assert not hps & board, "an HPS-dedicated pin collides with an FPGA pin of the board"
    n_gpio = sum(p.startswith(("drive_", "encoder_")) for p in pins)
    assert n_gpio == 3 * de1soc.N_DRIVES + 3 * de1soc.N_ENCODERS


def test_pin_plan_matches_header_and_qsf(project):
    pins = _qsf_pins((project / "beearm_de1soc.qsf").read_text())
    plat = DE1SoCPlatform()
    for row in de1soc.pin_plan():
        port = f"{row['kind']}_{row['channel']}__{row['role']}__io"
        assert pins[port] == row["fpga_pin"]
        conn = plat.connectors[("gpio", int(row["header"][-1]))]
        assert conn.mapping[str(row["header_pin"])] == row["fpga_pin"]
        assert row["header_pin"] not in (11, 12, 29, 30)


def test_header_pin_numbering():
    assert [de1soc.header_pin(d) for d in (0, 9, 10, 25, 26, 35)] == [1, 10, 13, 28, 31, 40]
    with pytest.raises(ValueError):
        de1soc.header_pin(36)


def test_hw_tcl_names_the_core_ports(project):
    tcl = (project / "ip/beearm/beearm_core_hw.tcl").read_text()
    got = {}
    for m in re.finditer(r"^add_interface_port (\w+) (\w+) (\w+) (Input|Output) (\d+)$", tcl, re.M):
        iface, port, role, d, w = m.groups()
        assert port not in got, f"{port} listed twice"
        got[port] = (iface, d, int(w))
    core = Core()
    core._MustUse__silence = True  # inspected, never elaborated
    want = {"clk": ("clock", "Input", 1), "rst": ("reset", "Input", 1)}
    for name, member in core.signature.members.items():
        iface = "s_axi" if name.startswith("s_axi_") else "irq" if name == "irq" else "pins"
        want[name] = (iface, "Input" if member.flow.name == "In" else "Output", len(getattr(core, name)))
    assert got == want
    v = (project / "ip/beearm/beearm_core.v").read_text()
    header = v[v.index("module beearm_core("):v.index(");", v.index("module beearm_core("))]
    assert set(re.findall(r"\w+", header)[2:]) == set(want)
    assert "add_interface s_axi axi4lite end" in tcl and "add_interface irq interrupt end" in tcl
    assert f"clockRate {regmap.CLK_HZ}" in tcl


def test_top_wires_every_conduit(project):
    top = (project / "beearm_de1soc.v").read_text()
    inst = top[top.index("soc_system soc ("):]
    inst = inst[:inst.index(");")]
    conns = dict(re.findall(r"\.(\w+)\(([^)]*)\)", inst))
    for name in de1soc.CONDUIT:
        assert conns.get(f"beearm_pins_{name}", "").strip(), name
    for table in (de1soc.HPS_DDR3, de1soc.HPS_IO):
        for _p, _d, qname in table.values():
            assert conns.get(qname, "").strip(), qname
    assert conns["clk_clk"].strip() and conns["reset_reset_n"].strip()
