"""The board image executes: both Cortex-A9 images (FreeRTOS and kernel-less) booted on an
emulated Cortex-A9 MPCore (QEMU npcm750-evb, ``beearm.rig.emulate``), driven over their UART
exactly as a DE1-SoC is over its USB-UART.

* both HIL images boot, answer HELLO/PING and report the CPU set-up of issue #15: SCTLR
  with M, C, I, Z set, the PL310 enabled;
* the FreeRTOS kernel tick arrives, at configTICK_RATE_HZ measured against the emulated
  global timer (before the fixes it never arrived: the GIC was never enabled, and the
  tick's priority equalled the priority mask);
* the translation table, read from guest physical memory by QEMU (not by the firmware),
  maps each region as QEMU's own memory tree says it should: RAM Normal write-back
  cacheable, devices Device + execute-never, everything else faulting;
* an access to an unmapped address produces the documented fault report on the UART
  and parks the core; the MMIO images stop in their documented no-FPGA state;
* lockstep circle and square-wave runs through the emulated board's UART give the
  IDENTICAL per-tick log as the SIL run of fw-host with the same table — the same
  integers from the same C on another CPU — also with an IRQ handler that scribbles
  over every caller-saved VFP register (the port's FPU-safe handler must save them);
* ``beearm flash --port socket://…`` downloads and verifies a table; corrupted downloads
  are refused with the same reason and detail as fw-host gives;
* the plant vanishing latches FAULT LINK_LOSS with the duties 0;
* a Python process killed while it runs an emulator (SIGTERM, SIGKILL) takes QEMU with it.
Budget: about 90 s on the 2-core machine (image builds included)."""

from __future__ import annotations

import dataclasses
import re
import socket
import subprocess
import time

import numpy as np
import pytest

from beearm import tables
from beearm.cli import main as beearm_main
from beearm.rig import emulate, hil
from beearm.rig import experiments as E
from beearm.wire import codec as P
from beearm.wire import mux as hilmux
from beearm.wire.link import Link, LinkError, NakError
from support import arm_when_ready, fw_build, require_tool

TICK_HZ = 1000  # configTICK_RATE_HZ (fw/port/freertos/FreeRTOSConfig.h)
SCTLR_M, SCTLR_C, SCTLR_Z, SCTLR_I = 1 << 0, 1 << 2, 1 << 11, 1 << 12
HIL_IMAGES = ("freertos", "baremetal")


@pytest.fixture(scope="module")
def images():
    require_tool("arm-none-eabi-gcc")
    require_tool(emulate.QEMU)
    return emulate.build_images()


@pytest.fixture(scope="module")
def fw_exe():
    return fw_build("host", "fw-host") / "fw-host"


@pytest.fixture(scope="module", params=HIL_IMAGES)
def board(request, images):
    with emulate.Emulator(request.param) as emu:
        yield emu


def u32(v: int) -> int:
    return v & 0xFFFFFFFF


# ----------------------------------------------------------------------------- boot, CPU, tick

def test_boots_answers_and_runs_with_mmu_and_caches_on(board):
    with Link.serial(board.url) as link:
        hello = link.hello()
        assert hello.tick_hz == 1000 and hello.proto_version == P.spec.PROTOCOL_VERSION
        assert link.ping() < 1.0
        sctlr = u32(link.get_param("CPU_SCTLR"))
        for bit, name in ((SCTLR_M, "M (MMU)"), (SCTLR_C, "C (D-cache)"), (SCTLR_Z, "Z (branch prediction)"),
                          (SCTLR_I, "I (I-cache)")):
            assert sctlr & bit, f"SCTLR.{name} not set: {sctlr:#010x}"
        assert link.get_param("CPU_L2") == 1
        assert link.get_param("TIMER_HZ") == 100_000_000  # the emulated board's PERIPHCLK
        assert link.get_param("STATE") == P.STATE.DISARMED


