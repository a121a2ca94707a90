"""Fast lockstep plant: sim/cplant/plant_fast.c (MuJoCo's C API) behind the same wire
protocol as :mod:`beearm.sim.server`, for SIL runs at many times real time.

:class:`FastPlant` builds the server on first use (gcc against the ``mujoco`` wheel's
headers and library, and the firmware's protocol code), writes the arm's MJCF
(``beearm.sim.model.build_xml``, with the same payload/friction scales as
:class:`beearm.sim.plant.Plant`), starts it on 127.0.0.1 and reads its binary log.  The
Python server stays the reference and the full-featured one (paced mode, encoder noise,
CSV logs, robustness counters): ``tests/test_sim_fast.py`` checks that both give
bit-identical states for the same actuations.
"""

from __future__ import annotations

import fcntl
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from beearm.dh import N_JOINTS
from beearm.paths import BUILD, ROOT

from . import model as arm_model
from .params import load

SOURCE = ROOT / "sim" / "cplant" / "plant_fast.c"
EXE = BUILD / "sim" / "plant_fast"
LOG_DTYPE = np.dtype([("tick", "<u4"), ("q", "<f8", N_JOINTS), ("qd", "<f8", N_JOINTS),
                      ("counts", "<i4", N_JOINTS), ("duty_raw", "<i2", N_JOINTS), ("enable", "u1")])


def build() -> Path:
    """Compile plant_fast if it is missing or older than its sources."""
    import mujoco

    from beearm.native import build as fw_build

    lib = fw_build("host") / "libbeearm.a"
    mj = Path(mujoco.__file__).parent
    so = sorted(mj.glob("libmujoco.so*"))
    if not so or not (mj / "include" / "mujoco" / "mujoco.h").exists():
        raise RuntimeError("the mujoco wheel has no C headers/library to build plant_fast against")
    EXE.parent.mkdir(parents=True, exist_ok=True)
    with open(BUILD / ".plant_fast.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if EXE.exists() and EXE.stat().st_mtime >= max(SOURCE.stat().st_mtime, lib.stat().st_mtime):
            return EXE
        subprocess.run(["gcc", "-O2", "-std=c11", "-Wall", "-Wextra", "-Werror",
                        f"-I{mj / 'include'}", f"-I{ROOT / 'fw' / 'include'}", str(SOURCE), str(lib),
                        f"-L{mj}", f"-l:{so[0].name}", f"-Wl,-rpath,{mj}", "-lm", "-o", str(EXE)],
                       check=True, capture_output=True, text=True)
    return EXE


class FastPlant:
    """One lockstep session of plant_fast; ``port`` is where the controller connects."""

    def __init__(self, ticks: int, q0=None, payload_scale: float = 1.0, friction_scale: float = 1.0,
                 timeout_ms: int = 5000, workdir: Path | None = None):
        p = load()
        self.params = p
        exe = build()
        self.dir = Path(workdir or tempfile.mkdtemp(prefix="beearm-fast-"))
        self.dir.mkdir(parents=True, exist_ok=True)
        xml = self.dir / "arm.xml"
        xml.write_text(arm_model.build_xml(p, payload_scale=payload_scale, friction_scale=friction_scale))
        q0 = np.zeros(N_JOINTS) if q0 is None else np.asarray(q0, dtype=float)
        cpr = [p.counts_per_rad(i) for i in range(N_JOINTS)]
        self.log_path = self.dir / "plant.bin"
        port_file = self.dir / "port"
        self.ticks = ticks
        self.proc = subprocess.Popen(
            [str(exe), "--xml", str(xml), "--port", "0", "--port-file", str(port_file),
             "--substeps", str(p.substeps), "--ts-ns", str(round(p.ts * 1e9)), "--vbus", float(p.v_bus).hex(),
             "--cpr", ",".join(float(c).hex() for c in cpr), "--q0", ",".join(float(x).hex() for x in q0),
             "--ticks", str(ticks), "--log", str(self.log_path), "--timeout-ms", str(timeout_ms)],
            stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 10
        while not (port_file.exists() and port_file.read_text().strip()):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"plant_fast did not start: {self.proc.stderr.read()}")
            time.sleep(0.005)
        self.port = int(port_file.read_text())

    def wait(self, timeout: float | None = None) -> str:
        """Wait for the session to end; returns its summary line (raises on failure)."""
        _, err = self.proc.communicate(timeout=timeout)
        if self.proc.returncode != 0:
            raise RuntimeError(f"plant_fast failed ({self.proc.returncode}): {err.strip()}")
        return err.strip()

    def log(self) -> np.ndarray:
        return np.fromfile(self.log_path, dtype=LOG_DTYPE)
