"""Literature check of the optimisers (Karaboga & Basturk's ABC test set).

Sphere (±100), Rosenbrock (±30), Rastrigin (±5.12), Griewank (±600) and Ackley (±32) at
D = 30, 500,000 objective evaluations per run; ABC colonies SN = 25, limit = SN·D.
beearm's four optimisers run 30 runs each (an ensemble advancing in lockstep, one
objective call per phase, see beearm.optim); the external references (niapy's ABC,
pycma's CMA-ES, scipy's differential evolution) run fewer runs, stated in the table,
because their per-evaluation Python overhead would take hours here.  Each reference gets
the same evaluation cap (CMA-ES also stops on its default convergence criteria, which
it usually meets well before the cap; DE runs with tol = 0, polish off).

Reference (Karaboga & Akay 2009 / the reference C code, 10 runs at this setting):
Sphere, Rastrigin, Griewank < 1e-12, Ackley ≈ 3e-14, Rosenbrock mean 0.17 (sd 0.26).

Environment: BEEARM_OPTIM_RUNS (ours, default 30), BEEARM_OPTIM_EXT_RUNS (DE, default
2), BEEARM_OPTIM_CMA_RUNS (default 1), BEEARM_OPTIM_NIAPY_RUNS (default 1) and
BEEARM_OPTIM_NIAPY_FUNCS (default sphere,rastrigin), BEEARM_OPTIM_WORKERS (default 2),
BEEARM_OPTIM_DEADLINE (s, default 1800: jobs not started by then are reported as not run),
BEEARM_OPTIM_EVALS (default 500000; smaller only for trying the bench out).
The table is also written into docs/abc.md between its bench markers.
"""

from __future__ import annotations

import multiprocessing
import os
import re
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

# One BLAS thread per worker: pycma's eigendecompositions with a multi-threaded BLAS in
# two workers on a shared 2-core machine ran ~20x slower (measured).  The workers are
# spawned, so they read these before importing numpy.
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import numpy as np  # noqa: E402

TITLE = "Optimisers: literature check (D = 30, 500,000 evaluations)"

D = 30
EVALS = int(os.environ.get("BEEARM_OPTIM_EVALS", "500000"))
RUNS = int(os.environ.get("BEEARM_OPTIM_RUNS", "30"))
EXT_RUNS = int(os.environ.get("BEEARM_OPTIM_EXT_RUNS", "2"))
CMA_RUNS = int(os.environ.get("BEEARM_OPTIM_CMA_RUNS", "1"))
# jobs not started this many seconds after the bench began are cancelled and reported
DEADLINE = float(os.environ.get("BEEARM_OPTIM_DEADLINE", "1800"))
NIAPY_RUNS = int(os.environ.get("BEEARM_OPTIM_NIAPY_RUNS", "1"))
# niapy's ABC deep-copies an individual per move (~0.7 ms per evaluation here)
NIAPY_FUNCS = os.environ.get("BEEARM_OPTIM_NIAPY_FUNCS", "sphere,rastrigin").split(",")
WORKERS = int(os.environ.get("BEEARM_OPTIM_WORKERS", "2"))
OURS = ["abc", "mabc", "ga", "acor"]
LABEL = {"abc": "classic ABC (beearm)", "mabc": "modified ABC (beearm)", "ga": "real-coded GA (beearm)",
         "acor": "ACO_R (beearm)", "niapy_abc": "niapy ABC", "cma": "CMA-ES (pycma)",
         "scipy_de": "DE (scipy)"}
FUNCS = ["sphere", "rosenbrock", "rastrigin", "griewank", "ackley"]
KARABOGA = {"sphere": "< 1e-12", "rosenbrock": "0.17 (sd 0.26)", "rastrigin": "< 1e-12",
            "griewank": "< 1e-12", "ackley": "≈ 3e-14"}