def test_freertos_kernel_tick_arrives_at_its_configured_rate(images):
    """OS_TICKS against the emulated global timer (TIMER_CYCLES at TIMER_HZ) over one
    emulated second: within 1 % of configTICK_RATE_HZ.  (On the old code
    OS_TICKS never moved.)"""
    from beearm.cli.probe import tick_sample

    with emulate.Emulator("freertos") as emu, Link.serial(emu.url) as link:
        hz = link.get_param("TIMER_HZ")
        t0, c0 = tick_sample(link)  # OS_TICKS and the timer latched with it
        while True:
            t1, c1 = tick_sample(link)
            if u32(c1 - c0) > hz:
                break
            time.sleep(0.05)
        seconds = u32(c1 - c0) / hz
        rate = (t1 - t0) / seconds
        # ±1 tick of quantisation at each end of 1 s: ≤ 0.2 %; the bugs this guards
        # against were 0 % and 39 % of the rate
        assert abs(rate - TICK_HZ) / TICK_HZ < 0.01, f"{t1 - t0} kernel ticks in {seconds:.3f} emulated s"


def test_kernel_less_image_has_no_kernel_tick(images):
    with emulate.Emulator("baremetal") as emu, Link.serial(emu.url) as link:
        assert link.get_param("OS_TICKS") == 0 and link.get_param("TIMER_HZ") == 100_000_000


# ----------------------------------------------------------------------------- the MMU's map

def _qemu_regions(emu: emulate.Emulator) -> list[tuple[int, int, str]]:
    """(start, end, kind) of every leaf in QEMU's flattened system memory map."""
    out = []
    for line in emu.hmp("info mtree -f").splitlines():
        m = re.match(r"\s*([0-9a-f]{16})-([0-9a-f]{16}) \(prio \d+, (\w+)\): (\S+)", line)
        if m:
            out.append((int(m[1], 16), int(m[2], 16), m[3], m[4]))
    # the flat view repeats itself per address space: the first block is "memory"
    return out


def test_translation_table_maps_what_the_machine_has(images):
    """Walk the 4096 section descriptors at TTBR0 in guest physical memory (QEMU's xp,
    not the firmware's view) and hold each 1 MiB against QEMU's own memory tree:
    * RAM sections (but the first MiB, kept faulting so NULL dereferences abort):
      Normal, TEX=001 C=1 B=1 (write-back write-allocate), shareable, executable;
    * sections holding an I/O region the firmware uses (UART, MPCore private region,
      L2 controller) and the DE1-SoC's FPGA-bridge window: Device (TEX=000 C=0 B=1),
      execute-never;
    * every other section: a fault descriptor (type 00)."""
    with emulate.Emulator("freertos") as emu, Link.serial(emu.url) as link:
        ttbr0 = u32(link.get_param("CPU_TTBR0"))
        table = emu.read_phys(ttbr0 & ~0x3FFF, 4096)
        regions = _qemu_regions(emu)
    ram_mb = {a >> 20 for (s, e, kind, name) in regions if kind == "ram" and name == "ram"
              for a in range(s, e + 1, 1 << 20)}
    assert ram_mb == set(range(512)), "QEMU's RAM is not the 512 MiB the board layer maps"
    used_io = {0xF00, 0xF03}  # UART0 0xF0001000; SCU/GIC/timers 0xF03FE000, PL310 0xF03FC000
    bridge = {0xFF2, 0xFF3}   # the DE1-SoC's lightweight bridge window (nothing there in QEMU)
    for mb, d in enumerate(table):
        where = f"section {mb:#05x} ({mb << 20:#010x}): descriptor {d:#010x}"
        if mb in ram_mb and mb != 0:
            assert d & 3 == 2 and d >> 20 == mb, where  # identity-mapped section
            assert (d >> 12) & 7 == 1 and d & 0b1100 == 0b1100, where + ": not write-back cacheable"
            assert d & (1 << 16) and not d & (1 << 4), where + ": not shareable or execute-never"
            assert (d >> 10) & 3 == 3, where
        elif mb in used_io or mb in bridge:
            assert d & 3 == 2 and d >> 20 == mb, where
            assert (d >> 12) & 7 == 0 and d & 0b1100 == 0b0100, where + ": not Device"
            assert d & (1 << 4), where + ": executable"
        else:
            assert d & 3 == 0, where + ": mapped, but nothing of the firmware's is there"


