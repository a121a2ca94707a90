"""A board in HIL mode over ONE serial line (`beearm hil --port DEV`): fw-host with
``--plant shared --serial pty`` runs the board's code path (fw/runtime/hil_link.c, the
shared-line demultiplexer), host/beearm/wire/mux.py joins it to the plant server and the runner.

* a whole run through the multiplexer gives a merged log IDENTICAL (wall-clock columns
  excepted) to the same RunSpec over the normal SIL path (TCP host link, TCP plant
  link): the firmware cannot tell the difference; the line carried exactly the bytes
  per tick hilmux.line_budget() computes from the protocol;
* line noise injected towards the board between frames is counted (HOST_DROPPED) and
  changes nothing else: the run completes with the identical log; a bit flipped inside
  a sense loses that sense (counted), the plant times out and re-sends it, the run
  completes;
* one multiplexer serves consecutive runs (the board outlives them: reset to DISARMED,
  each run's table downloaded);
* the board killed mid-run → HilError, plant unpowered, the mux says the board vanished;
* the plant closing → the board latches FAULT LINK_LOSS, drives off;
* what the plant server expects of a controller's plant link is answered by the mux
  (HELLO, PING), plant NAKs and malformed bytes from each side are counted, a host tool
  cannot pose as the plant (fake board and fake plant, no firmware);
* `beearm hil --port DEV` itself runs a short circle end to end (table downloaded,
  report written, the line's summary printed);
* the board's HIL image cross-compiles (-Werror), links the SIL HAL and not the MMIO
  one (the FPGA bank is never written), and uses no heap.
Budget: about 16 s on the 2-core machine (each run is 600 ticks; one waits out the plant's 2 s timeout)."""

from __future__ import annotations

import os
import select
import signal
import socket
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from beearm import tables
from beearm.rig import experiments as E
from beearm.rig import hil
from beearm.rig.hil import Command, RunSpec
from beearm.wire import codec as P
from beearm.wire import mux as hilmux
from beearm.wire.link import Link
from support import arm_when_ready, fw_build, require_tool

HOME = np.array(E.HOME_Q)
GOAL = HOME + np.array([0.12, -0.08, 0.0, 0.1, 0.0, -0.15])
TICKS = 600


def square_spec(kind="pid", ticks=TICKS, table=None):
    """Arm, a joint-space step out and back (a short square), 600 ticks."""
    return RunSpec("square", kind, E.HOME_Q, ticks,
                   [Command(E.ARM_TICK, "arm"), Command(100, "target_joint", (tuple(GOAL),)),
                    Command(350, "target_joint", (tuple(HOME),))],
                   table_image=table, meta={"experiment": "step", "motion_tick": 100})


@pytest.fixture(scope="module")
def fw_exe():
    return fw_build("host", "fw-host") / "fw-host"


