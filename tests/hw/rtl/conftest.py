"""RTL suite fixtures: the ``sim`` parameter over both simulators, and a per-simulator
summary at the end of the run (``make sim`` prints which simulators actually ran)."""

from __future__ import annotations

import collections

import pytest
from harness import SIMULATORS, require_simulator

# Re-exported: see tests/conftest.py (a test's `from conftest import` may land here).
from support import IN_CI, ROOT, fw_build, require_tool, run_c_test  # noqa: F401

_tally: dict[str, collections.Counter] = {s: collections.Counter() for s in SIMULATORS}


@pytest.fixture(params=SIMULATORS)
def sim(request) -> str:
    """Simulator name; skips (locally) / fails (CI) when that simulator is missing."""
    require_simulator(request.param)
    return request.param


def pytest_runtest_logreport(report):
    if report.when == "call" or (report.when == "setup" and report.outcome != "passed"):
        for s in SIMULATORS:
            if f"[{s}" in report.nodeid or f"-{s}]" in report.nodeid or f"-{s}-" in report.nodeid:
                _tally[s][report.outcome] += 1
                break


def pytest_terminal_summary(terminalreporter):
    if not any(_tally[s] for s in SIMULATORS):
        return
    terminalreporter.section("RTL simulators")
    for s in SIMULATORS:
        t = _tally[s]
        ran = "RAN" if t["passed"] or t["failed"] else "DID NOT RUN"
        terminalreporter.write_line(
            f"{s:10s} {ran:12s} passed={t['passed']} failed={t['failed']} skipped={t['skipped']}"
        )