def _raw_link(url: str, sink: bytearray) -> Link:
    """A Link that also keeps every raw byte the board sent (the fault report is text)."""
    from beearm.wire.serialport import open_serial

    ser = open_serial(url, timeout=0.1)

    def recv() -> bytes:
        data = ser.read(ser.in_waiting or 1)
        sink.extend(data)
        return data

    return Link(ser.write, recv, ser.close, 2.0)


FAULT_RE = re.compile(rb"\x00beearm FAULT (\w+) pc=0x([0-9a-f]{8}) fsr=0x([0-9a-f]{8}) far=0x([0-9a-f]{8})"
                      rb"(?: \(([^)]*)\))? -- core parked, drives off by the FPGA watchdog\r\n\x00")


@pytest.mark.parametrize("image", HIL_IMAGES)
def test_unmapped_access_reports_the_fault_and_parks(images, image):
    """PEEK_DATA at a mapped device register reads it (the PL310's ID as QEMU models it);
    refused while ARMED; at an unmapped address the load aborts: one report line on the
    UART (docs/runtime.md "Fault report") with DFSR = translation fault, section and
    DFAR = the address, and the core answers nothing more."""
    raw = bytearray()
    with emulate.Emulator(image) as emu:
        link = _raw_link(emu.url, raw)
        with link:
            link.set_param("PEEK_ADDR", 0xF03FC000 - (1 << 32))  # int32 on the wire
            assert u32(link.get_param("PEEK_DATA")) == 0x410000C8
            bad = 0x80000000
            link.set_param("PEEK_ADDR", bad - (1 << 32))
            with pytest.raises(LinkError):
                link.get_param("PEEK_DATA")
            deadline = time.monotonic() + 5
            while not FAULT_RE.search(raw) and time.monotonic() < deadline:
                time.sleep(0.05)
            m = FAULT_RE.search(raw)
            assert m, bytes(raw[-300:])
            assert m[1] == b"DATA_ABORT" and int(m[4], 16) == bad
            assert int(m[3], 16) & 0x40F == 0x005 and b"translation fault, section" in m[5]
            with pytest.raises(LinkError):
                link.ping()  # parked


def test_peek_is_refused_while_armed(fw_exe, tmp_path):
    """The guard is the runtime's, so fw-host shows it too: PEEK_DATA while ARMED is
    NAK BAD_STATE (a load that may abort is never done while the arm moves)."""
    from fwhost import FwHost, LockstepTestPlant

    plant = LockstepTestPlant()
    host = FwHost(plant.port, tmp_path)
    try:
        with Link.tcp("127.0.0.1", host.port) as link:
            deadline = time.monotonic() + 5
            while plant.tick < 5 and time.monotonic() < deadline:
                time.sleep(0.01)
            assert link.get_param("PEEK_DATA") == 0  # fw-host loads nothing
            link.arm()
            with pytest.raises(NakError) as e:
                link.get_param("PEEK_DATA")
            assert e.value.reason_name == "BAD_STATE"
            with pytest.raises(NakError) as e:
                link.set_param("PEEK_ADDR", 0x100000)
            assert e.value.reason_name == "BAD_STATE"
    finally:
        host.stop()
        plant.close()


