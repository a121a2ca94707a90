"""Run the benchmarks and write their results into docs/benchmarks.md.

Every ``tests/bench/bench_<name>.py`` defines ``TITLE`` and ``run() -> str`` (Markdown
with the *measured* figures).  Each result is kept in its own section of
docs/benchmarks.md between ``<!-- bench:<name> -->`` markers, headed by the command that
reproduces it and the machine it ran on, so ``make bench BENCH=<name>`` refreshes one
section and leaves the others as they were measured.
"""

from __future__ import annotations

import argparse
import datetime as dt
import fcntl
import importlib.util
import os
import platform
import re
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
DOC = ROOT / "docs" / "benchmarks.md"

PREAMBLE = """# Benchmarks

Every figure below was measured by `make bench` (or the per-section command shown) on
the machine named in its section.  Targets from the issues are stated next to the
figure; nothing here is typed in by hand.  Timing tests never gate `make test`.
"""


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"


def load(name: str):
    path = HERE / f"bench_{name}.py"
    spec = importlib.util.spec_from_file_location(f"bench_{name}", path)
    mod = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(HERE.parent))
    spec.loader.exec_module(mod)
    return mod


def sections(text: str) -> dict[str, str]:
    pat = re.compile(r"<!-- bench:(\w+) -->\n(.*?)<!-- /bench:\1 -->\n", re.S)
    return {m.group(1): m.group(2) for m in pat.finditer(text)}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", help="comma-separated bench names")
    args = ap.parse_args()
    names = sorted(p.stem[len("bench_"):] for p in HERE.glob("bench_*.py"))
    chosen = args.only.split(",") if args.only else names
    unknown = set(chosen) - set(names)
    if unknown:
        print(f"unknown benchmarks: {sorted(unknown)}; have {names}")
        return 2
    failed = []
    new: dict[str, str] = {}
    for name in chosen:
        mod = load(name)
        print(f"== bench {name}: {mod.TITLE}", flush=True)
        t0 = time.perf_counter()
        try:
            body = mod.run()
        except Exception as exc:  # a broken benchmark is reported, not papered over
            failed.append(name)
            body = f"**This benchmark failed:** `{type(exc).__name__}: {exc}`\n"
        took = time.perf_counter() - t0
        new[name] = (
            f"## {mod.TITLE}\n\n"
            f"Command: `make bench BENCH={name}` · measured {dt.date.today().isoformat()} "
            f"on {machine()} · took {took:.1f} s\n\n{body.rstrip()}\n\n"
        )
        print(body)
    # Re-read just before writing: benchmarks run for minutes, and another run may have
    # rewritten other sections meanwhile (reading at start-up would undo those).
    # The lock makes concurrent runs (two terminals) serialise their read-modify-write.
    with open(DOC.with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        old = sections(DOC.read_text()) if DOC.exists() else {}
        old.update(new)
        out = [PREAMBLE]
        for name in sorted(old):
            if name in names:
                out.append(f"<!-- bench:{name} -->\n{old[name]}<!-- /bench:{name} -->\n")
        DOC.write_text("\n".join(out))
    print(f"wrote {DOC.relative_to(ROOT)}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
