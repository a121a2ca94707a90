"""libFuzzer campaign on the controller table parser: ≥ 10⁶ inputs of fw/fuzz/fuzz_tables.c
under ASan+UBSan (the issue's "long random-mutation run of the C parser, no crash").

The driver's modes (raw image, length/CRC sealed, default image with byte patches,
see the driver's header) let mutations past the CRC into every payload check; -max_len
is raised to hold a whole FOPID image (5,988 bytes) in raw mode.  `make test` runs the
same driver briefly (tests/fw/test_fuzz.py).
"""

from __future__ import annotations

import fuzzrun

TITLE = "Table parser fuzzing (libFuzzer + ASan + UBSan, ≥ 10⁶ inputs)"
RUNS = 1_000_000
MAX_SECONDS = 3000


def run() -> str:
    out = fuzzrun.build()
    r = fuzzrun.run(out / "fuzz_tables", RUNS, MAX_SECONDS, extra=["-max_len=8192"])
    row = (f"| `fuzz_tables` | {r.runs:,} | {r.seconds:.0f} | {r.execs_per_s:,} | "
           f"{r.cov} / {r.edges_total} | {r.features} | {r.corpus_in} → {r.corpus_out} new | "
           f"{'clean' if r.ok else 'FAILED: ' + ', '.join(r.artifacts)} |")
    if not r.ok or r.runs < RUNS:
        raise RuntimeError(f"fuzz_tables: ok={r.ok} runs={r.runs} artefacts={r.artifacts}\n{r.log_tail}")
    return "\n".join([
        "| driver | inputs | s | execs/s | edges reached / instrumented | features | corpus (seeds → added) | result |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
        row,
        "",
        "Invariants checked on every input: rejections return a known reason and leave the "
        "staging table zeroed; accepted images encode back to the identical bytes; every "
        "accepted fuzzy scheduler yields gains within [0, largest consequent] or its fallback. "
        "Edges are counted over the whole instrumented binary (core library included). "
        "The machine's 2 cores are shared with other jobs, so execs/s is a lower bound.",
    ])
