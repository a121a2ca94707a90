"""``beearm tune``: tune a controller on the plant with one of beearm's optimisers.

    beearm tune [--config tune.toml] [--kind fopid] [--method mabc] [--seed N]
                [--criterion mse|itae|engineer] [--gains group|joint] [--budget EVALS] [--workers N | --scheduler tcp://HOST:PORT]
                [--out PARAMS.toml] [--log LOG.csv]
                [--checkpoint FILE [--resume]]

The config file (TOML) may hold a ``[tune]`` table with the same keys as the options
(kind, method, criterion, seed, budget, workers, scheduler, out, log) and an ``[optimiser]`` table of method
parameters (e.g. ``sn = 10``); command-line options override the file.  Writes the best
controller as a parameter file (the tables schema; ``beearm export`` takes it) and a
convergence log (CSV: step, evaluations, best value, elapsed s; the value's column is
``best_mse_rad2`` or ``best_itae_rad``).  ``--criterion`` picks the objective
(``beearm.tuning.problem``): ``mse``, eq. 13, the paper's and the default, ``itae``, the
normalised time-weighted absolute error that also pays for settling, or ``engineer``,
circle tracking plus overshoot, settling, final-error and effort terms normalised by their
targets; the written file's header records it.  ``--gains joint`` searches one set of base
gains per joint instead of one per shoulder/wrist group.  With
``--checkpoint`` the optimiser state is saved every step; ``--resume`` continues from it
exactly.  Progress (tqdm) goes to stderr.  ``--scheduler`` evaluates each population on
the workers of a running Dask ``distributed`` scheduler instead of local processes (needs
the ``cluster`` extra and beearm installed on the workers); the result is bit-identical.

Exit codes: 0 done; 1 bad config / parameters / scheduler unreachable (10 s timeout); 2 usage (argparse); 3 output not writable.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from tqdm import tqdm

from beearm import optim
from beearm import tables as T
from beearm.tuning import problem as tuning

DEFAULT_BUDGET = 5000  # ≈ 3.5 min on 2 idle cores at ≈ 25 evaluations/s (docs/benchmarks.md)
OPTS = ("kind", "method", "criterion", "gains", "structure", "seed", "budget", "workers", "scheduler", "out", "log")


def _tune(args) -> int:

    cfg, oparams = {}, {}
    if args.config:
        try:
            raw = T.tomllib.loads(Path(args.config).read_text())
        except (OSError, ValueError) as exc:
            print(f"error: {args.config}: {exc}", file=sys.stderr)
            return 1
        unknown = set(raw) - {"tune", "optimiser"} | set(raw.get("tune", {})) - set(OPTS)
        if unknown:
            print(f"error: {args.config}: unknown key(s) {sorted(unknown)}", file=sys.stderr)
            return 1
        cfg, oparams = dict(raw.get("tune", {})), dict(raw.get("optimiser", {}))
    for k in OPTS:
        if getattr(args, k) is not None:
            cfg[k] = getattr(args, k)
    kind, method = cfg.get("kind", "fopid"), cfg.get("method", "mabc")
    criterion = cfg.get("criterion", tuning.CRITERIA[0])
    gains = cfg.get("gains", tuning.GAIN_LAYOUTS[0])
    structure = cfg.get("structure", tuning.STRUCTURES[0])
    seed, budget = cfg.get("seed", 0), cfg.get("budget", DEFAULT_BUDGET)
    out = Path(cfg.get("out", f"tuned_{kind}.toml"))
    log = Path(cfg.get("log", out.with_suffix(".log.csv")))
    ev = None
    try:
        tuning.check_criterion(criterion)
        tuning.check_structure(structure)
        lo, hi = tuning.bounds(kind, gains, structure)
        ev = tuning.evaluator(kind, cfg.get("workers"), cfg.get("scheduler"), criterion=criterion, gains=gains,
                              structure=structure)
        opt = optim.make(method, ev, lo, hi, budget=budget, seed=seed, **oparams)
        if args.resume:
            if not args.checkpoint:
                raise ValueError("--resume needs --checkpoint")
            opt.load(args.checkpoint)
    except (ValueError, TypeError, OSError, ImportError) as exc:
        if ev is not None:
            ev.close()
        print(f"error: {exc}", file=sys.stderr)
        return 1

    t0 = time.perf_counter()
    unit = tuning.UNITS[criterion]
    rows = [f"step,evaluations,best_{criterion}_{unit.replace('²', '2')},elapsed_s"]
    bar = tqdm(total=budget, initial=int(opt.evaluations.min()), unit="eval", file=sys.stderr,
               disable=not sys.stderr.isatty() and not args.progress)

    def progress(p):
        rows.append(f"{p.step},{p.evaluations},{p.best_f!r},{time.perf_counter() - t0:.3f}")
        bar.update(p.evaluations - bar.n)
        bar.set_postfix_str(f"best {criterion.upper()} {p.best_f:.4g} {unit}")

    with ev:
        res = opt.run(callback=progress, checkpoint=args.checkpoint, checkpoint_every=1 if args.checkpoint else 0)
    bar.close()
    cmd = "beearm tune " + " ".join(sys.argv[2:]) if len(sys.argv) > 2 else "beearm tune"
    what = {"mse": "eq. 13", "itae": "normalised ITAE", "engineer": "engineer's criterion"}[criterion]
    # line 2 keeps its eq. 13 format (tests/tuning/test_tuning_tables.py parses it); line 3 names
    # the criterion for every file
    header = (f"beearm controller parameters: {kind}, tuned by `{cmd}`\n"
              f"method {method}, seed {seed}, budget {budget} evaluations ({res.evaluations} used), "
              f"best training {criterion.upper()} {res.f!r} {unit} (beearm.tuning.problem, {what}; {tuning.describe()})\n"
              f"criterion {criterion} ({what}, {unit})" + ("" if gains == "group" else f"; gains per {gains}")
              + ("" if structure == "paper" else f"; structure {structure} (D on error, feedforward of "
                                                 f"{tuning.FEEDFORWARD_FILE.name})"))
    try:
        tuning.write_params(out, kind, res.x, header, gains, structure)
        log.write_text("\n".join(rows) + "\n")
    except OSError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 3
    print(f"best {criterion.upper()} {res.f:.6g} {unit} after {res.evaluations} evaluations; wrote {out} and {log}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("tune", help="tune a controller on the MuJoCo plant (modified ABC by default)")
    p.add_argument("--config", help="TOML file with [tune] and [optimiser] tables")
    p.add_argument("--kind", choices=["pid", "fuzzy_pid", "fopid"])
    p.add_argument("--method", choices=["mabc", "abc", "ga", "acor"])
    p.add_argument("--criterion", help="objective: mse (eq. 13, default), itae (settling-aware) or engineer "
                                       "(tracking + overshoot/settling/final-error specs + effort)")
    p.add_argument("--gains", help="base-gain genes: group (shoulder/wrist shared, default) or joint (per joint)")
    p.add_argument("--structure", help="the loop around the genes: paper (D on measurement, no feedforward; "
                                       "default) or feedforward (D on error + the identified feedforward, "
                                       "host/beearm/data/feedforward_mujoco.toml)")
    p.add_argument("--seed", type=int)
    p.add_argument("--budget", type=int, help=f"objective evaluations (default {DEFAULT_BUDGET})")
    p.add_argument("--workers", type=int, help="evaluation processes (default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="evaluate on a Dask distributed cluster (scheduler tcp://host:port)")
    p.add_argument("--out", help="parameter file to write (default tuned_KIND.toml)")
    p.add_argument("--log", help="convergence log CSV (default OUT with .log.csv)")
    p.add_argument("--checkpoint", help="optimiser state file, saved every step")
    p.add_argument("--resume", action="store_true", help="continue from --checkpoint")
    p.add_argument("--progress", action="store_true", help="progress bar even when stderr is not a terminal")
    p.set_defaults(func=_tune)
