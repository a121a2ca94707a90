"""Tuning speed and Fig. 13: GA, ACO_R, classic ABC and modified ABC on the tuning problem.

Problem: ``beearm.tuning.problem`` for the FOPID controller (15 genes; fitness = eq. 13, the
tracking MSE in rad² over the training set, MuJoCo plant closed through the C control
core).  One evaluation is 3.001 s of simulated time at 1 kHz (three episodes: steps,
circle, disturbance), each episode one C call (``beearm.sim.episode``).

(1) Evaluation rate: agents drawn uniformly in the box, evaluated in-process (one core;
    wall and per CPU-second) and through ``tuning.Evaluator`` over all cores (one batch
    per call, as the optimisers call it); the CPU split between building the candidate's
    table and the C episodes; modified-ABC runs with early termination on and off (the
    results must be bit-identical) for eq. 13 and the engineer criterion.  The default ``beearm tune --kind fopid`` (its default budget,
    ``tune_cli.DEFAULT_BUDGET``) is run as a subprocess and its wall time measured.
(2) Fig. 13: best-so-far fitness after each evaluation, for SEEDS seeds (0..SEEDS-1,
    each run its own generator: the run of seed s is the run `beearm tune --seed s`
    would make with these parameters) and EVALS evaluations per run (equal budgets).
    The curve is the running minimum of the values in the order the optimiser handed
    the rows over, so its resolution is one evaluation, not one step.  Plotted: median,
    mean, and min–max band over the seeds (log MSE axis).  All runs go through one
    process pool: every run is a thread whose objective submits its rows to the pool, so
    the 2 cores stay busy although a run's batches are small (5–10 rows).
(3) Time-to-target: threshold = the median final fitness of the optimiser whose median
    final fitness is the worst; per optimiser, the evaluations each seed needed to reach
    it (median over the seeds that reached it) and how many seeds reached it.

The budget (EVALS, default 600 per run) is set by the bench's 30-minute cap on this
shared 2-core machine at ~20–25 evaluations/s (measured in (1)), not by what a
production run uses (`beearm tune` defaults to 5000).  Populations are scaled down with
it (ABC SN = 5, GA pop 10, ACO_R k = 10, 5 ants) so every algorithm makes ≥ 59 steps.

Environment: BEEARM_TUNING_SEEDS (default 10), BEEARM_TUNING_EVALS (default 600),
BEEARM_TUNING_WORKERS (default all cores).  Outputs: this section of docs/benchmarks.md,
docs/fig13_convergence.png and the table in docs/abc.md between its bench markers.
"""

from __future__ import annotations

import multiprocessing
import os
import re
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import numpy as np  # noqa: E402

TITLE = "Tuning: evaluation rate, Fig. 13 convergence and time-to-target (FOPID)"

KIND = "fopid"
SEEDS = int(os.environ.get("BEEARM_TUNING_SEEDS", "10"))
EVALS = int(os.environ.get("BEEARM_TUNING_EVALS", "600"))
WORKERS = int(os.environ.get("BEEARM_TUNING_WORKERS", str(os.cpu_count() or 1)))
METHODS = ["ga", "acor", "abc", "mabc"]
LABEL = {"ga": "real-coded GA", "acor": "ACO_R", "abc": "classic ABC", "mabc": "modified ABC"}
COLOUR = {"ga": "tab:orange", "acor": "tab:green", "abc": "tab:blue", "mabc": "tab:red"}
PARAMS = {"ga": {"pop": 10}, "acor": {"k": 10, "ants": 5, "q": 0.1}, "abc": {"sn": 5}, "mabc": {"sn": 5}}
ROOT = Path(__file__).resolve().parents[2]
ABC_DOC = ROOT / "docs" / "abc.md"
PNG = ROOT / "docs" / "fig13_convergence.png"


# -- statistics (pure; tested in tests/tuning/test_tuning.py) ----------------------------------

def curve(values, budget: int) -> np.ndarray:
    """Best-so-far after evaluation 1..budget from the values in evaluation order.

    inf (an unstable plant) stays inf until a finite value arrives.  A run that used
    fewer than ``budget`` evaluations is an error: the budgets must be equal.
    """
    v = np.asarray(values, dtype=np.float64)
    if v.ndim != 1 or v.size < budget:
        raise ValueError(f"need {budget} evaluations, got {v.size}")
    return np.minimum.accumulate(v[:budget])