@pytest.mark.parametrize("image", ("freertos-mmio", "baremetal-mmio"))
def test_mmio_image_stops_in_its_no_fpga_state(images, image):
    """Nothing answers at the FPGA bridge of the emulated board: the MMIO image's probe
    of the register bank aborts (synchronous external abort at 0xFF200000), reported
    once on the UART; nothing ever armed the drives."""
    with emulate.Emulator(image, paused=True) as emu:  # connected before the image runs
        s = socket.create_connection(("127.0.0.1", emu.port))
        s.settimeout(0.2)
        emu.resume()
        raw = b""
        deadline = time.monotonic() + 10
        while not FAULT_RE.search(raw) and time.monotonic() < deadline:
            try:
                raw += s.recv(4096)
            except socket.timeout:
                pass
        s.close()
    m = FAULT_RE.search(raw)
    assert m, raw
    assert m[1] == b"DATA_ABORT" and int(m[4], 16) == 0xFF200000 and int(m[3], 16) & 0x40F == 0x008


# ----------------------------------------------------------------------------- closed loop

def short_circle() -> hil.RunSpec:
    """The tuned FOPID on a 20 mm, 1 s circle, cut after 900 ticks (400 approach + 500 on
    the circle): short enough for the suite, every part of the tick exercised."""
    spec = E.circle_spec("fopid", radius_mm=20.0, period_s=1.0, settle_s=0.1,
                         table_image=tables.build(tables.TUNED_FILES["fopid"]))
    return dataclasses.replace(spec, ticks=900)


def short_square() -> hil.RunSpec:
    return E.square_spec("pid", joints=(1,), half_period_s=0.15, table_image=tables.default_image("pid"))


@pytest.fixture(scope="module")
def sil_runs(fw_exe, tmp_path_factory):
    d = tmp_path_factory.mktemp("sil")
    return {name: hil.run(make(), controller=fw_exe, workdir=d / name)
            for name, make in (("circle", short_circle), ("square", short_square))}


def _emulated_run(image: str, spec: hil.RunSpec, workdir) -> tuple[hil.RunResult, list[dict]]:
    with emulate.Emulator(image) as emu, hilmux.HilMux(emu.url) as mux:
        r = hil.run(spec, on_plant_ready=mux, workdir=workdir)
    return r, mux.history


def assert_same_log(a: hil.RunResult, b: hil.RunResult) -> None:
    for k in hil.LOG_FIELDS:
        if k not in hil.WALL_CLOCK_FIELDS:
            assert np.array_equal(a.log[k], b.log[k], equal_nan=True), k


@pytest.mark.parametrize("image,experiment", [("freertos", "circle"), ("baremetal", "circle"),
                                              ("freertos", "square")])
def test_emulated_board_run_is_identical_to_sil(images, sil_runs, image, experiment, tmp_path):
    ref = sil_runs[experiment]
    spec = short_circle() if experiment == "circle" else short_square()
    r, history = _emulated_run(image, spec, tmp_path)
    assert r.meta["table_ok"] and r.meta["telemetry_missing"] == 0 and not r.meta["faults"]
    assert_same_log(r, ref)
    st = history[-1]
    assert st["senses"] == st["actuations"] == spec.ticks
    assert st["malformed_total"] == {"board": 0, "plant": 0, "host": 0}
    if experiment == "circle":  # it really moved
        assert np.ptp(r.log["q"][400:, 0]) > 0.02


def test_fpu_state_survives_an_irq_handler_that_clobbers_it(images, sil_runs, tmp_path):
    """The FreeRTOS HIL image built with FPU_CLOBBER=1: its IRQ handler overwrites d0–d7,
    d16–d31 and FPSCR (round towards zero) on every interrupt, as compiled ISR code may.
    The control task's double-precision IK/trajectory must not notice: the run is still
    identical to SIL.  With the plain vApplicationIRQHandler (the old code) nothing saves
    them."""
    fw_build("none-eabi", "BOARD=emu", "emu-fpu-test")
    elf = emulate.EMU_DIR / "beearm-freertos-hil-fpuclobber.elf"
    r, _ = _emulated_run(str(elf), short_circle(), tmp_path)
    assert r.meta["table_ok"] and not r.meta["faults"]
    assert_same_log(r, sil_runs["circle"])


