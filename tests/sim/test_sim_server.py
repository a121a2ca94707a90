"""Plant server over TCP with a small PD controller client (tests/sim_client.py):
closed loop, deterministic lockstep replay, and robustness against garbage, invalid
frames, wrong tick echoes, disconnects and slow controllers."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from beearm.arm.dh import N_JOINTS
from beearm.sim.plant import Plant
from beearm.sim.server import COUNTERS, PlantServer, log_columns, read_log
from beearm.wire import codec as P

sys.path.insert(0, os.path.dirname(os.path.dirname(__file__)))
from sim_client import PDClient  # noqa: E402

Q0 = np.array([0.0, 0.3, 0.0, 0.5, 0.0, 0.0])
TARGET = Q0 + np.array([0.2, -0.2, 0.3, 0.2, -0.3, 0.4])
# Documented bound (docs/plant.md): this PD law (kp 8 duty/rad, kd 0.15 duty·s/rad) on
# the nominal plant settles every joint to within 0.02 rad of a ≤ 0.4 rad step in 0.4 s
# — the residual is gravity droop of a controller with no integral action.
PD_BOUND_RAD = 0.02


def _serve(tmp_path=None, name="log.csv", **kw):
    kw.setdefault("q0", Q0)
    log = None if tmp_path is None else tmp_path / name
    srv = PlantServer(kw.pop("plant", None) or Plant(), log_path=log, **kw)
    return srv, log


def _client(srv, **kw):
    return PDClient(srv.port, srv.plant.counts_per_rad, TARGET, **kw)


def _q(log):
    return np.stack([log[f"q{i}"] for i in range(1, N_JOINTS + 1)], axis=1)


def test_closed_loop_pd_tracks_within_bound(tmp_path):
    srv, path = _serve(tmp_path, max_ticks=400)
    srv.start(max_sessions=1)
    c = _client(srv)
    seen = c.run()
    srv.join(10)
    assert [s.tick for s in seen] == list(range(401))
    assert seen[0].flags == 1 and all(s.flags == 0 for s in seen[1:])
    assert [s.sim_time_ns for s in seen] == [k * 1_000_000 for k in range(401)]
    assert c.hellos and c.hellos[0].role == P.ROLE.PLANT and c.hellos[0].tick_hz == 1000
    st = srv.sessions[0]
    assert (st.end, st.ticks) == ("ticks", 400)
    assert all(getattr(st, k) == 0 for k in COUNTERS)
    log = read_log(path)
    assert log["columns"] == log_columns(paced=False)
    assert np.array_equal(log["tick"], np.arange(400))
    q = _q(log)
    assert np.array_equal(q[0], Q0)
    err = np.abs(q[-1] - TARGET)
    assert np.all(err < PD_BOUND_RAD), err
    # the logged counts are what the client was sent
    counts = np.stack([log[f"counts{i}"] for i in range(1, 7)], axis=1)
    assert np.array_equal(counts, np.array([s.counts for s in seen[:400]]))
    assert np.all(srv.plant.voltages == 0.0)  # session over: unpowered
    # the server's stepping path is Plant.step's: replaying the logged actuations through
    # Plant.step reproduces the logged trajectory bit for bit
    duties = np.stack([log[f"duty{i}"] for i in range(1, 7)], axis=1)
    p = Plant()
    p.reset(Q0)
    for k in range(399):
        p.step(duties[k], int(log["enable"][k]))
        assert np.array_equal(p.q, q[k + 1])


def _garbage_hook(rng):
    def hook(client, sense):
        if sense.tick % 37 == 5:  # random bytes, then a delimiter
            client.sock.sendall(bytes(rng.integers(1, 256, size=int(rng.integers(1, 40)), dtype=np.uint8)) + b"\x00")
        if sense.tick % 53 == 7:  # a good frame with a corrupted byte
            frame = bytearray(P.HilActuate(tick=sense.tick, duty=(1000,) * 6, enable=63).encode(0))
            frame[5] ^= 0x10
            client.sock.sendall(bytes(frame))
        if sense.tick % 61 == 11:  # an oversize run
            client.sock.sendall(b"\x01" * 600 + b"\x00")
    return hook


def _replay(tmp_path, name):
    srv, path = _serve(tmp_path, name, max_ticks=300)
    srv.start(max_sessions=1)
    _client(srv).run(hook=_garbage_hook(np.random.default_rng(42)))
    srv.join(10)
    return path.read_bytes(), srv.sessions[0]


def test_lockstep_replay_is_byte_identical(tmp_path):
    """Same controller inputs (including the same garbage at the same ticks) → the same
    log, byte for byte, from two independent server runs."""
    a, sa = _replay(tmp_path, "a.csv")
    b, sb = _replay(tmp_path, "b.csv")
    assert a == b
    assert sa.malformed > 0 and sa.malformed == sb.malformed
    assert sa.malformed_by_reason.keys() >= {"oversize"}
    assert sa.ticks == 300 and sa.end == "ticks"


def test_garbage_is_counted_and_never_applied(tmp_path):
    """Unterminated garbage swallows the next actuation (one malformed frame): the server
    times out, re-sends the sense and carries on; a 3000-byte run is dropped as oversize."""
    srv, path = _serve(tmp_path, max_ticks=200, timeout=0.5)
    srv.start(max_sessions=1)
    c = _client(srv)

    def hook(client, sense):
        if sense.tick == 10 and not hook.done:
            hook.done = True
            client.sock.sendall(b"\x00\x00garbage without delimiter")
        if sense.tick == 20:
            client.sock.sendall(os.urandom(3000).replace(b"\x00", b"\x01") + b"\x00")

    hook.done = False
    seen = c.run(hook=hook)
    srv.join(10)
    st = srv.sessions[0]
    assert st.end == "ticks" and st.ticks == 200
    assert st.malformed == 2 and st.malformed_by_reason.get("oversize") == 1
    assert st.timeouts == 1
    assert [s.tick for s in seen].count(10) == 2  # tick 10 was sensed twice
    log = read_log(path)
    assert np.array_equal(log["tick"], np.arange(200))  # still one row per step
    assert log["malformed"][-1] == 2 and log["timeouts"][-1] == 1


def test_invalid_and_wrong_tick_actuations(tmp_path):
    srv, path = _serve(tmp_path, max_ticks=60)
    srv.start(max_sessions=1)
    c = _client(srv)

    def hook(client, sense):
        if sense.tick == 5:
            client.send_raw_actuate(sense.tick, (-32768,) * 6, 63)  # duty out of range
        if sense.tick == 6:
            client.send_raw_actuate(sense.tick, (0,) * 6, 0xFF)  # enable bits 6, 7
        if sense.tick == 7:
            client.send(sense.tick + 3, np.ones(6))  # wrong tick echo: ignored
        if sense.tick == 8:
            client.send(sense.tick - 1, np.ones(6))  # stale echo: ignored

    c.run(hook=hook)
    srv.join(10)
    st = srv.sessions[0]
    assert (st.invalid, st.wrong_tick, st.end, st.ticks) == (2, 2, "ticks", 60)
    assert [n.reason for n in c.naks] == [P.NAK.OUT_OF_RANGE] * 2
    log = read_log(path)
    duties = np.stack([log[f"duty{i}"] for i in range(1, 7)], axis=1)
    assert not np.any(duties[5:9] == 1.0)  # none of the bad actuations was applied
    assert log["invalid"][-1] == 2 and log["wrong_tick"][-1] == 2


def test_disconnect_mid_run_leaves_plant_safe_and_server_alive(tmp_path):
    srv, path = _serve(tmp_path, max_ticks=100)
    srv.start(max_sessions=2)
    c = _client(srv)
    c.run(hook=lambda client, s: s.tick < 30)  # hangs up at tick 30 with drives powered
    deadline = time.monotonic() + 10
    while len(srv.sessions) < 1 or not srv.sessions[0].end:
        assert time.monotonic() < deadline
        time.sleep(0.01)
    assert srv.sessions[0].end == "disconnect" and srv.sessions[0].ticks == 30
    assert np.all(srv.plant.voltages == 0.0)
    # a new controller gets a freshly reset plant
    seen = _client(srv).run()
    srv.join(10)
    assert seen[0].tick == 0 and seen[0].flags == 1
    assert srv.sessions[1].end == "ticks" and srv.sessions[1].ticks == 100
    text = path.read_text()
    assert "# session 1 end=disconnect tick=30" in text and "# session 2 start" in text


def test_slow_controller_lockstep_times_out_safely(tmp_path):
    """A controller that stalls past the timeout: drives go safe, the sense is re-sent,
    the plant does not advance while it waits; after max_timeouts it is dropped."""
    srv, _ = _serve(tmp_path, max_ticks=40, timeout=0.3, max_timeouts=3)
    srv.start(max_sessions=1)
    c = _client(srv)
    s = None
    for _ in range(20):
        s = c.recv_sense()
        c.send(s.tick, np.full(6, 0.5))
    s = c.recv_sense()  # tick 20, drives powered at 0.5 duty; now go silent
    assert s.tick == 20 and np.all(srv.plant.voltages != 0.0)
    again = c.recv_sense()  # re-sent after the timeout
    assert again.tick == 20 and np.all(srv.plant.voltages == 0.0)
    c.send(again.tick, np.full(6, 0.5))  # answering resumes the run
    assert c.recv_sense().tick == 21
    resent = []  # silence now: two re-sends, then dropped at the third timeout
    while (s := c.recv_sense()) is not None:
        resent.append(s.tick)
    assert resent == [21, 21]
    st = srv.sessions[0]
    assert st.end == "timeout" and st.timeouts == 4 and st.ticks == 21
    srv.join(10)
    assert np.all(srv.plant.voltages == 0.0)


def test_paced_mode_counts_late_actuations_and_goes_safe(tmp_path):
    srv, path = _serve(tmp_path, mode="paced", max_ticks=150, timeout=0.03)
    srv.start(max_sessions=1)
    c = _client(srv)

    def delay(tick):
        if 40 <= tick < 45:
            return 0.004  # a few ticks late
        if tick == 80:
            return 0.06  # longer than the timeout: drives go safe
        return 0.0

    c.run(delay=delay)
    srv.join(10)
    st = srv.sessions[0]
    assert st.end == "ticks" and st.ticks == 150
    assert st.late >= 5 and st.timeouts >= 1  # ≥: a loaded machine may stall us too
    log = read_log(path)
    assert log["columns"] == log_columns(paced=True)
    en = log["enable"]
    assert np.any(en == 0)  # the safe stretch after the long stall
    rtt = log["rtt_us"][~np.isnan(log["rtt_us"])]
    assert len(rtt) > 0 and np.all(rtt >= 0)
    assert "timeout" in path.read_text()


def _cli_run(log, *extra):
    proc = subprocess.Popen(
        [sys.executable, "-m", "beearm.sim.server", "--port", "0", "--ticks", "50", "--sessions", "1",
         "--log", str(log), *extra],
        stdout=subprocess.PIPE, text=True,
    )
    try:
        line = proc.stdout.readline()
        assert "listening on 127.0.0.1:" in line, line
        port = int(line.split("127.0.0.1:")[1].split()[0])
        plant = Plant()
        seen = PDClient(port, plant.counts_per_rad, np.full(6, 0.1)).run()
        out, _ = proc.communicate(timeout=30)
    finally:
        proc.kill()
    return proc.returncode, seen, out


def test_cli_serves_one_session_and_replays_across_processes(tmp_path):
    """Two server processes, same controller → byte-identical logs (no dependence on
    hash seeds or process state)."""
    rc, seen, out = _cli_run(tmp_path / "a.csv", "--friction-scale", "1.5", "--noise-counts", "2", "--seed", "3")
    assert rc == 0
    assert len(seen) == 51 and "ticks=50 end=ticks" in out
    text = (tmp_path / "a.csv").read_text()
    assert "friction_scale=1.5" in text and "noise_counts=2.0" in text
    rc, _, _ = _cli_run(tmp_path / "b.csv", "--friction-scale", "1.5", "--noise-counts", "2", "--seed", "3")
    assert rc == 0
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


def test_cli_rejects_bad_arguments():
    proc = subprocess.run(
        [sys.executable, "-m", "beearm.sim.server", "--port", "0", "--q0", "9", "0", "0", "0", "0", "0"],
        capture_output=True, text=True, timeout=60,
    )
    assert proc.returncode == 2 and "outside the joint limits" in proc.stderr


class _Sink:
    def __init__(self):
        self.data = b""

    def sendall(self, b):
        self.data += b


_ACT = P.BY_NAME["hil_actuate"]


@settings(max_examples=400, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.lists(st.integers(-32768, 32767), min_size=6, max_size=6),
    st.integers(0, 255),
    st.integers(0, 255),
)
@example(7, [32767, -32767, 0, 1, -1, 5], 63, 0)  # valid
@example(7, [-32768, 0, 0, 0, 0, 0], 63, 0)  # duty out of range
@example(7, [0] * 6, 64, 0)  # enable bit 6
@example(7, [0] * 6, 0, 1)  # reserved
def test_fast_actuation_path_agrees_with_the_catalogue(tick, duty, enable, reserved):
    """The server's per-tick check of hil_actuate accepts exactly what
    beearm.wire.codec.validate_body accepts, with the same values; the rest is NAKed."""
    import struct

    from beearm.sim.server import Actuation, Stats

    body = struct.pack(_ACT.struct_format, tick, *duty, enable, reserved)
    frame = P.Frame(_ACT.type_id, 0, 1, body)
    srv = PlantServer.__new__(PlantServer)  # only _handle's state is needed
    srv._seq, srv.plant = 0, None
    sink, stats = _Sink(), Stats()
    got = srv._handle(sink, frame, stats)
    if P.validate_body(_ACT.type_id, body) == "NONE":
        v = P.unpack(_ACT.type_id, body)
        assert got == Actuation(v["tick"], v["duty"], v["enable"]) and stats.invalid == 0 and not sink.data
    else:
        assert got is None and stats.invalid == 1
        (nak,) = P.Decoder().feed(sink.data)
        assert P.decode(nak).reason == P.NAK.OUT_OF_RANGE


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 255), st.integers(0, 0xFFFF), st.binary(min_size=0, max_size=600))
def test_fast_frame_encoder_matches_the_reference(type_id, seq, body):
    from beearm.sim.server import _crc16, fast_frame

    raw = P.raw_frame(type_id, seq, body)
    assert _crc16(raw[:-2]) == P.crc16(raw[:-2])
    assert fast_frame(type_id, seq, body) == P.cobs_encode(raw) + b"\x00"


@settings(max_examples=300, deadline=None)
@given(st.lists(st.one_of(
    st.binary(max_size=80),
    st.builds(lambda t, d, e, flip: (lambda b: b[:flip] + bytes([b[flip] ^ 1]) + b[flip + 1:] if flip < len(b) else b)(
        P.HilActuate(tick=t, duty=tuple(d), enable=e).encode(3)),
        st.integers(0, 2**32 - 1), st.lists(st.integers(-32767, 32767), min_size=6, max_size=6),
        st.integers(0, 63), st.integers(0, 40)),
), max_size=8), st.integers(1, 50))
def test_fast_decoder_matches_the_reference(chunks, cut):
    """Same frames, verdicts and counters as beearm.wire.codec.Decoder, whatever the bytes
    and however they are split into reads."""
    from beearm.sim.server import _Decoder

    stream = b"".join(chunks)
    ref, fast = P.Decoder(keep_verdicts=True), _Decoder(keep_verdicts=True)
    want = ref.feed(stream)
    got = []
    for i in range(0, len(stream), cut):
        got += fast.feed(stream[i:i + cut])
    assert got == want and fast.verdicts == ref.verdicts and fast.stats() == ref.stats()