def band(curves: np.ndarray) -> dict[str, np.ndarray]:
    """Per evaluation over the seeds (rows): min, max, median, mean (inf-safe)."""
    c = np.asarray(curves, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        return {"min": c.min(axis=0), "max": c.max(axis=0), "median": np.median(c, axis=0), "mean": c.mean(axis=0)}


def target(finals: dict[str, np.ndarray]) -> tuple[str, float]:
    """The worst optimiser by median final fitness, and that median (the threshold)."""
    med = {m: float(np.median(f)) for m, f in finals.items()}
    worst = max(med, key=lambda m: med[m])
    return worst, med[worst]


def time_to_target(curves: np.ndarray, threshold: float) -> np.ndarray:
    """Evaluations (1-based) each run needed to reach ``threshold``; -1 if never."""
    c = np.asarray(curves, dtype=np.float64)
    hit = c <= threshold
    first = np.argmax(hit, axis=1) + 1
    return np.where(hit.any(axis=1), first, -1)


def plot(bands: dict[str, dict[str, np.ndarray]], path: Path, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.5, 4.6), dpi=120)
    for m, b in bands.items():
        e = np.arange(1, b["median"].size + 1)
        ok = np.isfinite(b["max"])
        ax.fill_between(e[ok], b["min"][ok], b["max"][ok], color=COLOUR.get(m), alpha=0.15, linewidth=0)
        ax.plot(e, b["median"], color=COLOUR.get(m), label=f"{LABEL.get(m, m)} (median; band min–max)")
        ax.plot(e, b["mean"], color=COLOUR.get(m), linestyle="--", linewidth=0.9)
    ax.set_yscale("log")
    ax.set_xlabel("fitness evaluations")
    ax.set_ylabel("best-so-far training MSE (rad²), eq. 13")
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, title="dashed: mean", title_fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


# -- measuring --------------------------------------------------------------------------

def _rate(n1: int = 10, n2: int = 24) -> tuple[float, float, float]:
    """(in-process wall evaluations/s, in-process evaluations per CPU-second, all-cores
    wall evaluations/s): random FOPID agents, criterion mse.  CPU time (thread_time) is
    what the machine's other jobs disturb least; wall is what a user gets."""
    from beearm.tuning import problem as tuning
    lo, hi = tuning.bounds(KIND)
    rng = np.random.default_rng(12345)
    X = lo + rng.random((n1 + 1, lo.size)) * (hi - lo)
    tuning.mse(KIND, X[0])  # plant model and library load outside the timing
    t, c = time.perf_counter(), time.thread_time()
    for x in X[1:]:
        tuning.mse(KIND, x)
    one, cpu = n1 / (time.perf_counter() - t), n1 / (time.thread_time() - c)
    with tuning.Evaluator(KIND, WORKERS) as ev:
        ev(lo + rng.random((2 * WORKERS, lo.size)) * (hi - lo))  # warm the workers
        X = lo + rng.random((n2, lo.size)) * (hi - lo)
        t = time.perf_counter()
        ev(X)
        allc = n2 / (time.perf_counter() - t)
    return one, cpu, allc


def _split_cpu(n: int = 6) -> tuple[float, float]:
    """CPU ms per evaluation: (building and parsing the candidate's table, the three C
    episodes), min over n random FOPID agents each."""
    from beearm import tables as T
    from beearm.native.ctrl import NativeCtrl
    from beearm.tuning import problem as tuning
    lo, hi = tuning.bounds(KIND)
    rng = np.random.default_rng(5)
    build, eps = [], []
    tuning.mse(KIND, lo)
    for _ in range(n):
        p = tuning.params(KIND, lo + rng.random(lo.size) * (hi - lo))
        c = time.thread_time()
        ctrl = NativeCtrl.from_image(T.encode(T.from_params(p)))
        build.append(time.thread_time() - c)
        c = time.thread_time()
        for case in tuning.training_set():
            tuning._episode_c(ctrl, case)
        eps.append(time.thread_time() - c)
    return 1e3 * min(build), 1e3 * min(eps)


