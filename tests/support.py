"""Shared test helpers (import with ``from support import ...``).

Not named conftest: tests/hw/rtl has its own conftest.py, and a plain ``import conftest``
would pick whichever pytest imported first.

Tool policy: a check that needs an external tool (iverilog, qemu-arm-static, an ARM
cross compiler, clang) is *skipped* locally when the tool is missing, so a developer
sees what did not run; under CI (``CI`` set, as .ci/run is run) a missing tool is a
*failure*, because .ci/run installs all of them and a skip there would hide a gap.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
IN_CI = bool(os.environ.get("CI"))


def require_tool(name: str) -> str:
    """Path of executable ``name``; skip (locally) or fail (CI) when it is missing."""
    path = shutil.which(name)
    if path is None:
        msg = f"required tool '{name}' not found on PATH"
        if IN_CI:
            pytest.fail(msg + " (CI must install it: see .ci/run)")
        pytest.skip(msg)
    return path


def fw_build(variant: str, *targets: str) -> Path:
    """Build the firmware in ``variant`` (see fw/Makefile); returns build/fw/<variant>."""
    from beearm.native import build

    return build(variant, *targets)


def run_c_test(binary: Path, *args: str, runner: list[str] | None = None, input: str | None = None):
    """Run a C unit-test program; assert it exits 0 and printed its 'N passed, 0 failed'."""
    cmd = [*(runner or []), str(binary), *args]
    proc = subprocess.run(cmd, capture_output=True, text=True, input=input, timeout=600)
    sys.stdout.write(proc.stdout)
    assert proc.returncode == 0, f"{binary.name} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc


def arm_when_ready(link, timeout: float = 10.0) -> None:
    """ARM, retried while the firmware answers NAK NOT_READY (no plant snapshot yet: a
    board on a serial line starts ticking only when the plant's first sense arrives, and
    under load that can be after the test's first command)."""
    import time

    from beearm.wire.link import NakError

    deadline = time.monotonic() + timeout
    while True:
        try:
            link.arm()
            return
        except NakError as exc:
            if exc.reason_name != "NOT_READY" or time.monotonic() > deadline:
                raise
            time.sleep(0.02)


def process_start_time(pid: int) -> str | None:
    """A running process's start time (/proc/PID/stat field 22: with the pid, it names the
    process), or None when there is none — or only a zombie, dead and waiting for a reaper
    (in a container nobody may reap a killed orphan)."""
    from pathlib import Path as _Path

    try:
        stat = _Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return None
    fields = stat[stat.rindex(")") + 2:].split()
    return None if fields[0] in "ZX" else fields[19]


def wait_process_gone(pid: int, started: str, timeout: float) -> bool:
    """Until process (pid, start time) is gone (or a zombie); False after timeout."""
    import time

    deadline = time.monotonic() + timeout
    while process_start_time(pid) == started:
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True
