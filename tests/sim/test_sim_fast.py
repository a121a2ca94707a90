"""The C lockstep plant (sim/cplant/plant_fast.c) against the Python reference plant:
same actuations → bit-identical joint states, motor currents and identical encoder
counts; the hold handshake of --control; and fw-host closing the loop through it."""

from __future__ import annotations

import socket
import struct
import subprocess

import numpy as np

from beearm.sim.fast import FastPlant
from beearm.sim.plant import Plant
from beearm.wire import codec as P

HOME = np.array([0.0, -0.4, 0.0, -0.9, 0.0, 0.0])


def _drive(port: int, duties_raw: np.ndarray, enables: np.ndarray) -> list:
    """A scripted controller: answer every sense with the next scripted actuation."""
    s = socket.create_connection(("127.0.0.1", port), timeout=10)
    dec = P.Decoder()
    senses = []
    k = 0
    while k < len(duties_raw):
        data = s.recv(65536)
        assert data, "plant closed early"
        for f in dec.feed(data):
            if f.type != P.BY_NAME["hil_sense"].type_id:
                continue
            m = P.decode(f)
            senses.append(m)
            if k < len(duties_raw):
                act = P.HilActuate(tick=m.tick, duty=tuple(int(x) for x in duties_raw[k]), enable=int(enables[k]))
                s.sendall(P.encode(act, m.tick & 0xFFFF))
                k += 1
    s.close()
    return senses


def test_c_plant_matches_python_plant_bit_for_bit(tmp_path):
    n = 400
    rng = np.random.default_rng(3)
    duties = rng.integers(-32767, 32768, (n, 6)).astype(np.int64)
    enables = rng.integers(0, 64, n)
    enables[:50] = 63
    fp = FastPlant(ticks=n, q0=HOME, workdir=tmp_path)
    senses = _drive(fp.port, duties, enables)
    fp.wait(timeout=30)
    log = fp.log()
    assert len(log) == n and list(log["tick"]) == list(range(n))

    ref = Plant()
    ref.reset(HOME)
    masks = np.array([[(m >> j) & 1 for j in range(6)] for m in range(64)], dtype=float)
    for k in range(n):
        assert np.array_equal(log["q"][k], ref.q), k          # bit-identical state
        assert np.array_equal(log["qd"][k], ref.qd), k
        assert np.array_equal(log["counts"][k], ref.counts), k
        assert tuple(senses[k].counts) == tuple(int(c) for c in ref.counts)
        ref.advance(duties[k] * (1.0 / 32768.0) * masks[enables[k]] * ref.v_bus)
        assert np.array_equal(log["current"][k], ref.current), k  # same arithmetic: torque / K_t
    assert np.abs(log["q"][-1] - HOME).max() > 0.01  # the arm really moved
    assert np.abs(log["current"]).max() > 0.1 and not log["counters"].any()
    s = fp.summary
    assert (s["end"], s["status"], s["ticks"]) == ("done", 0, n) and not s["ctrl"].any(), s


def test_fw_host_closes_the_loop_through_the_c_plant(tmp_path):
    from beearm.native import build

    exe = build("host", "fw-host") / "fw-host"
    fp = FastPlant(ticks=3000, q0=HOME, workdir=tmp_path)
    fw = subprocess.run([str(exe), "--plant", f"tcp://127.0.0.1:{fp.port}", "--exit-with-plant",
                         "--telemetry-every", "0"], capture_output=True, text=True, timeout=120)
    s = fp.wait(timeout=30)
    assert fw.returncode == 0, fw.stderr
    assert (s["end"], s["ticks"], s["malformed"], s["invalid"], s["wrong_tick"], s["unexpected"]) == \
        ("done", 3000, 0, 0, 0, 0), s
    log = fp.log()
    assert len(log) == 3000 and not log["enable"].any()  # never armed: drives stay off


def _session(port: int, per_tick, n: int, fp=None, holds=()) -> tuple[list, list]:
    """Answer n senses with the bytes ``per_tick(k, sense)``; with ``fp``, answer its holds
    (checking that no sense of a held tick arrives before GO).  Returns (senses, replies)."""
    s = socket.create_connection(("127.0.0.1", port), timeout=10)
    dec = P.Decoder()
    senses, replies, held = [], [], []
    pending_hold = list(holds)
    while len(senses) < n:
        if fp is not None and pending_hold and pending_hold[0] == len(senses):
            ev = fp.next_event(10)
            assert ev == ("hold", pending_hold[0]), ev
            held.append(pending_hold.pop(0))
            s.settimeout(0.05)  # the held plant must not send that tick's sense
            try:
                data = s.recv(65536)
            except socket.timeout:
                data = b""
            s.settimeout(10)
            assert all(f.type != P.BY_NAME["hil_sense"].type_id for f in dec.feed(data)), "sense during a hold"
            fp.go()
        data = s.recv(65536)
        assert data, "plant closed early"
        for f in dec.feed(data):
            if f.type != P.BY_NAME["hil_sense"].type_id:
                replies.append(f.type)
                continue
            m = P.decode(f)
            senses.append(m)
            s.sendall(per_tick(m.tick, m))
    s.close()
    return senses, replies


def _act(tick, duty=(1000, -2000, 300, 0, 0, 0), enable=63, seq=None):
    return P.encode(P.HilActuate(tick=tick, duty=duty, enable=enable), (tick if seq is None else seq) & 0xFFFF)