def test_irq_handler_is_the_fpu_safe_one(images):
    """By construction: the image defines vApplicationFPUSafeIRQHandler, so the linked
    vApplicationIRQHandler is the port's, which saves FPSCR and the VFP registers."""
    nm, objdump = require_tool("arm-none-eabi-nm"), require_tool("arm-none-eabi-objdump")
    elf = emulate.EMU_DIR / "beearm-freertos-hil.elf"
    syms = subprocess.run([nm, str(elf)], capture_output=True, text=True, check=True).stdout
    assert re.search(r" T vApplicationFPUSafeIRQHandler$", syms, re.M)
    dis = subprocess.run([objdump, "-d", "--disassemble=vApplicationIRQHandler", str(elf)],
                         capture_output=True, text=True, check=True).stdout
    assert "vpush" in dis and "fpscr" in dis, dis[-800:]


# ----------------------------------------------------------------------------- flash, faults

def test_flash_over_the_emulated_uart_and_refusals_match_fw_host(images, fw_exe, tmp_path, capsys):
    """``beearm flash --port socket://…`` downloads and verifies; then the same corrupted
    downloads on the emulated board and on fw-host get the same NAK (reason, detail) and
    leave the active table as it was."""
    from fwhost import FwHost, LockstepTestPlant

    img = tmp_path / "fuzzy.bin"
    img.write_bytes(tables.default_image("fuzzy_pid"))
    good = tables.default_image("pid")
    bad_bound = bytearray(good)
    bad_bound[40] ^= 0x55  # a field out of its bounds (image CRC still consistent below)
    bad_bound = tables.reseal(bad_bound)  # its own CRC made right: the bound check must catch it
    cases = {"wrong commit crc": ("crc", good), "corrupted image": ("image", bad_bound)}

    def refusals(link: Link) -> dict:
        out = {}
        for name, (how, data) in cases.items():
            crc = P.crc32(data)
            link.request(P.TableBegin(total_len=len(data), crc32=crc, schema_version=tables.VERSION))
            for off in range(0, len(data), P.spec.MAX_CHUNK):
                link.request(P.TableChunk(offset=off, data=data[off:off + P.spec.MAX_CHUNK]))
            try:
                link.request(P.TableCommit(total_len=len(data), crc32=crc ^ (1 if how == "crc" else 0)))
                out[name] = "accepted"
            except NakError as exc:
                out[name] = (exc.reason_name, exc.detail)
        return out

    with emulate.Emulator("freertos") as emu:
        assert beearm_main(["flash", str(img), "--port", emu.url, "--timeout", "10", "-q"]) == 0
        assert "verified" in capsys.readouterr().out
        with Link.serial(emu.url, timeout=5.0) as link:
            assert link.get_param("TABLE_KIND") == tables.KINDS["fuzzy_pid"]
            crc_before = link.get_param("TABLE_CRC")
            on_board = refusals(link)
            assert link.get_param("TABLE_CRC") == crc_before
    plant = LockstepTestPlant()
    host = FwHost(plant.port, tmp_path)
    try:
        with Link.tcp("127.0.0.1", host.port) as link:
            on_fw_host = refusals(link)
    finally:
        host.stop()
        plant.close()
    assert on_board == on_fw_host
    assert on_board["wrong commit crc"][0] == "TABLE_CRC"
    assert on_board["corrupted image"] != "accepted"


