"""Run every libFuzzer driver fw/fuzz/fuzz_*.c briefly under ASan+UBSan (make test).

Each driver gets 200 000 inputs or 10 s, whichever comes first, starting from its
committed seed corpus fw/fuzz/corpus/<name>/ if any; a crash, leak, timeout, sanitizer
report, or a run that executed fewer than MIN_RUNS inputs (a driver that does not
really run) fails.  ≥ 10⁶ inputs per driver with
execs/s and coverage: ``make bench BENCH=fuzz``.  A deliberately broken driver checks
that the runner really reports crashes.
"""

from __future__ import annotations

import subprocess

import pytest

import fuzzrun
from support import require_tool

RUNS, SECONDS, MIN_RUNS = 200_000, 10, 2_000


@pytest.fixture(scope="module")
def fuzz_out():
    require_tool("clang")
    return fuzzrun.build()


def test_drivers_exist():
    assert "protocol" in fuzzrun.fuzzer_names()


@pytest.mark.parametrize("name", fuzzrun.fuzzer_names())
def test_fuzzer_runs_clean(fuzz_out, name):
    res = fuzzrun.run(fuzz_out / f"fuzz_{name}", RUNS, SECONDS)
    assert res.ok, f"fuzz_{name}: artefacts {res.artifacts}\n{res.log_tail}"
    assert res.runs >= MIN_RUNS, f"fuzz_{name} executed only {res.runs} inputs\n{res.log_tail}"
    assert res.cov > 0


def test_runner_reports_a_crash(tmp_path):
    """A driver with a heap over-read on input "BUG" must fail with an artefact."""
    clang = require_tool("clang")
    src = tmp_path / "fuzz_bug.c"
    src.write_text(
        "#include <stdint.h>\n#include <stdlib.h>\n#include <string.h>\n"
        "int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n);\n"
        "int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n) {\n"
        "  uint8_t *p = malloc(n ? n : 1); if (!p) return 0; memcpy(p, d, n);\n"
        "  volatile uint8_t sink = 0;\n"
        "  if (n == 3 && p[0] == 'B' && p[1] == 'U' && p[2] == 'G') sink = p[n + 4];\n"
        "  (void)sink; free(p); return 0;\n}\n"
    )
    exe = tmp_path / "fuzz_bug"
    subprocess.run([clang, "-g", "-O1", "-fsanitize=fuzzer,address", str(src), "-o", str(exe)], check=True)
    seeds = tmp_path / "seeds"
    seeds.mkdir()
    (seeds / "bug").write_bytes(b"BUG")
    res = fuzzrun.run(exe, 1000, 10, seed_dirs=[seeds])
    assert not res.ok and any(a.startswith("crash-") for a in res.artifacts), res.log_tail