class Board:
    """fw-host as a board in HIL mode: host link and plant on one pty."""

    def __init__(self, exe: Path, workdir: Path, *extra: str, kind: str = "fopid"):
        workdir.mkdir(parents=True, exist_ok=True)
        pty = workdir / "board.pty"
        pty.unlink(missing_ok=True)
        self.out = open(workdir / "board.log", "w+")
        self.proc = subprocess.Popen(
            [str(exe), "--plant", "shared", "--serial", "pty", "--pty-file", str(pty), "--kind", kind,
             "--lockstep-timeout-ms", str(hil.LOCKSTEP_TIMEOUT_MS), *extra],
            stdout=self.out, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 10
        while not (pty.exists() and pty.read_text().strip()):
            assert self.proc.poll() is None and time.monotonic() < deadline, self.output()
            time.sleep(0.01)
        self.dev = pty.read_text().strip()

    def output(self) -> str:
        self.out.flush()
        self.out.seek(0)
        return self.out.read()[-2000:]

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            self.proc.wait(timeout=10)
        self.out.close()


def assert_same_log(a: hil.RunResult, b: hil.RunResult) -> None:
    for k in hil.LOG_FIELDS:
        if k not in hil.WALL_CLOCK_FIELDS:
            assert np.array_equal(a.log[k], b.log[k], equal_nan=True), k


@pytest.fixture(scope="module")
def sil_reference(fw_exe, tmp_path_factory):
    """The same RunSpec over the normal SIL path: TCP host link, TCP plant link."""
    r = hil.run(square_spec(), controller=fw_exe, workdir=tmp_path_factory.mktemp("sil"))
    assert r.meta["telemetry_missing"] == 0 and r.meta["table_ok"] and not r.meta["faults"]
    return r


def test_shared_line_run_is_identical_to_the_sil_path(fw_exe, sil_reference, tmp_path):
    board = Board(fw_exe, tmp_path, kind="pid")
    try:
        with hilmux.HilMux(board.dev) as mux:
            r = hil.run(square_spec(), on_plant_ready=mux, workdir=tmp_path / "run")
            session = mux.session
        st = mux.history[-1]
    finally:
        board.stop()
    assert r.meta["telemetry_missing"] == 0 and r.meta["table_ok"] and not r.meta["faults"]
    assert_same_log(r, sil_reference)
    assert np.max(np.abs(r.log["q"][349] - GOAL)) < 0.03  # the step was really made
    # the line: one sense per tick down, one actuation and one telemetry record up
    assert st["senses"] == st["actuations"] == TICKS
    assert st["plant_hello_answered"] == 1 and st["stale_telemetry"] == 0 and session.error is None
    assert st["malformed_total"] == {"board": 0, "plant": 0, "host": 0}
    b = hilmux.line_budget(hilmux.BAUD, telemetry_every=1)
    host_cmds = st["to_board_bytes"] - TICKS * b["down_per_tick"]
    assert 0 < host_cmds < 400, st  # hello, set_param, arm, two targets
    replies = st["from_board_bytes"] - TICKS * b["up_per_tick"]
    assert 0 < replies < 600, st  # their replies, the SIGTERM record
    assert st["plant_end"] == "the plant server closed the connection"
    line = hilmux.summary(mux.history)
    assert f"{TICKS} senses" in line and "malformed frames: board 0, plant 0, host 0" in line and "ERROR" not in line


def test_line_noise_is_counted_and_changes_nothing(fw_exe, sil_reference, tmp_path):
    """Noise bursts on the line towards the board, each ended by a delimiter and put
    between whole frames: every burst is one dropped frame (HOST_DROPPED: the line is
    the host link), no valid frame is touched, and the run is the same run.  (Noise
    inside a frame loses that frame: a lost sense is re-sent by the plant after its
    timeout, a lost command fails the run with a clear error; the C unit test
    test_hil_demux covers bit flips.)"""
    board = Board(fw_exe, tmp_path, kind="pid")
    rng = np.random.default_rng(6)
    bursts = []
    stop = threading.Event()
    try:
        with hilmux.HilMux(board.dev) as mux:
            def noise():
                while not stop.wait(0.02):
                    s = mux.session
                    if s is None or s.end or s.counts["senses"] < 1:
                        continue
                    burst = bytes(rng.integers(1, 256, int(rng.integers(1, 60)), dtype=np.uint8)) + b"\x00"
                    s.inject_to_board(burst)
                    bursts.append(burst)

            t = threading.Thread(target=noise, daemon=True)
            t.start()
            r = hil.run(square_spec(), on_plant_ready=mux, workdir=tmp_path / "run")
            stop.set()
            t.join()
        st = mux.history[-1]
        assert len(bursts) >= 5 and st["malformed_total"]["board"] == 0
        with Link.serial(board.dev) as link:  # the board's own count, after the run
            assert link.get_param("HOST_DROPPED") == len(bursts)
    finally:
        stop.set()
        board.stop()
    assert r.meta["telemetry_missing"] == 0 and r.meta["table_ok"] and not r.meta["faults"]
    assert_same_log(r, sil_reference)


def test_a_corrupted_sense_is_dropped_and_the_run_still_completes(fw_exe, tmp_path):
    """Noise INSIDE a frame loses that frame.  One bit flipped in the sense of tick 200:
    the board drops it (HOST_DROPPED = 1) and never ticks on it; the plant, waiting for
    an actuation that does not come, times out (2 s: drives safe, the sense re-sent) and
    the run completes with the table verified and one plant timeout counted.  (A lost
    host command instead fails the run with the command named: the runner's timeout.)"""
    sense_type = P.BY_NAME["hil_sense"].type_id
    hit = []

    def noise(f: P.Frame, wire: bytes) -> bytes:
        if f.type != sense_type or hit or int.from_bytes(f.body[:4], "little") != 200:
            return wire
        hit.append(wire)
        b = bytearray(wire)
        i = len(b) // 2
        b[i] ^= 0x01 if b[i] != 0x01 else 0x02  # never a 0x00: one corrupted frame, not two
        return bytes(b)

    board = Board(fw_exe, tmp_path, kind="pid")
    try:
        with hilmux.HilMux(board.dev, line_noise=noise) as mux:
            r = hil.run(square_spec(), on_plant_ready=mux, workdir=tmp_path / "run")
        with Link.serial(board.dev) as link:
            assert link.get_param("HOST_DROPPED") == 1
    finally:
        board.stop()
    assert len(hit) == 1 and mux.history[-1]["senses"] == TICKS + 1  # tick 200 sent twice
    assert r.meta["table_ok"] and r.meta["telemetry_missing"] == 0 and not r.meta["faults"]
    timeouts = r.log["plant_counters"][:, 4]
    assert timeouts[199] == 0 and timeouts[-1] == 1
    assert np.max(np.abs(r.log["q"][349] - GOAL)) < 0.03


def test_one_mux_serves_consecutive_runs(fw_exe, tmp_path):
    """A board outlives its runs: the mux resets it to DISARMED before each session and
    the second run (another controller kind, its table downloaded) runs cleanly."""
    board = Board(fw_exe, tmp_path, kind="fopid")
    try:
        with hilmux.HilMux(board.dev) as mux:
            runs = [hil.run(square_spec(kind, ticks=450, table=tables.default_image(kind)), on_plant_ready=mux,
                            workdir=tmp_path / kind) for kind in ("pid", "fuzzy_pid")]
    finally:
        board.stop()
    for r in runs:
        assert r.meta["table_ok"] and r.meta["telemetry_missing"] == 0 and not r.meta["faults"]
        assert np.all(r.log["state"][E.ARM_TICK + 1:] == 1)
    assert mux.history[1]["senses"] == 450


def test_board_killed_mid_run_is_a_clear_error_and_the_plant_is_safe(fw_exe, tmp_path):
    board = Board(fw_exe, tmp_path, kind="pid")
    spec = square_spec(ticks=60_000)  # a minute of plant time: far longer than the test
    try:
        with hilmux.HilMux(board.dev) as mux:
            def killer():
                deadline = time.monotonic() + 60
                while time.monotonic() < deadline:
                    s = mux.session
                    if s is not None and s.counts["senses"] > 300:
                        os.kill(board.proc.pid, signal.SIGKILL)
                        return
                    time.sleep(0.01)

            t = threading.Thread(target=killer, daemon=True)
            t.start()
            with pytest.raises(hil.HilError) as e:
                hil.run(spec, on_plant_ready=mux, workdir=tmp_path / "run", wall_timeout=60)
            t.join()
            err = mux.session.error
    finally:
        board.stop()
    msg = str(e.value)
    assert "plant left unpowered" in msg, msg
    assert err and "board vanished" in err, err
    assert np.all(e.value.plant.voltages == 0.0)
    assert "session end disconnect" in msg, msg  # the plant saw its controller go
    tick = int(msg.split("at plant tick ")[1].split()[0])
    assert 300 < tick < spec.ticks


def _records(link: Link, seconds: float):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        yield from link.telemetry(timeout=0.2)


def test_plant_closing_latches_link_loss(fw_exe, tmp_path):
    """The plant server goes away mid-session: on a serial line the board cannot see a
    close, only silence — after LINK_TIMEOUT_TICKS lockstep timeouts (5 ms here) it
    latches FAULT LINK_LOSS with the drives off; the plant itself is unpowered."""
    from beearm.sim.server import PlantServer

    srv = PlantServer(q0=HOME, timeout=2.0)
    srv.start(max_sessions=1)
    board = Board(fw_exe, tmp_path, "--telemetry-every", "1", "--lockstep-timeout-ms", "5", kind="pid")
    try:
        with hilmux.HilMux(board.dev) as mux:
            dev = mux(srv.port)
            with Link.serial(dev) as link:
                link.hello()
                arm_when_ready(link)
                assert any(t.state == "ARMED" for t in _records(link, 1.0)), "never armed"
                srv.stop()
                last = None
                for t in _records(link, 10.0):
                    last = t
                    if t.fault == "LINK_LOSS":
                        break
                assert last is not None and last.state == "FAULT" and last.fault == "LINK_LOSS", last
                assert all(d == 0 for d in last.duty)
            assert mux.session.plant_end is not None and mux.session.error is None
    finally:
        srv.stop()
        board.stop()
    assert srv.sessions and srv.sessions[0].end == "stopped"
    assert np.all(srv.plant.voltages == 0.0)


# ----------------------------------------------------------------------------- the mux alone

class FakePlant:
    """A TCP peer playing the plant server's side."""

    def __init__(self):
        self.ls = socket.socket()
        self.ls.bind(("127.0.0.1", 0))
        self.ls.listen(1)
        self.port = self.ls.getsockname()[1]
        self.dec = P.Decoder()
        self.conn = None

    def accept(self):
        self.conn, _ = self.ls.accept()
        self.conn.settimeout(5)

    def frames(self, n: int) -> list[P.Frame]:
        out: list[P.Frame] = []
        while len(out) < n:
            out += self.dec.feed(self.conn.recv(65536))
        return out


def _read_frames(fd: int, dec: P.Decoder, n: int, timeout: float = 5.0) -> list[P.Frame]:
    out: list[P.Frame] = []
    deadline = time.monotonic() + timeout
    while len(out) < n and time.monotonic() < deadline:
        r, _, _ = select.select([fd], [], [], 0.1)
        if r:
            out += dec.feed(os.read(fd, 65536))
    return out


def test_mux_routes_answers_and_counts(tmp_path):
    """No firmware: the test plays the board (a pty) and the plant (TCP)."""
    import tty

    board_master, board_slave = os.openpty()
    tty.setraw(board_master)
    tty.setraw(board_slave)
    board_dev = os.ttyname(board_slave)
    board_dec = P.Decoder()
    plant = FakePlant()

    def board_answers_reset():
        # the session start: HELLO, DISARM, CLEAR_FAULT from the mux, each answered
        for _ in range(3):
            (f,) = _read_frames(board_master, board_dec, 1)
            reply = (P.hello(P.ROLE.FIRMWARE, capabilities=P.CAP.HIL, tick_hz=1000) if f.type == P.BY_NAME["hello"].type_id
                     else P.MESSAGE_CLASSES[P.BY_NAME["ack"].type_id](ref_type=f.type, ref_seq=f.seq))
            os.write(board_master, P.encode(reply, f.seq, P.FLAG_REPLY))

    threading.Thread(target=board_answers_reset, daemon=True).start()
    threading.Thread(target=plant.accept, daemon=True).start()
    session = hilmux.MuxSession(board_dev, 115200, plant.port)
    try:
        host = os.open(session.pty_path, os.O_RDWR | os.O_NOCTTY)
        tty.setraw(host)
        host_dec = P.Decoder()
        deadline = time.monotonic() + 5
        while plant.conn is None and time.monotonic() < deadline:
            time.sleep(0.01)
        # plant → mux: HELLO and PING are answered on the board's behalf, a NAK counted
        plant.conn.sendall(P.encode(P.hello(P.ROLE.PLANT, capabilities=P.CAP.HIL, tick_hz=1000), 7))
        plant.conn.sendall(P.encode(P.Ping(nonce=0xBEEF, t_send_ns=123), 8))
        plant.conn.sendall(b"\x11\x22\x33\x00")  # garbage from the plant
        got = plant.frames(2)
        hello = P.decode(got[0])
        assert got[0].flags & P.FLAG_REPLY and got[0].seq == 7 and hello.role == P.ROLE.FIRMWARE
        assert hello.capabilities == P.CAP.HIL and hello.tick_hz == 1000
        assert got[1].type == P.BY_NAME["pong"].type_id and P.decode(got[1]).nonce == 0xBEEF
        # a sense goes to the board verbatim
        sense = P.MESSAGE_CLASSES[P.BY_NAME["hil_sense"].type_id](
            tick=0, sim_time_ns=0, counts=(1, -2, 3, -4, 5, -6), qerr_mask=0, flags=1)
        wire = P.encode(sense, 0)
        plant.conn.sendall(wire)
        assert _read_frames(board_master, board_dec, 1) == list(P.Decoder().feed(wire))
        # board → mux: garbage, an actuation (→ plant), a PONG (→ host), more garbage
        act = P.encode(P.MESSAGE_CLASSES[P.BY_NAME["hil_actuate"].type_id](
            tick=0, duty=(100, -100, 0, 0, 0, 32767), enable=0x3F), 0)
        pong = P.encode(P.MESSAGE_CLASSES[P.BY_NAME["pong"].type_id](nonce=1, t_send_ns=2), 9, P.FLAG_REPLY)
        os.write(board_master, b"\x05\x01\x02\x00" + act + b"\xff" * 10 + b"\x00" + pong)
        assert plant.frames(1)[0] == P.Decoder().feed(act)[0]
        assert _read_frames(host, host_dec, 1)[0] == P.Decoder().feed(pong)[0]
        # host → mux: a HIL_SENSE from a host tool is refused, never reaches the board
        os.write(host, P.encode(sense, 42))
        nak = _read_frames(host, host_dec, 1)[0]
        assert nak.type == P.BY_NAME["nak"].type_id and nak.seq == 42
        assert P.decode(nak).reason == P.NAK.UNKNOWN_TYPE
        ping = P.encode(P.Ping(nonce=5, t_send_ns=6), 43)
        os.write(host, b"\x99\x00" + ping)  # noise, then a real frame for the board
        assert _read_frames(board_master, board_dec, 1)[0] == P.Decoder().feed(ping)[0]
        plant.conn.sendall(P.encode(P.MESSAGE_CLASSES[P.BY_NAME["nak"].type_id](
            ref_type=P.BY_NAME["hil_actuate"].type_id, reason=P.NAK.OUT_OF_RANGE, ref_seq=0, detail=0), 10,
            P.FLAG_REPLY))
        deadline = time.monotonic() + 5
        while session.counts["plant_naks"] < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        st = session.stats()
        assert st["plant_hello_answered"] == 1 and st["plant_ping_answered"] == 1 and st["plant_naks"] == 1
        assert st["host_refused"] == 1 and st["senses"] == 1 and st["actuations"] == 1
        assert st["malformed_total"] == {"board": 2, "plant": 1, "host": 1}, st["malformed"]
        # the runner closes its end of the pty: the session ends, the plant connection too
        os.close(host)
        plant.conn.settimeout(5)
        assert plant.conn.recv(100) == b""
        deadline = time.monotonic() + 5
        while session.end is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert session.end and "closed the host link" in session.end and session.error is None
    finally:
        session.close()
        os.close(board_master)
        os.close(board_slave)


def test_a_silent_board_is_refused_before_any_plant_session(tmp_path):
    import tty

    master, slave = os.openpty()
    tty.setraw(slave)
    try:
        with pytest.raises(hilmux.MuxError, match="did not answer"):
            hilmux.MuxSession(os.ttyname(slave), 115200, 1, reset_timeout=0.3)
    finally:
        os.close(master)
        os.close(slave)


def test_line_budget_from_the_catalogue():
    b = hilmux.line_budget(115200)
    # COBS adds one code byte per started 254 bytes and the delimiter ends the frame
    assert b["sense"] == P.HEADER_SIZE + 40 + 2 + 2 and len(P.encode(
        P.MESSAGE_CLASSES[P.BY_NAME["hil_sense"].type_id](tick=1, sim_time_ns=2, counts=(0,) * 6, qerr_mask=0,
                                                          flags=0), 1)) == b["sense"]
    assert b["up_per_tick"] == b["actuate"] + b["telemetry"]
    assert hilmux.line_budget(hilmux.BAUD)["ticks_per_s"] == pytest.approx(b["ticks_per_s"] * hilmux.BAUD / 115200)
    assert hilmux.BAUD == round(hilmux.UART_CLK_HZ / (16 * hilmux.BAUD_DIVISOR))


def test_cli_port_selects_board_or_split_mode():
    import argparse

    from beearm.cli import hil as hil_cli

    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers()
    hil_cli.register(sub)
    kw, mux = hil_cli._controller_kw(ap.parse_args(["hil", "--port", "/dev/ttyUSB0"]))
    assert isinstance(mux, hilmux.HilMux) and kw["on_plant_ready"] is mux and mux.baud == hilmux.BAUD
    kw, mux = hil_cli._controller_kw(ap.parse_args(["hil", "--port", "/dev/ttyUSB0", "--baud", "115200"]))
    assert mux.baud == 115200
    kw, mux = hil_cli._controller_kw(ap.parse_args(["hil", "--port", "/dev/ttyUSB0", "--plant-port", "5600"]))
    assert mux is None and kw == {"serial_port": "/dev/ttyUSB0", "plant_port": 5600}
    kw, mux = hil_cli._controller_kw(ap.parse_args(["hil"]))
    assert mux is None and "on_plant_ready" not in kw and "serial_port" not in kw


def test_beearm_hil_port_drives_a_board_end_to_end(fw_exe, tmp_path, capsys):
    """The command itself: `beearm hil --port DEV` (board mode) runs a short circle for
    PID — its table downloaded, the board booted FOPID — writes the report and prints
    the metrics and the line's summary."""
    from beearm import cli

    board = Board(fw_exe, tmp_path, kind="fopid")
    try:
        rc = cli.main(["hil", "--port", board.dev, "--experiment", "circle", "--kinds", "pid", "--period", "1",
                       "--no-render", "--out", str(tmp_path / "report")])
    finally:
        board.stop()
    out = capsys.readouterr().out
    assert rc == 0, out
    assert (tmp_path / "report" / "index.md").exists() and "| PID |" in out
    assert "line session 1:" in out and "malformed frames: board 0, plant 0, host 0" in out and "ERROR" not in out
    _, meta = hil.load(tmp_path / "report" / "circle-pid.npz")
    assert meta["table_ok"] and meta["table"] == "downloaded" and meta["telemetry_missing"] == 0


def test_fw_host_refuses_a_shared_plant_without_a_line(fw_exe):
    for args in (["--plant", "shared"], ["--plant", "shared", "--serial", "pty", "--exit-with-plant"]):
        p = subprocess.run([str(fw_exe), *args], capture_output=True, text=True, timeout=10)
        assert p.returncode == 2 and "--plant shared needs --serial" in p.stderr, p.stderr


def test_board_hil_image_links_the_sil_hal_and_no_heap():
    """The HIL image (make -C fw VARIANT=none-eabi image-hil) builds with -Werror, carries
    the shared-line plant link, links the SIL HAL instead of the MMIO one (nothing
    writes the FPGA bank: its outputs stay inert) and no heap."""
    require_tool("arm-none-eabi-gcc")
    nm = require_tool("arm-none-eabi-nm")
    out = fw_build("none-eabi", "image-hil")
    elf = out / "beearm-baremetal-hil.elf"
    syms = subprocess.run([nm, str(elf)], capture_output=True, text=True, check=True).stdout
    names = {line.split()[-1] for line in syms.splitlines() if line.strip()}
    for needed in ("_start", "main", "bk_rt_tick", "bk_ctrl_step", "bk_hil_link_bytes", "bk_hil_link_actuate",
                   "bk_line_demux_feed", "bk_hal_sil_sense", "bk_rt_host_frame"):
        assert needed in names, needed
    for banned in ("malloc", "free", "_sbrk", "_malloc_r", "bk_hal_mmio_map"):
        assert banned not in names, f"{banned} linked into the HIL image"
    linked = (out / "beearm-baremetal-hil.map").read_text()
    assert "hal_sil.o" in linked and "hal_mmio.o" not in linked
