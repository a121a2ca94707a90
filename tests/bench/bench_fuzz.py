"""libFuzzer campaigns: ≥ 10⁶ inputs per driver fw/fuzz/fuzz_*.c under ASan+UBSan.

For each driver: inputs executed, wall time, execs/s, edges reached (libFuzzer ``cov``)
out of the edges instrumented in that driver's binary (the core objects it links),
features, corpus growth, verdict.  A driver that has its own benchmark
(``tests/bench/bench_<name>_fuzz.py``, e.g. with driver-specific options) is reported
there and only listed here.  A crash fails the benchmark; a driver that hits the time
cap before 10⁶ inputs is reported as such, with the count it reached.
"""

from __future__ import annotations

from pathlib import Path

import fuzzrun

TITLE = "Fuzzing (libFuzzer + ASan + UBSan, ≥ 10⁶ inputs per driver)"
RUNS = 1_000_000
MAX_SECONDS = 1800
HERE = Path(__file__).resolve().parent


def run() -> str:
    out = fuzzrun.build()
    rows, crashed, elsewhere = [], [], []
    for name in fuzzrun.fuzzer_names():
        if (HERE / f"bench_{name}_fuzz.py").exists():
            elsewhere.append(f"`fuzz_{name}` (section `{name}_fuzz`)")
            continue
        r = fuzzrun.run(out / f"fuzz_{name}", RUNS, MAX_SECONDS)
        if not r.ok:
            crashed.append(f"fuzz_{name}: artefacts {r.artifacts}")
        verdict = "clean" if r.ok else "FAILED: " + ", ".join(r.artifacts)
        if r.ok and r.runs < RUNS:
            verdict = f"clean, but time cap ({MAX_SECONDS} s) hit before 10⁶ inputs"
        rows.append(
            f"| `fuzz_{name}` | {r.runs:,} | {r.seconds:.0f} | {r.execs_per_s:,} | "
            f"{r.cov} / {r.edges_total} | {r.features} | {r.corpus_in} → {r.corpus_out} new | {verdict} |"
        )
    text = [
        "| driver | inputs | s | execs/s | edges reached / instrumented | features | corpus (seeds → added) | result |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
        *rows,
        "",
        "Build: `make -C fw fuzz` (clang `-fsanitize=fuzzer,address,undefined`, `-O1`); each run "
        "starts from the committed seeds in `fw/fuzz/corpus/<name>/` (if any) and adds new inputs "
        "to a scratch directory.  The machine's 2 cores are shared with other jobs, so execs/s "
        "is a lower bound.",
    ]
    if elsewhere:
        text.append("Reported in their own sections: " + ", ".join(elsewhere) + ".")
    if crashed:
        raise RuntimeError("; ".join(crashed))
    return "\n".join(text)
