"""Load the firmware's own C core (``build/fw/host/libbeearm.so``) through ctypes.

Host tools (IK cross-checks, tuning, experiments) call the *firmware's* arithmetic at C
speed; the pure-Python modules stay the independent reference.  The library is built on
first use with ``make -C fw VARIANT=host`` (a file lock serialises concurrent builds,
e.g. under pytest-xdist or a process pool).  Each concept module declares the
prototypes it uses (``argtypes``/``restype``) next to its Python reference.
"""

from __future__ import annotations

import ctypes
import fcntl
import os
import subprocess
from functools import lru_cache
from pathlib import Path

from beearm.paths import BUILD, FW


def build(variant: str = "host", *targets: str) -> Path:
    """Run ``make -C fw VARIANT=variant [targets]`` and return the variant's build dir."""
    out = BUILD / "fw" / variant
    BUILD.mkdir(parents=True, exist_ok=True)
    with open(BUILD / ".fw-build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        proc = subprocess.run(
            ["make", "-s", "-C", str(FW), f"VARIANT={variant}", *targets],
            capture_output=True,
            text=True,
        )
    if proc.returncode != 0:
        raise RuntimeError(
            f"firmware build failed (make -C fw VARIANT={variant}):\n{proc.stdout}\n{proc.stderr}"
        )
    return out


@lru_cache(maxsize=None)
def library() -> ctypes.CDLL:
    """The host build of the firmware core, built if needed (``BEEARM_LIB`` overrides)."""
    path = os.environ.get("BEEARM_LIB")
    if path is None:
        path = str(build("host") / "libbeearm.so")
    return ctypes.CDLL(path)
