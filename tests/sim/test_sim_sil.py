"""SIL smoke test: the real firmware (build/fw/host/fw-host, POSIX shim) against the MuJoCo
plant server in lockstep.  fw-host starts disarmed, so it runs its tick and answers every
sense with drives disabled; the point here is the wire: HELLO both ways, one actuation
per tick echoing the right tick, nothing malformed, a clean end on both sides.  (Armed
closed-loop runs belong to `beearm hil` and the experiments.)"""

from __future__ import annotations

import subprocess

import numpy as np

from beearm.sim.plant import Plant
from beearm.sim.server import COUNTERS, PlantServer, read_log
from support import fw_build


def test_fw_host_in_lockstep_with_the_plant(tmp_path):
    exe = fw_build("host", "fw-host") / "fw-host"
    log = tmp_path / "sil.csv"
    q0 = np.array([0.0, 0.4, 0.0, 0.6, 0.0, 0.0])
    srv = PlantServer(Plant(), max_ticks=300, q0=q0, log_path=log).start(max_sessions=1)
    fw = subprocess.Popen([str(exe), "--plant", f"tcp://127.0.0.1:{srv.port}"],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        srv.join(60)
        fw.terminate()  # fw-host outlives its plant link (a board would); SIGTERM = clean stop
        out, _ = fw.communicate(timeout=30)
    finally:
        fw.kill()
        srv.stop()
    st = srv.sessions[0]
    assert (st.end, st.ticks) == ("ticks", 300), (st, out)
    assert all(getattr(st, c) == 0 for c in COUNTERS) and st.unexpected == 0, st
    assert fw.returncode == 0 and "plant link closed" in out, out
    data = read_log(log)
    assert np.array_equal(data["tick"], np.arange(300))
    assert np.all(data["enable"] == 0)  # disarmed firmware: drives off
    assert np.all(srv.plant.voltages == 0.0)
