"""DE1-SoC integration: GPIO pin plan, Quartus project, Platform Designer component.

System structure (the usual Cyclone V SoC flow):

* ``beearm_core`` (hw/core.py, the shipped Verilog) is a Platform Designer component
  (``ip/beearm/beearm_core_hw.tcl``): AXI4-Lite slave ``s_axi`` (12-bit, 4 KiB), clock
  ``clk`` (50 MHz), active-high synchronous reset ``rst``, interrupt sender ``irq`` and a
  conduit ``pins`` (drive and encoder pins).
* In Platform Designer (``soc_system.qsys``, made once by hand, see the generated README)
  the HPS's lightweight HPS-to-FPGA bridge ``h2f_lw_axi_master`` drives ``s_axi`` at
  offset 0 (HPS address 0xFF200000, ``regmap.HPS_LW_BRIDGE_BASE``) and ``irq`` goes to the
  HPS ``f2h_irq0`` receiver, IRQ 0 (GIC SPI 40 = interrupt ID 72).  Exported conduits:
  ``memory`` and ``hps_io`` (HPS), ``beearm_pins`` (ours).
* ``beearm_de1soc`` (this module, elaborated on amaranth-boards' ``DE1SoCPlatform``) is the
  Quartus top level: it instantiates ``soc_system`` and wires the exported conduits to
  the board pins below.

GPIO pin plan (3.3-V LVTTL; DE1-SoC manual numbering GPIO_x[d], header pin in brackets;
header pins 11/12 are 5 V/GND and 29/30 are 3.3 V/GND): drive k uses GPIO_0 D[3k..3k+2]
as A (PWM or IN1), B (DIR, ~PWM or IN2), EN; encoder k uses GPIO_1 D[3k..3k+2] as
A, B, Z, with the FPGA's weak pull-ups on (open-collector encoders).  D18..D35 of both
headers stay free.  :func:`pin_plan` is the table (docs/de1soc_pins.md is generated
from it).

HPS dedicated pins (DDR3, SD card, UART): locations from the DE1-SoC pin table; their
I/O standards and terminations come from Platform Designer's generated
``hps_sdram_p0_pin_assignments.tcl`` (run it once, see README).  Ethernet and USB of the
HPS are not routed (add them to ``hps_io`` if Linux needs them).

Quartus itself is not available here: ``make quartus`` writes the project; compiling it
needs Quartus Prime 18.1+ (Lite is enough for the 5CSEMA5) on a machine that has it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from amaranth import Cat, Elaboratable, Module
from amaranth.build import Attrs, Pins, Resource, Subsignal
from amaranth.hdl import Instance
from amaranth.lib import io
from amaranth_boards.de1_soc import DE1SoCPlatform

from beearm.hw import regmap as rmod
from beearm.hw.core import Core
from beearm.hw.verilog import emit

TOP = "beearm_de1soc"
CORE = "beearm_core"
N_DRIVES = N_ENCODERS = 6
LVTTL = "3.3-V LVTTL"


def header_pin(d: int) -> int:
    """40-pin header position of GPIO D[d] (skipping the power pins 11, 12, 29, 30)."""
    if not 0 <= d <= 35:
        raise ValueError(f"GPIO D[{d}] does not exist (0..35)")
    return d + 1 if d < 10 else d + 3 if d < 26 else d + 5


DRIVE_ROLES = ("a", "b", "en")
ENCODER_ROLES = ("a", "b", "z")


def pin_plan() -> list[dict]:
    """Every GPIO signal: function, header, GPIO index, header pin, FPGA pin."""
    conns = DE1SoCPlatform().connectors
    rows = []
    for kind, hdr, n, roles in (("drive", 0, N_DRIVES, DRIVE_ROLES),
                                ("encoder", 1, N_ENCODERS, ENCODER_ROLES)):
        for k in range(n):
            for j, role in enumerate(roles):
                d = 3 * k + j
                hp = header_pin(d)
                rows.append({"kind": kind, "channel": k, "role": role, "header": f"GPIO_{hdr}",
                             "gpio": d, "header_pin": hp,
                             "fpga_pin": conns[("gpio", hdr)].mapping[str(hp)]})
    return rows


def _gpio_resources() -> list[Resource]:
    res = []
    for k in range(N_DRIVES):
        res.append(Resource("drive", k, *[
            Subsignal(role, Pins(str(header_pin(3 * k + j)), dir="o", conn=("gpio", 0)))
            for j, role in enumerate(DRIVE_ROLES)], Attrs(io_standard=LVTTL)))
    for k in range(N_ENCODERS):
        res.append(Resource("encoder", k, *[
            Subsignal(role, Pins(str(header_pin(3 * k + j)), dir="i", conn=("gpio", 1)))
            for j, role in enumerate(ENCODER_ROLES)],
            Attrs(io_standard=LVTTL, WEAK_PULL_UP_RESISTOR="ON")))
    return res


# HPS dedicated pins (DE1-SoC pin table).  name -> (pins, dir, Platform Designer port).
HPS_DDR3 = {
    "a": ("F26 G30 F28 F30 J25 J27 F29 E28 H27 G26 D29 C30 B30 C29 H25", "o", "memory_mem_a"),
    "ba": ("E29 J24 J23", "o", "memory_mem_ba"),
    "ck": ("M23", "o", "memory_mem_ck"),
    "ck_n": ("L23", "o", "memory_mem_ck_n"),
    "cke": ("L29", "o", "memory_mem_cke"),
    "cs_n": ("H24", "o", "memory_mem_cs_n"),
    "ras_n": ("D30", "o", "memory_mem_ras_n"),
    "cas_n": ("E27", "o", "memory_mem_cas_n"),
    "we_n": ("C28", "o", "memory_mem_we_n"),
    "reset_n": ("P30", "o", "memory_mem_reset_n"),
    "dq": ("K23 K22 H30 G28 L25 L24 J30 J29 K26 L26 K29 K27 M26 M27 L28 M30 "
           "U26 T26 N29 N28 P26 P27 N27 R29 P24 P25 T29 T28 R27 R26 V30 W29", "io", "memory_mem_dq"),
    "dqs": ("N18 N25 R19 R22", "io", "memory_mem_dqs"),
    "dqs_n": ("M19 N24 R18 R21", "io", "memory_mem_dqs_n"),
    "odt": ("H28", "o", "memory_mem_odt"),
    "dm": ("K28 M28 R28 W30", "o", "memory_mem_dm"),
    "rzq": ("D27", "i", "memory_oct_rzqin"),
}
HPS_IO = {
    "sd_clk": ("A16", "o", "hps_io_hps_io_sdio_inst_CLK"),
    "sd_cmd": ("F18", "io", "hps_io_hps_io_sdio_inst_CMD"),
    "sd_d0": ("G18", "io", "hps_io_hps_io_sdio_inst_D0"),
    "sd_d1": ("C17", "io", "hps_io_hps_io_sdio_inst_D1"),
    "sd_d2": ("D17", "io", "hps_io_hps_io_sdio_inst_D2"),
    "sd_d3": ("B16", "io", "hps_io_hps_io_sdio_inst_D3"),
    "uart_rx": ("B25", "i", "hps_io_hps_io_uart0_inst_RX"),
    "uart_tx": ("C25", "o", "hps_io_hps_io_uart0_inst_TX"),
}


def _hps_resources() -> list[Resource]:
    return [
        Resource("hps_ddr3", 0, *[Subsignal(n, Pins(p, dir=d)) for n, (p, d, _q) in HPS_DDR3.items()]),
        Resource("hps_io", 0, *[Subsignal(n, Pins(p, dir=d), Attrs(io_standard=LVTTL))
                                for n, (p, d, _q) in HPS_IO.items()]),
    ]


def platform() -> DE1SoCPlatform:
    plat = DE1SoCPlatform()
    plat.add_resources(_gpio_resources() + _hps_resources())
    return plat


# The conduit of beearm_core as Platform Designer exports it (instance beearm_0, export
# name beearm_pins): soc_system port = f"beearm_pins_{role}".
CONDUIT = {"drv_a": "o", "drv_b": "o", "drv_en": "o", "enc_a": "i", "enc_b": "i", "enc_z": "i"}


class DE1SoCTop(Elaboratable):
    """Quartus top level: soc_system (HPS + beearm_core) wired to the board."""

    def elaborate(self, plat):
        m = Module()

        def buf(direction, port):
            b = io.Buffer(direction, port)
            m.submodules += b
            return b

        clk = buf("i", plat.request("clk50", 0, dir="-"))
        key0 = buf("i", plat.request("button", 0, dir="-"))  # KEY0: .i = pressed
        drives = [plat.request("drive", k, dir="-") for k in range(N_DRIVES)]
        encs = [plat.request("encoder", k, dir="-") for k in range(N_ENCODERS)]
        ddr = plat.request("hps_ddr3", 0, dir="-")
        hio = plat.request("hps_io", 0, dir="-")
        ports = {"i_clk_clk": clk.i, "i_reset_reset_n": ~key0.i}
        for role in DRIVE_ROLES:
            ports[f"o_beearm_pins_drv_{role}"] = Cat(*[buf("o", getattr(d, role)).o for d in drives])
        for role in ENCODER_ROLES:
            ports[f"i_beearm_pins_enc_{role}"] = Cat(*[buf("i", getattr(e, role)).i for e in encs])
        for table, res in ((HPS_DDR3, ddr), (HPS_IO, hio)):
            for n, (_p, d, qname) in table.items():
                ports[f"{d}_{qname}"] = getattr(res, n).io

        m.submodules.soc = Instance("soc_system", **ports)
        return m


# -- Platform Designer component -------------------------------------------------------

def hw_tcl(core) -> str:
    """``beearm_core_hw.tcl``: the component for ``core`` (a hw.core.Core)."""
    sig = core.signature.members
    lines = [
        "# GENERATED by `make quartus` from hw/de1soc.py -- do not edit.",
        "# Platform Designer component: beearm motor I/O (AXI4-Lite slave, IRQ, pins).",
        "package require -exact qsys 16.1",
        "",
        f"set_module_property NAME {CORE}",
        f"set_module_property VERSION {rmod.VERSION_MAJOR}.{rmod.VERSION_MINOR}",
        'set_module_property DISPLAY_NAME "beearm core (6 PWM, 6 QEP, tick, watchdog)"',
        'set_module_property GROUP "beearm"',
        "set_module_property EDITABLE false",
        "set_module_property INTERNAL false",
        "",
        "add_fileset QUARTUS_SYNTH QUARTUS_SYNTH \"\" \"\"",
        f"set_fileset_property QUARTUS_SYNTH TOP_LEVEL {CORE}",
        f"add_fileset_file {CORE}.v VERILOG PATH {CORE}.v TOP_LEVEL_FILE",
        "add_fileset SIM_VERILOG SIM_VERILOG \"\" \"\"",
        f"set_fileset_property SIM_VERILOG TOP_LEVEL {CORE}",
        f"add_fileset_file {CORE}.v VERILOG PATH {CORE}.v",
        "",
        "add_interface clock clock end",
        f"set_interface_property clock clockRate {rmod.CLK_HZ}",
        "add_interface_port clock clk clk Input 1",
        "",
        "add_interface reset reset end",
        "set_interface_property reset associatedClock clock",
        "set_interface_property reset synchronousEdges DEASSERT",
        "add_interface_port reset rst reset Input 1",
        "",
        "add_interface s_axi axi4lite end",
        "set_interface_property s_axi associatedClock clock",
        "set_interface_property s_axi associatedReset reset",
        "set_interface_property s_axi readAcceptanceCapability 1",
        "set_interface_property s_axi writeAcceptanceCapability 1",
        "set_interface_property s_axi combinedAcceptanceCapability 1",
        "set_interface_property s_axi readDataReorderingDepth 1",
    ]
    for name, member in sig.items():
        if name.startswith("s_axi_"):
            role = name[len("s_axi_"):]
            d = "Input" if member.flow.name == "In" else "Output"
            lines.append(f"add_interface_port s_axi {name} {role} {d} {len(getattr(core, name))}")
    lines += [
        "",
        "add_interface irq interrupt end",
        "set_interface_property irq associatedAddressablePoint s_axi",
        "set_interface_property irq associatedClock clock",
        "set_interface_property irq associatedReset reset",
        "add_interface_port irq irq irq Output 1",
        "",
        "add_interface pins conduit end",
        "set_interface_property pins associatedClock \"\"",
    ]
    for name in CONDUIT:
        d = "Input" if sig[name].flow.name == "In" else "Output"
        lines.append(f"add_interface_port pins {name} {name} {d} {len(getattr(core, name))}")
    return "\n".join(lines) + "\n"


def qpf() -> str:
    return (f"# GENERATED by `make quartus` -- do not edit.\n"
            f"QUARTUS_VERSION = \"18.1\"\n"
            f"PROJECT_REVISION = \"{TOP}\"\n")


QSF_EXTRA = f"""
set_global_assignment -name FAMILY "Cyclone V"
set_global_assignment -name SDC_FILE {TOP}.sdc
set_global_assignment -name IP_SEARCH_PATHS "ip/**/*"
# soc_system: generated by Platform Designer from soc_system.qsys (see README.md)
set_global_assignment -name QIP_FILE soc_system/synthesis/soc_system.qip
"""

SDC_EXTRA = """
derive_pll_clocks
derive_clock_uncertainty
# Encoder inputs are asynchronous (two-flop synchronisers in the core); drive outputs
# feed H-bridges with microsecond timing: neither has a timing relation to CLOCK_50.
set_false_path -from [get_ports {encoder_*}]
set_false_path -to [get_ports {drive_*}]
set_false_path -from [get_ports {button_0__io}]
"""


def readme(rows: list[dict]) -> str:
    base = rmod.HPS_LW_BRIDGE_BASE
    out = [
        "# beearm DE1-SoC Quartus project (generated by `make quartus`)",
        "",
        "Quartus is not installed where this was generated: nothing here has been compiled.",
        "Needs Quartus Prime 18.1 or newer (Lite covers the 5CSEMA5F31C6).",
        "",
        "## Files",
        "",
        f"* `{TOP}.qpf`, `{TOP}.qsf`, `{TOP}.sdc`, `{TOP}.v`: top level (amaranth-boards"
        " DE1SoCPlatform pins, GPIO pin plan below) instantiating `soc_system`.",
        f"* `ip/beearm/{CORE}.v`: the core (the Verilog the cocotb benches test).",
        f"* `ip/beearm/{CORE}_hw.tcl`: its Platform Designer component (found through the"
        " project's `ip/**` search path).",
        "",
        "## Make soc_system.qsys once in Platform Designer",
        "",
        "1. New system `soc_system` in this directory. Add *Clock Source* `clk_0`"
        " (50 MHz, export `clk` and `reset`).",
        "2. Add *Arria V/Cyclone V Hard Processor System* `hps_0` with the DE1-SoC DDR3"
        " settings (as in Terasic's GHRD); enable the **lightweight HPS-to-FPGA** bridge"
        " (FPGA-to-HPS interrupts on), SD/MMC and UART0 on HPS I/O. Export `memory` and"
        " `hps_io` (the Verilog top expects those names).",
        f"3. Add `beearm core` (group beearm) as `beearm_0`. Connect `clk_0.clk` to its"
        f" `clock` and to `hps_0.h2f_lw_axi_clock`; `clk_0.clk_reset` to its `reset`;"
        f" `hps_0.h2f_lw_axi_master` to `beearm_0.s_axi` at base **0x0** (the bridge"
        f" window starts at HPS address {base:#010x}, so the registers are at"
        f" {base:#010x} + offset, `BEEARM_REG_BASE` in fw/include/beearm/gen/regmap.h).",
        "4. Connect `beearm_0.irq` to `hps_0.f2h_irq0` with IRQ number **0** (GIC SPI 40,"
        " interrupt ID 72 on the Cortex-A9 GIC).",
        "5. Export `beearm_0.pins` as **`beearm_pins`**. Generate HDL (Verilog)."
        " Platform Designer adapts the AXI3 bridge to the AXI4-Lite slave.",
        "6. Run `hps_sdram_p0_pin_assignments.tcl` (Tools > Tcl Scripts) after the first"
        " Analysis & Synthesis, then compile (GUI, or `build_beearm_de1soc.sh`: quartus_map,"
        " fit, asm, sta). Reset: KEY0.",
        "",
        "## GPIO pin plan",
        "",
        "| function | header | GPIO | header pin | FPGA pin |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        out.append(f"| {r['kind']} {r['channel']} {r['role'].upper()} | {r['header']} | "
                   f"D{r['gpio']} | {r['header_pin']} | PIN_{r['fpga_pin']} |")
    return "\n".join(out) + "\n"


def pins_markdown() -> str:
    text = readme(pin_plan())
    table = text[text.index("## GPIO pin plan"):]
    return ("# DE1-SoC GPIO pin plan\n\n<!-- GENERATED by `make generate` from hw/de1soc.py -- do not"
            " edit. -->\n\nDrives on GPIO_0 (JP1), encoders on GPIO_1 (JP2), 3.3-V LVTTL; encoder"
            " inputs have the FPGA weak pull-ups on. Drive pins: A = PWM (PWM_DIR, LAP) or IN1,"
            " B = DIR, ~PWM or IN2, EN = enable; all low while disarmed or after a watchdog"
            " bite.\n\n" + table.split("\n", 2)[2])


def generated_files() -> dict[str, str]:
    return {"docs/de1soc_pins.md": pins_markdown()}


def build_project(out: Path) -> Path:
    """Write the Quartus project to ``out`` (see module doc); returns ``out``."""

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plat = platform()
    plan = plat.build(DE1SoCTop(), name=TOP, do_build=False,
                      add_settings=QSF_EXTRA, add_constraints=SDC_EXTRA)
    for fname, content in plan.files.items():
        p = out / fname
        p.write_bytes(content if isinstance(content, bytes) else content.encode())
    (out / f"{TOP}.qpf").write_text(qpf())
    ip = out / "ip" / "beearm"
    core = Core()
    ip.mkdir(parents=True, exist_ok=True)
    (ip / f"{CORE}_hw.tcl").write_text(hw_tcl(core))
    emit(core, CORE, ip)
    (out / "README.md").write_text(readme(pin_plan()))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m beearm.hw.de1soc",
                                 description="write the DE1-SoC Quartus project")
    ap.add_argument("--out", default="build/quartus", help="output directory")
    args = ap.parse_args(argv)
    out = build_project(Path(args.out))
    print(f"wrote Quartus project to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
