"""`--help` of every program prints its usage and exits 0.

Programs: build/fw-host; the `beearm` command and every subcommand at any depth (found by
walking its argparse tree, so a new subcommand is covered without listing it here);
every module of the package that runs as `python -m beearm...` (found by its
`if __name__ == "__main__"` block); tests/bench/run.py (`make bench`).  A wrong option
still exits 2 (argparse's convention, and fw-host's).
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# source folder → the import name of its files (pyproject.toml's package-dir)
PACKAGE_DIRS = {"host/beearm": "beearm", "hw": "beearm.hw", "sim": "beearm.sim"}


def _python_m_modules() -> list[str]:
    mods = []
    for folder, pkg in PACKAGE_DIRS.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT / folder).with_suffix("").parts
            name = ".".join((pkg, *rel))
            if rel[-1] == "__main__":
                mods.append(name.rsplit(".", 1)[0])
            elif re.search(r'^if __name__ == "__main__"', path.read_text(), re.M):
                mods.append(name.removesuffix(".__init__"))
    return mods


def _subcommand_paths() -> list[tuple[str, ...]]:
    from beearm.cli import build_parser

    out: list[tuple[str, ...]] = []

    def walk(parser: argparse.ArgumentParser, path: tuple[str, ...]) -> None:
        out.append(path)
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    walk(sub, (*path, name))

    walk(build_parser(), ())
    return out


def _run(cmd: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=ROOT)


def test_fw_host_help_exits_0():
    from beearm.native import build

    exe = build("host", "fw-host") / "fw-host"
    for flag in ("--help", "-h"):
        p = _run([str(exe), flag])
        assert p.returncode == 0, (flag, p.returncode, p.stderr)
        assert p.stdout.startswith("usage: fw-host"), p.stdout[:200]
        assert "--plant" in p.stdout and "Exit status" in p.stdout
    bad = _run([str(exe), "--no-such-option"])
    assert bad.returncode == 2 and bad.stderr.startswith("usage: fw-host")


@pytest.mark.parametrize("path", _subcommand_paths(), ids=lambda p: " ".join(("beearm", *p)))
def test_beearm_subcommand_help_exits_0(path, capsys):
    from beearm.cli import main

    with pytest.raises(SystemExit) as e:
        main([*path, "--help"])
    assert e.value.code in (0, None)
    assert capsys.readouterr().out.startswith("usage: beearm")


def test_beearm_console_script_help_exits_0():
    p = _run([sys.executable, "-m", "beearm.cli", "--help"])
    assert p.returncode == 0 and p.stdout.startswith("usage: beearm"), p.stderr
    assert _run([sys.executable, "-m", "beearm.cli", "--no-such-option"]).returncode == 2


@pytest.mark.parametrize("module", _python_m_modules())
def test_python_m_module_help_exits_0(module):
    p = _run([sys.executable, "-m", module, "--help"])
    assert p.returncode == 0, (module, p.returncode, p.stderr[-2000:])
    assert p.stdout.lstrip().startswith("usage:"), f"{module} --help printed no usage: {p.stdout[:200]!r}"


def test_bench_runner_help_exits_0():
    p = _run([sys.executable, str(ROOT / "tests" / "bench" / "run.py"), "--help"])
    assert p.returncode == 0 and p.stdout.lstrip().startswith("usage:"), p.stderr[-2000:]
