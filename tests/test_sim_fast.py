"""The C lockstep plant (sim/cplant/plant_fast.c) against the Python reference plant:
same actuations → bit-identical joint states and identical encoder counts; and fw-host
closing the loop through it."""

from __future__ import annotations

import socket
import subprocess

import numpy as np
import pytest

from beearm import protocol as P
from beearm.sim.fast import FastPlant
from beearm.sim.plant import Plant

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
    assert np.abs(log["q"][-1] - HOME).max() > 0.01  # the arm really moved


def test_fw_host_closes_the_loop_through_the_c_plant(tmp_path):
    from beearm.native import build

    exe = build("host", "fw-host") / "fw-host"
    fp = FastPlant(ticks=3000, q0=HOME, workdir=tmp_path)
    fw = subprocess.run([str(exe), "--plant", f"tcp://127.0.0.1:{fp.port}", "--exit-with-plant",
                         "--telemetry-every", "0"], capture_output=True, text=True, timeout=120)
    summary = fp.wait(timeout=30)
    assert fw.returncode == 0, fw.stderr
    assert "ticks=3000" in summary and "malformed=0" in summary and "wrong_tick=0" in summary
    log = fp.log()
    assert len(log) == 3000 and not log["enable"].any()  # never armed: drives stay off
