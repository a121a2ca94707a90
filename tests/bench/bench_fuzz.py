"""libFuzzer campaigns: ≥ 10⁶ inputs per driver fw/fuzz/fuzz_*.c under ASan+UBSan.

For each driver: inputs executed, wall time, execs/s, edges reached (libFuzzer ``cov``)
out of the instrumented edges of the whole binary (core library included, so the ratio
understates coverage of the code under test), features, corpus growth, verdict.
"""

from __future__ import annotations

import fuzzrun

TITLE = "Fuzzing (libFuzzer + ASan + UBSan, ≥ 10⁶ inputs per driver)"
RUNS = 1_000_000
MAX_SECONDS = 1200


def run() -> str:
    out = fuzzrun.build()
    rows = []
    failed = []
    for name in fuzzrun.fuzzer_names():
        r = fuzzrun.run(out / f"fuzz_{name}", RUNS, MAX_SECONDS)
        if not r.ok or r.runs < RUNS:
            failed.append(f"fuzz_{name}: ok={r.ok} runs={r.runs} artefacts={r.artifacts}")
        rows.append(
            f"| `fuzz_{name}` | {r.runs:,} | {r.seconds:.0f} | {r.execs_per_s:,} | "
            f"{r.cov} / {r.edges_total} | {r.features} | {r.corpus_in} → {r.corpus_out} new | "
            f"{'clean' if r.ok else 'FAILED: ' + ', '.join(r.artifacts)} |"
        )
    text = [
        "| driver | inputs | s | execs/s | edges reached / instrumented | features | corpus (seeds → added) | result |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
        *rows,
        "",
        "Build: `make -C fw fuzz` (clang `-fsanitize=fuzzer,address,undefined`, `-O1`); each run "
        "starts from the committed seeds in `fw/fuzz/corpus/<name>/` and adds new inputs to a "
        "scratch directory.  The machine's 2 cores are shared, so execs/s is a lower bound.",
    ]
    if failed:
        raise RuntimeError("; ".join(failed))
    return "\n".join(text)