def test_plant_loss_latches_link_loss_with_duties_zero(images):
    """The plant server stops mid-session: the emulated board sees silence on its UART,
    ticks without a snapshot once per second of it, and after LINK_TIMEOUT_TICKS (set to
    1 here) latches FAULT LINK_LOSS with every duty 0; the plant is left unpowered."""
    from beearm.sim.server import PlantServer

    srv = PlantServer(q0=np.array(E.HOME_Q), timeout=2.0)
    srv.start(max_sessions=1)
    try:
        with emulate.Emulator("freertos") as emu:
            with Link.serial(emu.url) as link:
                link.set_param("LINK_TIMEOUT_TICKS", 1)
            with hilmux.HilMux(emu.url) as mux:
                dev = mux(srv.port)
                with Link.serial(dev) as link:
                    link.hello()
                    link.set_param("TELEMETRY_EVERY", 1)
                    arm_when_ready(link)
                    deadline = time.monotonic() + 10
                    armed = False
                    while not armed and time.monotonic() < deadline:
                        armed = any(t.state == "ARMED" for t in link.telemetry(timeout=0.2))
                    assert armed, "never armed"
                    srv.stop()
                    last = None
                    deadline = time.monotonic() + 30
                    while time.monotonic() < deadline and not (last and last.fault == "LINK_LOSS"):
                        for t in link.telemetry(timeout=0.2):
                            last = t
                    assert last is not None and last.state == "FAULT" and last.fault == "LINK_LOSS", last
                    assert all(d == 0 for d in last.duty)
    finally:
        srv.stop()
    assert np.all(srv.plant.voltages == 0.0)


def test_beearm_probe_reports_the_cpu_and_the_kernel_tick(images, capsys):
    """``beearm probe`` on the emulated FreeRTOS board: caches, MMU, branch prediction
    and L2 on, the kernel tick at 1000 Hz of the global timer, exit 0."""
    with emulate.Emulator("freertos") as emu:
        assert beearm_main(["probe", "--port", emu.url, "--seconds", "1"]) == 0
    out = capsys.readouterr().out
    assert "MMU on, D-cache on, branch prediction on, I-cache on" in out and "L2 on" in out
    rate = float(re.search(r"= ([0-9.]+) Hz", out)[1])
    assert abs(rate - 1000) < 10, out  # probe's own check is 1 % too


def test_beearm_emulate_serves_the_uart_and_stops_qemu_on_sigterm(images):
    """``beearm emulate freertos``: prints the pyserial URL, the board answers there; on
    SIGTERM the command stops QEMU (the port closes) and exits 0."""
    import signal
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "beearm.cli", "emulate", "freertos"],
                            stdout=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        m = re.search(r"(socket://127\.0\.0\.1:(\d+))", line)
        assert m, line
        with Link.serial(m[1]) as link:
            assert link.hello().tick_hz == 1000
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=15) == 0
        assert "qemu stopped" in proc.stdout.read()
        with pytest.raises(OSError):
            socket.create_connection(("127.0.0.1", int(m[2])), timeout=1).close()
    finally:
        if proc.poll() is None:
            proc.kill()


QEMU_CHILD = r"""
import time
from beearm.rig import emulate
emu = emulate.Emulator("freertos-mmio")  # the MMIO image: no HELLO to wait for
print(emu.proc.pid, flush=True)
time.sleep(60)
"""


@pytest.mark.parametrize("sig", ["SIGTERM", "SIGKILL"])
def test_qemu_dies_when_the_python_process_is_killed(images, sig):
    """A Python process running an Emulator is killed (SIGTERM's default action, or
    SIGKILL: no atexit, no handler): its qemu-system-arm is gone within 5 s instead of
    running on for ever (emulate.spawn: PR_SET_PDEATHSIG from a thread that lives as long
    as the process; the spawning helper alone: tests/rig/test_emulate_lifetime.py)."""
    import os
    import signal
    import sys

    from support import process_start_time, wait_process_gone

    signum = getattr(signal, sig)
    child = subprocess.Popen([sys.executable, "-c", QEMU_CHILD], stdout=subprocess.PIPE, text=True)
    pid = started = None
    try:
        pid = int(child.stdout.readline())
        started = process_start_time(pid)
        assert started is not None
        child.send_signal(signum)
        assert child.wait(timeout=10) == -signum
        assert wait_process_gone(pid, started, 5.0), f"qemu (pid {pid}) outlived its parent, killed by {sig}"
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
        if pid is not None and started is not None and process_start_time(pid) == started:
            os.kill(pid, signal.SIGKILL)  # the failing case: leave no orphan behind
