"""The Python tree passes the linter configured in pyproject.toml ([tool.ruff]: pyflakes,
pycodestyle errors and warnings, import order) — what a reviewer would otherwise point
out by hand: unused imports, undefined names, imports mid-module, unsorted imports."""

from __future__ import annotations

import subprocess
import sys

from support import ROOT


def test_ruff_check_is_clean():
    proc = subprocess.run([sys.executable, "-m", "ruff", "check", "--output-format", "concise",
                           "host", "hw", "sim", "tests"], cwd=ROOT, capture_output=True, text=True)
    assert "No module named ruff" not in proc.stderr, "ruff is a dev dependency: make venv"
    assert proc.returncode == 0, proc.stdout + proc.stderr