# GA population 100 and ACO_R 50 ants per iteration (not the interactive defaults 50 and
# 10): half / a fifth of the steps, the per-step Python overhead being the bench's cost.
# ACO_R q = 0.1: Socha & Dorigo's q = 1e-4 is for 2 ants; with 50 ants every ant samples
# around the best solution and the archive collapses (measured at 100,000 evaluations,
# 10 runs, median: Sphere 0.67 / 3e-78 / 2e-44, Rastrigin 128 / 101 / 164, Ackley
# 8.3 / 5.6 / 7e-15 for q = 1e-4 / 0.01 / 0.1)
PARAMS = {"abc": {"sn": 25, "limit": 25 * D}, "mabc": {"sn": 25, "limit": 25 * D}, "ga": {"pop": 100},
          "acor": {"ants": 50, "q": 0.1}}
ROOT = Path(__file__).resolve().parents[2]
ABC_DOC = ROOT / "docs" / "abc.md"


def _ours(method: str, fname: str, seed: int):
    from beearm import optim
    from optim_functions import FUNCTIONS
    f, h = FUNCTIONS[fname]
    t = time.perf_counter()
    opt = optim.make(method, f, -h * np.ones(D), h * np.ones(D), budget=EVALS, seed=seed, runs=RUNS,
                     **PARAMS[method])
    opt.run()
    assert int(opt.evaluations.max()) <= EVALS
    return method, fname, opt.best_f.tolist(), time.perf_counter() - t, int(opt.evaluations.min())


def _external(name: str, fname: str, seed: int):
    from optim_functions import FUNCTIONS
    f, h = FUNCTIONS[fname]
    lo, hi = -h * np.ones(D), h * np.ones(D)
    t = time.perf_counter()
    rng = np.random.default_rng(seed)
    n = [0]

    def fc(X):  # rows as the references hand them over, counted
        X = np.atleast_2d(X)
        n[0] += X.shape[0]
        return f(X)

    if name == "scipy_de":
        from scipy.optimize import differential_evolution
        pop = 15  # scipy's default popsize multiplier: 450 members at D = 30
        r = differential_evolution(lambda X: fc(X.T), list(zip(lo, hi)), popsize=pop, maxiter=EVALS // (pop * D) - 1,
                                   tol=0, atol=0, polish=False, seed=seed, vectorized=True, updating="deferred")
        best, used = float(r.fun), n[0]
    elif name == "cma":
        import cma
        # bounds by projection (f at the clipped point): pycma's own boundary handler
        # costs more Python time per iteration than the whole bench can afford
        x0 = lo + rng.random(D) * (hi - lo)
        es = cma.CMAEvolutionStrategy(x0, 0.3 * 2 * h, {"maxfevals": EVALS, "seed": seed + 1, "verbose": -9})
        best = np.inf
        while not es.stop():
            X = np.clip(np.asarray(es.ask()), lo, hi)
            y = fc(X)
            best = min(best, float(y.min()))
            es.tell(list(X), y.tolist())
        used = n[0]
    elif name == "niapy_abc":
        from niapy.algorithms.basic import ArtificialBeeColonyAlgorithm
        from niapy.problems import Problem
        from niapy.task import Task

        class P(Problem):
            def __init__(self):
                super().__init__(dimension=D, lower=-h, upper=h)

            def _evaluate(self, x):
                return float(fc(np.asarray(x)[None, :])[0])

        task = Task(problem=P(), max_evals=EVALS)
        algo = ArtificialBeeColonyAlgorithm(population_size=50, limit=25 * D, seed=seed)
        _, best = algo.run(task)
        best, used = float(best), n[0]
    else:
        raise ValueError(name)
    return name, fname, [best], time.perf_counter() - t, used


def _fmt(v: float) -> str:
    return f"{v:.3g}" if v != 0 else "0"


