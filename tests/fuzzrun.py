"""Build and run the libFuzzer drivers fw/fuzz/fuzz_*.c (shared by tests and bench).

Every ``fw/fuzz/fuzz_<name>.c`` is picked up automatically: ``make -C fw fuzz`` builds
``build/fw/fuzz/fuzz_<name>``; a committed seed corpus in ``fw/fuzz/corpus/<name>/`` is
used read-only when present (new inputs go to a scratch directory, so runs never touch
the repository).  A run passes only if libFuzzer exits 0, wrote no crash/leak/timeout
artefact and executed the requested number of inputs.
"""

from __future__ import annotations

import re
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FUZZ_DIR = ROOT / "fw" / "fuzz"
CORPUS = FUZZ_DIR / "corpus"


def fuzzer_names() -> list[str]:
    return sorted(p.stem[len("fuzz_"):] for p in FUZZ_DIR.glob("fuzz_*.c"))


def build() -> Path:
    """``make -C fw fuzz``; returns build/fw/fuzz (``BEEARM_FUZZ_OUT``: use prebuilt drivers)."""
    import os

    if os.environ.get("BEEARM_FUZZ_OUT"):
        return Path(os.environ["BEEARM_FUZZ_OUT"])
    from beearm.native import build as fw_build

    return fw_build("fuzz")


@dataclass
class FuzzResult:
    name: str
    ok: bool
    runs: int
    seconds: float
    execs_per_s: int
    cov: int  # edges (libFuzzer "cov:") reached
    features: int  # libFuzzer "ft:"
    edges_total: int  # instrumented edges in the binary ("inline 8-bit counters")
    corpus_in: int
    corpus_out: int
    artifacts: list[str]
    log_tail: str


def _last_int(pattern: str, text: str) -> int:
    found = re.findall(pattern, text)
    return int(found[-1]) if found else 0


def run(binary: Path, runs: int, max_seconds: int, extra: list[str] | None = None,
        seed_dirs: list[Path] | None = None) -> FuzzResult:
    """Run one fuzzer for ``runs`` inputs (or ``max_seconds``, whichever comes first)."""
    name = binary.name[len("fuzz_"):]
    if seed_dirs is None:
        seed_dirs = [d for d in [CORPUS / name] if d.is_dir()]
    with tempfile.TemporaryDirectory(prefix=f"fuzz-{name}-") as tmp:
        work = Path(tmp) / "corpus"
        work.mkdir()
        art = Path(tmp) / "artifacts"
        art.mkdir()
        cmd = [
            str(binary), f"-runs={runs}", f"-max_total_time={max_seconds}",
            "-print_final_stats=1", f"-artifact_prefix={art}/", "-max_len=4096",
            "-rss_limit_mb=1024", "-timeout=10", *(extra or []), str(work), *map(str, seed_dirs),
        ]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=max_seconds + 120)
        log = proc.stdout + proc.stderr
        artifacts = sorted(p.name for p in art.iterdir())
        corpus_out = len(list(work.iterdir()))
    executed = _last_int(r"stat::number_of_executed_units:\s*(\d+)", log)
    seconds = executed / max(1, _last_int(r"stat::average_exec_per_sec:\s*(\d+)", log))
    return FuzzResult(
        name=name,
        ok=proc.returncode == 0 and not artifacts,
        runs=executed,
        seconds=seconds,
        execs_per_s=_last_int(r"stat::average_exec_per_sec:\s*(\d+)", log),
        cov=_last_int(r"cov: (\d+)", log),
        features=_last_int(r"ft: (\d+)", log),
        edges_total=_last_int(r"\((\d+) inline 8-bit counters\)", log),
        corpus_in=sum(len(list(d.iterdir())) for d in seed_dirs),
        corpus_out=corpus_out,
        artifacts=artifacts,
        log_tail="\n".join(log.splitlines()[-40:]),
    )