def test_counters_and_replies_match_the_python_server(tmp_path):
    """Garbage, bad CRC, an out-of-range actuation (NAKed), a stale tick, a duplicate
    answer and PINGs at fixed ticks, each in one send with that tick's actuation: the C
    plant's cumulative counters, currents and replies equal the Python server's, tick by
    tick (both handle every frame of one recv before the step)."""
    from beearm.sim.server import PlantServer, read_log

    n = 120
    rng = np.random.default_rng(11)
    bad = bytearray(_act(0))
    bad[3] ^= 0x40  # a flipped bit: CRC error
    events = {int(k): int(v) for k, v in zip(rng.choice(np.arange(5, n - 5), 30, replace=False),
                                             rng.integers(0, 5, 30))}

    def per_tick(k, _m):
        e = events.get(k)
        extra = b""
        if e == 0:
            extra = bytes(rng_bytes[k])
        elif e == 1:
            extra = bytes(bad)
        elif e == 2:  # duty −32768 is outside Q1.15's symmetric range: NAK, invalid
            extra = P.encode_frame(P.BY_NAME["hil_actuate"].type_id, 7,
                                   struct.pack(P.BY_NAME["hil_actuate"].struct_format, k, *[-32768] * 6, 63, 0))
        elif e == 3:
            extra = _act(k - 1)
        elif e == 4:
            extra = P.encode(P.Ping(nonce=k, t_send_ns=0), 9)
        tail = _act(k) if e != 4 or k % 2 else _act(k) + _act(k)  # some duplicates too
        return extra + tail

    rng_bytes = {k: rng.integers(1, 256, 17).astype(np.uint8).tobytes() + b"\x00" for k in range(n)}
    fp = FastPlant(ticks=n, q0=HOME, workdir=tmp_path / "c")
    _, rep_c = _session(fp.port, per_tick, n)
    sc = fp.wait(timeout=30)
    srv = PlantServer(Plant(), max_ticks=n, q0=HOME, log_path=tmp_path / "py.csv").start(max_sessions=1)
    _, rep_py = _session(srv.port, per_tick, n)
    srv.join(30)
    srv.stop()
    py = read_log(tmp_path / "py.csv")
    c = fp.log()
    from beearm.sim.server import COUNTERS

    assert COUNTERS == tuple(f for f in ("late", "malformed", "invalid", "wrong_tick", "timeouts"))
    for i, name in enumerate(COUNTERS):
        assert np.array_equal(c["counters"][:, i], py[name]), name
    for j in range(6):
        assert np.array_equal(c["current"][:, j], py[f"i{j + 1}"]), j
        assert np.array_equal(c["q"][:, j], py[f"q{j + 1}"]), j
    assert sorted(rep_c) == sorted(rep_py) and rep_c.count(P.BY_NAME["nak"].type_id) > 0
    assert c["counters"][-1][1:4].min() > 0  # malformed, invalid, wrong_tick all exercised
    st = srv.sessions[0]
    assert (sc["malformed"], sc["invalid"], sc["wrong_tick"]) == (st.malformed, st.invalid, st.wrong_tick)


def test_hold_handshake_and_abort(tmp_path):
    """--control: HOLD k before tick k's sense, nothing sent until GO; ABORT at a hold ends
    the session (status 6, end=abort) with the drives at 0 V and the log up to k − 1."""
    fp = FastPlant(ticks=50, q0=HOME, workdir=tmp_path / "a", holds=[0, 7, 30], wall_log=True)
    senses, _ = _session(fp.port, lambda k, m: _act(k), 30, fp=fp, holds=[0, 7])
    ev = fp.next_event(10)
    assert ev == ("hold", 30)
    fp.abort()
    s = fp.wait(timeout=30)
    assert (s["end"], s["status"], s["ticks"]) == ("abort", 6, 30) and not s["ctrl"].any(), s
    log = fp.log()
    assert list(log["tick"]) == list(range(30)) and [m.tick for m in senses] == list(range(30))
    w = fp.wall_ns()
    assert len(w) == 30 and np.all(np.diff(w.astype(np.int64)) > 0)
    # held 50 ms at tick 7 (the no-sense check above): the wall log shows it
    assert w[7] - w[6] > 40e6


def test_runner_gone_aborts_the_plant(tmp_path):
    """EOF on the control channel (the runner died) while no controller has connected,
    and while held: both end the session as an abort, never a hang."""
    fp = FastPlant(ticks=10, q0=HOME, workdir=tmp_path / "x", holds=[0])
    s = fp.wait(timeout=10)  # closes stdin
    assert (s["end"], s["status"], s["ticks"]) == ("abort", 6, 0), s
    fp = FastPlant(ticks=10, q0=HOME, workdir=tmp_path / "y", holds=[0, 3])
    c = socket.create_connection(("127.0.0.1", fp.port), timeout=10)
    assert fp.next_event(10) == ("hold", 0)
    fp.go()
    dec = P.Decoder()
    got = 0
    while got < 3:
        for f in dec.feed(c.recv(65536)):
            if f.type == P.BY_NAME["hil_sense"].type_id:
                c.sendall(_act(P.decode(f).tick))
                got += 1
    assert fp.next_event(10) == ("hold", 3)
    s = fp.wait(timeout=10)
    c.close()
    assert (s["end"], s["ticks"]) == ("abort", 3) and not s["ctrl"].any(), s