def run() -> str:
    # spawned workers unpickle the job functions by module name: make this module
    # importable as itself however the runner loaded it
    import sys
    import types
    if __name__ not in sys.modules:
        me = types.ModuleType(__name__)
        me.__dict__.update(globals())
        sys.modules[__name__] = me
    here = str(Path(__file__).resolve().parent)
    if here not in sys.path:
        sys.path.insert(0, here)
    jobs = []
    for i, fname in enumerate(FUNCS):  # ours first (they are the check), longest first
        for j, m in enumerate(OURS):
            jobs.insert(0 if m in ("acor", "ga") else len(jobs), (_ours, m, fname, 1000 + 10 * i + j))
    for fname in FUNCS:
        for r in range(EXT_RUNS):
            jobs.append((_external, "scipy_de", fname, r))
        for r in range(CMA_RUNS):
            jobs.append((_external, "cma", fname, r))
    for fname in FUNCS:
        for r in range(NIAPY_RUNS if fname in NIAPY_FUNCS else 0):
            jobs.append((_external, "niapy_abc", fname, r))
    res: dict[tuple[str, str], list[float]] = {}
    wall: dict[tuple[str, str], float] = {}
    used: dict[tuple[str, str], list[int]] = {}
    missing: dict[str, str] = {}
    cancelled = 0
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=WORKERS, mp_context=multiprocessing.get_context("spawn")) as pool:
        futs = [(job[1], pool.submit(*job)) for job in jobs]
        for name, fu in futs:
            if time.perf_counter() - t0 > DEADLINE:
                for _, f in futs:
                    f.cancel()
            if fu.cancelled():
                continue
            try:
                n, fname, vals, took, ev = fu.result()
            except ImportError as exc:
                missing[name] = str(exc)
                continue
            res.setdefault((n, fname), []).extend(vals)
            wall[(n, fname)] = wall.get((n, fname), 0.0) + took
            used.setdefault((n, fname), []).append(ev)
        cancelled = sum(f.cancelled() for _, f in futs)
    total = time.perf_counter() - t0
    lines = [
        f"{EVALS:,} evaluations per run, D = {D}; ABC: SN = 25 food sources (colony 50), limit = SN·D = {25 * D}. "
        f"Modified ABC: w(0) = 0.9 → w(n_t) = 0.4, centre = bounds (= eq. 4 on these symmetric boxes), "
        f"mutation every cycle. GA: population 100, 2 elites, binary tournament, SBX η = 15 p = 0.9, "
        f"polynomial mutation η = 20 p = 1/D. ACO_R: k = 50, 50 ants per iteration, q = 0.1, ξ = 0.85. "
        f"External references with fewer runs than ours (bench time; stated per row); "
        f"{cancelled} queued reference jobs were cancelled at the {DEADLINE:.0f} s deadline. "
        f"time (s) = wall seconds of each job in its worker ({WORKERS} worker processes, total "
        f"{total:.0f} s wall, machine shared with other jobs).",
        "",
        "| function | algorithm | runs | mean | sd | best | worst | evals/run | time (s) |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for fname in FUNCS:
        lines.append(f"| {fname} | Karaboga's reference (literature) | 10 | {KARABOGA[fname]} | | | | 500,000 | |")
        for n in OURS + ["niapy_abc", "cma", "scipy_de"]:
            v = res.get((n, fname))
            if not v:
                why = f"not run: {missing[n]}" if n in missing else "not run (bench time; see above)"
                lines.append(f"| {fname} | {LABEL[n]} | 0 | {why} | | | | | |")
                continue
            a = np.array(v)
            ev = used[(n, fname)]
            evs = f"{min(ev):,}" if min(ev) == max(ev) else f"{min(ev):,}–{max(ev):,}"
            lines.append(f"| {fname} | {LABEL[n]} | {a.size} | {_fmt(a.mean())} | {_fmt(a.std(ddof=1) if a.size > 1 else 0.0)} "
                         f"| {_fmt(a.min())} | {_fmt(a.max())} | {evs} | {wall[(n, fname)]:.0f} |")
    table = "\n".join(lines) + "\n"
    _write_abc_doc(table)
    return table


def _write_abc_doc(table: str) -> None:
    """Replace the table between the markers in docs/abc.md (the doc must exist)."""
    if not ABC_DOC.exists():
        return
    text = ABC_DOC.read_text()
    pat = re.compile(r"(<!-- bench:optim-table -->\n).*?(<!-- /bench:optim-table -->)", re.S)
    if pat.search(text):
        body = "Command: `make bench BENCH=optim`\n\n" + table
        ABC_DOC.write_text(pat.sub(lambda m: m.group(1) + body + m.group(2), text))