def _optimiser_rates(budget: int = 200) -> list[tuple]:
    """Modified ABC runs (SN = 5, seed 1, all workers) with and without early termination,
    per criterion: (criterion, wall evaluations/s pruned, unpruned, identical result?)."""
    from beearm import optim
    from beearm.tuning import problem as tuning
    lo, hi = tuning.bounds(KIND)
    out = []
    for crit in ("mse", "engineer"):
        res, rate = {}, {}
        for prune in (True, False):
            with tuning.evaluator(KIND, WORKERS, criterion=crit) as ev:
                ev(np.stack([lo + 0.5 * (hi - lo)] * WORKERS))  # warm the workers
                t = time.perf_counter()
                res[prune] = optim.make("mabc", ev, lo, hi, budget=budget, seed=1, sn=5, prune=prune).run()
                rate[prune] = budget / (time.perf_counter() - t)
        same = (res[True].f == res[False].f and res[True].x.tobytes() == res[False].x.tobytes()
                and np.asarray(res[True].history).tobytes() == np.asarray(res[False].history).tobytes())
        out.append((crit, rate[True], rate[False], same))
    return out


def _default_tune() -> float:
    """Wall seconds of `beearm tune --kind fopid` at its defaults (all cores)."""
    import subprocess
    import sys
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        exe = Path(sys.executable).with_name("beearm")  # the console script next to this interpreter
        cmd = [str(exe)] if exe.exists() else [sys.executable, "-c", "import sys; from beearm.cli import main; sys.exit(main())"]
        subprocess.run(cmd + ["tune", "--kind", "fopid", "--out", str(Path(d) / "t.toml")], check=True,
                       capture_output=True)
        return time.perf_counter() - t


def _one_run(pool: ProcessPoolExecutor, method: str, seed: int):
    from beearm import optim
    from beearm.tuning import problem as tuning
    lo, hi = tuning.bounds(KIND)
    trace: list[float] = []

    def objective(X):
        futs = [pool.submit(tuning._rows, KIND, X[i:i + 1]) for i in range(len(X))]
        y = [f.result()[0] for f in futs]
        trace.extend(y)
        return np.array(y)

    opt = optim.make(method, objective, lo, hi, budget=EVALS, seed=seed, **PARAMS[method])
    res = opt.run()
    c = curve(trace, EVALS)
    # the optimiser's own memorised best must be the end of our curve
    assert res.evaluations == EVALS and c[-1] == res.f, (method, seed, c[-1], res.f)
    return method, seed, c, res.steps


def _abc_section(body: str) -> None:
    if not ABC_DOC.exists():
        return
    text = ABC_DOC.read_text()
    pat = re.compile(r"(<!-- bench:tuning-table -->\n).*?(<!-- /bench:tuning-table -->)", re.S)
    if pat.search(text):
        ABC_DOC.write_text(pat.sub(lambda m: m.group(1) + body + m.group(2), text))


def _g(v: float) -> str:
    return "∞" if not np.isfinite(v) else f"{v:.4g}"


