"""Emulators die with the Python process that started them (``beearm.rig.emulate.spawn``).

A child Python process starts a stand-in for QEMU (``sleep``) through the same spawning
helper ``Emulator`` uses (same Popen arguments: its own session), from its main thread or
from a worker thread that has already exited, and is then killed (SIGTERM with its default
action, or SIGKILL): no Python code runs, so atexit cannot help.  The grandchild must be
gone within a few seconds.  Before the fix it ran on for ever (QEMU spinning a core).  The
worker-thread case also holds the stand-in alive while its parent process lives: Linux's
parent-death signal watches the forking *thread*, so a naive prctl in the caller's thread
would kill it when that thread returns.  The same with the real QEMU:
tests/fw/test_emulator.py::test_qemu_dies_when_the_python_process_is_killed.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from support import process_start_time, wait_process_gone

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")

CHILD = r"""
import subprocess, sys, threading, time
from beearm.rig import emulate

procs = []
def start():
    procs.append(emulate.spawn(["sleep", "60"], stdin=subprocess.DEVNULL, start_new_session=True))

if sys.argv[1] == "thread":
    t = threading.Thread(target=start)
    t.start()
    t.join()
else:
    start()
print(procs[0].pid, flush=True)
time.sleep(60)
"""


def run_child(script: str, *argv: str) -> tuple[subprocess.Popen, int, str]:
    """Start ``python -c script argv…``; returns it, the pid it printed, its start time."""
    child = subprocess.Popen([sys.executable, "-c", script, *argv], stdout=subprocess.PIPE, text=True)
    line = child.stdout.readline()
    if not line.strip():
        child.kill()
        child.wait()
        pytest.fail(f"child printed no pid (rc {child.returncode})")
    pid = int(line)
    started = process_start_time(pid)
    assert started is not None, "the spawned process is not running"
    return child, pid, started


def kill_and_check(child: subprocess.Popen, pid: int, started: str, sig: int) -> None:
    """Kill the child Python with sig; its grandchild pid must be gone within 5 s."""
    try:
        assert process_start_time(pid) == started
        child.send_signal(sig)
        assert child.wait(timeout=5) == -sig
        assert wait_process_gone(pid, started, 5.0), \
            f"pid {pid} outlived its parent, killed by {signal.Signals(sig).name}"
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
        if process_start_time(pid) == started:  # the failing case: leave no orphan behind
            os.kill(pid, signal.SIGKILL)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
@pytest.mark.parametrize("where", ["main", "thread"])
def test_spawned_process_dies_with_its_parent(where, sig):
    child, pid, started = run_child(CHILD, where)
    if where == "thread":  # the thread that asked for it has returned: still running
        time.sleep(0.3)
        assert process_start_time(pid) == started, "killed when the thread that started it exited"
    kill_and_check(child, pid, started, sig)


def test_spawn_reports_a_failed_start_in_the_callers_thread():
    from beearm.rig import emulate

    with pytest.raises(FileNotFoundError):
        emulate.spawn(["/nonexistent/qemu-system-arm"])
