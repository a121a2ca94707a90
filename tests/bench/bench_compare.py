"""The controller comparison (issue #13) as `beearm compare` runs it, with its statistics.

Every (kind, optimiser, seed) cell is tuned on the training cases, measured on the
validation and test sets (SIL runs of the firmware) and analysed by beearm.rig.compare:
medians with bootstrap CIs, paired Wilcoxon tests with Holm correction and effect sizes,
the verdict next to the paper's claim.  The production setting — 10 seeds × 4
optimisers × 3 kinds at 5000 evaluations — is 600,000 evaluations plus 1,200 SIL runs,
many hours on 2 cores; the defaults here are that setting, and BEEARM_COMPARE_SEEDS,
BEEARM_COMPARE_BUDGET, BEEARM_COMPARE_METHODS, BEEARM_COMPARE_KINDS, BEEARM_COMPARE_CRITERION,
BEEARM_COMPARE_GAINS, BEEARM_COMPARE_STRUCTURE and BEEARM_COMPARE_WORKERS set it (the section says which setting produced it).
Results are kept in build/compare-bench/runs/ and resumed, so an interrupted bench
continues.  With a budget below 1000 the populations are scaled down as bench_tuning
does (ABC SN = 5, GA pop 10, ACO_R k = 10, 5 ants) so each optimiser makes many steps.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

TITLE = "Controller comparison: train / validation / test, statistics over seeds and optimisers"
ROOT = Path(__file__).resolve().parents[2]
SMALL = {"ga": {"pop": 10}, "acor": {"k": 10, "ants": 5, "q": 0.1}, "abc": {"sn": 5}, "mabc": {"sn": 5}}


def run() -> str:
    from beearm.rig import compare as C

    seeds = int(os.environ.get("BEEARM_COMPARE_SEEDS", "10"))
    budget = int(os.environ.get("BEEARM_COMPARE_BUDGET", "5000"))
    methods = os.environ.get("BEEARM_COMPARE_METHODS", ",".join(C.METHODS)).split(",")
    kinds = os.environ.get("BEEARM_COMPARE_KINDS", ",".join(C.KINDS)).split(",")
    criterion = os.environ.get("BEEARM_COMPARE_CRITERION", "mse")
    workers = int(os.environ.get("BEEARM_COMPARE_WORKERS", str(os.cpu_count() or 1)))
    gains = os.environ.get("BEEARM_COMPARE_GAINS", "group")
    structure = os.environ.get("BEEARM_COMPARE_STRUCTURE", "paper")
    out = ROOT / "build" / "compare-bench"
    t0 = time.monotonic()
    runs = C.study(out, kinds, methods, range(seeds), budget, criterion, workers,
                   log=lambda s: print(s, file=sys.stderr, flush=True),
                   optim_params=SMALL if budget < 1000 else None, gains=gains, structure=structure)
    result = C.analyse(runs)
    setting = (f"BEEARM_COMPARE_SEEDS={seeds} BEEARM_COMPARE_BUDGET={budget} "
               f"BEEARM_COMPARE_METHODS={','.join(methods)} BEEARM_COMPARE_KINDS={','.join(kinds)} "
               f"BEEARM_COMPARE_CRITERION={criterion} BEEARM_COMPARE_GAINS={gains} "
               f"BEEARM_COMPARE_STRUCTURE={structure}")
    md = C.report(runs, result, out, f"{setting} make bench BENCH=compare")
    C.write_selected(runs, result, out)
    body = md.read_text().split("\n", 2)[2]  # drop the page title
    wall = time.monotonic() - t0
    return (f"Setting: `{setting}` ({len(runs)} cells; this invocation {wall / 60:.1f} min, cells already in "
            f"build/compare-bench/runs were read).  Box plot and selected tables: build/compare-bench/.\n"
            + body.replace("![test scores](compare_box.png)", ""))
