"""Repository promises that are easy to break by accident."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from support import IN_CI, ROOT


def _tracked() -> list[str]:
    if not shutil.which("git") or not (ROOT / ".git").exists():
        if IN_CI:  # CI always runs in a clone: these promises must be checked there
            pytest.fail("not a git checkout (or git missing): the tracked files cannot be listed")
        pytest.skip("not a git checkout")
    out = subprocess.run(["git", "-C", str(ROOT), "ls-files"], capture_output=True, text=True, check=True)
    return [p for p in out.stdout.splitlines() if p]


def test_no_machine_specific_paths_in_tracked_files():
    """Generated docs and headers must not carry this checkout's absolute path."""
    needle = str(ROOT).encode()
    bad = []
    for rel in _tracked():
        path = ROOT / rel
        if path.is_file() and needle in path.read_bytes():
            bad.append(rel)
    assert not bad, f"files naming the checkout path {ROOT}: {bad}"


def test_no_scratch_paths_in_tracked_files():
    """Nothing tracked points into a machine's scratch space (the system temp folder): a
    reader elsewhere cannot open it, and a command writing there is not re-runnable as
    documented."""
    import re

    pat = re.compile(rb"(?<![\w.])/" + b"tmp/")  # spelled apart so this file does not match
    bad = [rel for rel in _tracked() if (ROOT / rel).is_file() and pat.search((ROOT / rel).read_bytes())]
    assert not bad, f"files naming temp-folder paths: {bad}"


def test_ci_runs_exactly_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    assert "make test" in readme
    commands = [ln.strip() for ln in ci.splitlines() if ln.strip() and not ln.strip().startswith("#")]
    assert commands[-1] == "make test"
