"""Building the plant's C helpers (plant_fast, the tuning episode) against the ``mujoco``
wheel: its headers and shared library, found next to the Python package, and one
rebuild rule for both.

Rebuilt when the output is missing or older than any dependency (sources, the firmware
library they link, the wheel's ``libmujoco.so`` and ``mjdata.h`` — the mjModel/mjData
layouts are compiled in, so a new wheel needs a new build).  A file lock serialises
concurrent builders (pytest workers, bench jobs); the result is written to a temporary
file and renamed, so a process still running or mapping the old file keeps its inode.
"""

from __future__ import annotations

import fcntl
import os
import subprocess
from pathlib import Path

from beearm.paths import BUILD


def mujoco_sdk(what: str) -> tuple[Path, Path]:
    """(the wheel's directory, its libmujoco.so*) — RuntimeError naming ``what`` if the
    wheel ships no C headers or library."""
    import mujoco

    mj = Path(mujoco.__file__).parent
    so = sorted(mj.glob("libmujoco.so*"))
    if not so or not (mj / "include" / "mujoco" / "mujoco.h").exists():
        raise RuntimeError(f"the mujoco wheel has no C headers/library to build {what} against")
    return mj, so[0]


def compile_flags(mj: Path, so: Path) -> tuple[list[str], list[str]]:
    """(compile flags, link flags) for the wheel at ``mj``."""
    return [f"-I{mj / 'include'}"], [f"-L{mj}", f"-l:{so.name}", f"-Wl,-rpath,{mj}"]


def build_if_stale(out: Path, deps: list[Path], cmd: list[str]) -> Path:
    """Run ``cmd`` (with ``-o`` appended) unless ``out`` is newer than every dependency."""
    mj, so = mujoco_sdk(out.name)
    deps = [*deps, so, mj / "include" / "mujoco" / "mjdata.h"]
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(BUILD / f".{out.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if out.exists() and out.stat().st_mtime >= max(f.stat().st_mtime for f in deps if f.exists()):
            return out
        tmp = out.with_name(out.name + ".tmp")
        r = subprocess.run([*cmd, "-o", str(tmp)], capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"building {out.name} failed:\n{r.stderr}")
        os.replace(tmp, out)
    return out
