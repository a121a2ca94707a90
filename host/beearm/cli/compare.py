"""``beearm compare``: the controller comparison with train / validation / test sets.

    beearm compare [--kinds pid,fuzzy_pid,fopid] [--methods mabc,abc,ga,acor]
                   [--seeds 10] [--budget 5000] [--criterion mse] [--workers N | --scheduler ADDR]
                   [--out build/compare] [--analyse-only]

Tunes every (kind, optimiser, seed) cell on the training cases, measures each tuned
table on the validation and test sets (SIL runs), and writes ``compare.md`` (medians with
bootstrap CIs, paired Wilcoxon tests with Holm correction and effect sizes, the verdict
next to the paper's claim), ``compare.json``, ``compare_box.png`` and the
validation-selected parameter file of each kind (``selected_<kind>.toml``).  Cells already
in ``OUT/runs/`` with the same budget and criterion are read, not re-run, so an
interrupted study resumes; ``--analyse-only`` only re-does the statistics.  The
production setting (10 seeds × 4 optimisers × 3 kinds at 5000 evaluations) takes hours
on 2 cores; the set definitions and scores are in ``beearm.rig.compare``.

Exit codes: 0 done; 1 bad option or no results; 2 usage (argparse).
"""

from __future__ import annotations

import shlex
import sys
from pathlib import Path

from beearm.rig import compare as C
from beearm.tuning import problem as tuning


def _list(text: str, allowed, what: str) -> list[str]:
    items = [s.strip() for s in text.split(",") if s.strip()]
    bad = [s for s in items if s not in allowed]
    if bad or not items:
        raise ValueError(f"--{what}: {', '.join(bad) or 'empty'} not in {', '.join(allowed)}")
    return items


def _compare(args) -> int:
    try:
        kinds = _list(args.kinds, C.KINDS, "kinds")
        methods = _list(args.methods, C.METHODS, "methods")
        tuning.check_criterion(args.criterion)
        tuning.check_structure(args.structure)
        if args.gains not in tuning.GAIN_LAYOUTS:
            raise ValueError(f"--gains: one of {', '.join(tuning.GAIN_LAYOUTS)}")
        if args.seeds < 1 or args.budget < 1:
            raise ValueError("--seeds and --budget must be ≥ 1")
        if args.scheduler is not None and args.workers is not None:
            raise ValueError("--workers and --scheduler exclude each other (the cluster's workers evaluate)")
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    out = Path(args.out)
    if args.analyse_only:
        runs = [C.load_run(p) for p in sorted((out / "runs").glob("*.json"))]
        runs = [r for r in runs if r.kind in kinds and r.method in methods]
    else:
        try:
            runs = C.study(out, kinds, methods, range(args.seeds), args.budget, args.criterion, args.workers,
                           log=lambda s: print(s, file=sys.stderr), gains=args.gains, structure=args.structure,
                           scheduler=args.scheduler)
        except (OSError, ImportError, ValueError) as exc:  # scheduler unreachable or malformed, no dask: saved cells stay
            print(f"error: {exc} (finished cells are kept in {out / 'runs'}; re-run to resume)", file=sys.stderr)
            return 1
    if not runs:
        print(f"error: no results in {out / 'runs'}", file=sys.stderr)
        return 1
    result = C.analyse(runs)
    command = (f"beearm compare --kinds {','.join(kinds)} --methods {','.join(methods)} --seeds {args.seeds} "
               f"--budget {args.budget} --criterion {args.criterion} --gains {args.gains} "
               f"--structure {args.structure} --out {shlex.quote(str(out))}")
    md = C.report(runs, result, out, command, plan=(kinds, methods, range(args.seeds)))
    C.write_selected(runs, result, out)
    print(md.read_text())
    return 0


def register(sub) -> None:
    p = sub.add_parser("compare", help="controller comparison: tune per seed/optimiser, test on held-out cases, statistics")
    p.add_argument("--kinds", default=",".join(C.KINDS), help="controller kinds, comma-separated")
    p.add_argument("--methods", default=",".join(C.METHODS), help="optimisers, comma-separated")
    p.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1 per (kind, optimiser)")
    p.add_argument("--budget", type=int, default=5000, help="objective evaluations per tuning run")
    p.add_argument("--criterion", default=tuning.CRITERIA[0], help=f"tuning criterion ({', '.join(tuning.CRITERIA)})")
    p.add_argument("--gains", default=tuning.GAIN_LAYOUTS[0], help=f"gene layout ({', '.join(tuning.GAIN_LAYOUTS)})")
    p.add_argument("--structure", default=tuning.STRUCTURES[0],
                   help=f"loop around the genes ({', '.join(tuning.STRUCTURES)}; beearm.tuning.problem)")
    p.add_argument("--workers", type=int, default=None, help="processes per tuning run (default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="evaluate the tuning runs on a Dask distributed cluster (tcp://host:port); the "
                        "production study (10 seeds x 4 optimisers x 3 kinds x 5000) is ~18 CPU-hours")
    p.add_argument("--out", default="build/compare", help="output folder (results are resumed from OUT/runs)")
    p.add_argument("--analyse-only", action="store_true", help="only redo the statistics on OUT/runs")
    p.set_defaults(func=_compare)