def run() -> str:
    from beearm.cli.tune import DEFAULT_BUDGET as TUNE_DEFAULT_BUDGET
    from beearm.tuning import problem as tuning
    t_all = time.perf_counter()
    load0 = os.getloadavg()[0]
    one, cpu, allc = _rate()
    build_ms, ep_ms = _split_cpu()
    opt_rates = _optimiser_rates()
    tune_wall = _default_tune()
    ctx = multiprocessing.get_context("spawn")  # the runs are threads: no fork under threads
    t0 = time.perf_counter()
    curves: dict[str, list] = {m: [None] * SEEDS for m in METHODS}
    steps: dict[str, list] = {m: [0] * SEEDS for m in METHODS}
    with ProcessPoolExecutor(WORKERS, mp_context=ctx) as pool, ThreadPoolExecutor(len(METHODS) * SEEDS) as th:
        jobs = [th.submit(_one_run, pool, m, s) for m in METHODS for s in range(SEEDS)]
        for j in jobs:
            m, s, c, n = j.result()
            curves[m][s], steps[m][s] = c, n
    wall = time.perf_counter() - t0
    C = {m: np.stack(curves[m]) for m in METHODS}
    B = {m: band(C[m]) for m in METHODS}
    finals = {m: C[m][:, -1] for m in METHODS}
    worst, thr = target(finals)
    ttt = {m: time_to_target(C[m], thr) for m in METHODS}
    total = len(METHODS) * SEEDS * EVALS
    plot(B, PNG, f"Fig. 13 (beearm): FOPID tuning, {SEEDS} seeds × {EVALS} evaluations per run")

    head = (f"Run as `nice -n 5 make bench BENCH=tuning`. "
            f"Problem: `beearm.tuning.problem`, kind {KIND} ({tuning.bounds(KIND)[0].size} genes), fitness eq. 13 (MSE, rad²). "
            f"Budget: **{EVALS} evaluations per run, {SEEDS} seeds (0–{SEEDS - 1}) per optimiser, equal for all** "
            f"({total} evaluations, {wall:.0f} s wall on {WORKERS} workers). This is below a production run "
            f"(`beearm tune` defaults to {TUNE_DEFAULT_BUDGET}) because the whole bench must finish in ≤ 30 minutes "
            f"on this shared 2-core machine at the rate measured below. "
            f"Parameters scaled to the budget: ABC SN = 5 (limit = SN·D = 75: a scout only replaces a source "
            f"unimproved for 75 trials; the modified ABC's mutation fires every cycle), w(0) = 0.9 → 0.4; GA population 10; "
            f"ACO_R k = 10, 5 ants, q = 0.1, ξ = 0.85.\n\n")
    rows = ["| optimiser | steps | final median | final mean | final min | final max | "
            f"evals to ≤ {thr:.4g} (median) | seeds reaching it |",
            "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for m in METHODS:
        f = finals[m]
        hit = ttt[m][ttt[m] > 0]
        rows.append(f"| {LABEL[m]} | {int(np.median(steps[m]))} | {_g(np.median(f))} | {_g(f.mean())} | "
                    f"{_g(f.min())} | {_g(f.max())} | {int(np.median(hit)) if hit.size else '—'} | "
                    f"{hit.size}/{SEEDS} |")
    table = "\n".join(rows) + "\n"
    ttt_text = (f"\nTime-to-target threshold: {thr:.4g} rad², the median final MSE of the worst optimiser "
                f"({LABEL[worst]}); evaluations counted one by one (the running minimum in evaluation order).\n\n"
                f"Figure: `docs/fig13_convergence.png` (median solid, mean dashed, min–max band over the seeds).\n\n")
    rate = (f"| evaluation rate (FOPID, criterion mse unless named) | measured |\n| --- | ---: |\n"
            f"| one core, in-process, wall (10 random agents) | {one:.2f} evaluations/s |\n"
            f"| one core, in-process, per CPU-second (thread time) | {cpu:.2f} evaluations/s "
            f"(= {2 * cpu:.0f}/s on 2 idle cores) |\n"
            f"| CPU per evaluation: table built and parsed / three C episodes (min of 6 agents) | "
            f"{build_ms:.1f} ms / {ep_ms:.1f} ms ({ep_ms * 1e3 / sum(c.ticks for c in tuning.training_set()):.1f} µs per tick) |\n"
            f"| all cores (`tuning.Evaluator`, {WORKERS} workers, batch of 24), wall | {allc:.2f} evaluations/s |\n"
            + "".join(f"| modified ABC run (SN 5, 200 evaluations, {WORKERS} workers), {c}: early termination on / off "
                      f"| {a:.2f} / {b:.2f} evaluations/s (result {'bit-identical' if same else '**DIFFERENT**'}) |\n"
                      for c, a, b, same in opt_rates)
            + f"| Fig. 13 runs ({WORKERS} workers, {len(METHODS) * SEEDS} runs as threads) | {total / wall:.2f} "
            f"evaluations/s |\n"
            f"| default `beearm tune --kind fopid` ({TUNE_DEFAULT_BUDGET} evaluations, {WORKERS} workers), "
            f"run and timed | {tune_wall:.0f} s = {tune_wall / 60:.1f} min (target ≤ 10 min) |\n\n"
            f"The machine is shared with other jobs during the measurement (1-min load average "
            f"{load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end, on {os.cpu_count()} cores): wall rates "
            f"are what was left of it; the CPU-second rate is the one to compare across runs. One evaluation = "
            f"{sum(c.ticks for c in tuning.training_set()) / 1000:.3f} s of plant time at 1 kHz "
            f"({', '.join(f'{c.name} {c.ticks / 1000:g} s' for c in tuning.training_set())}).\n")
    body = head + table + ttt_text + rate
    _abc_section(body)
    return body + f"\nWhole bench {time.perf_counter() - t_all:.0f} s.\n"
