"""The comparison behind "ABC-fuzzy FOPID beats PID and fuzzy-PID", done with statistics.

The paper compares one tuning run per controller on one test trajectory.  Here every
(controller kind, optimiser, seed) cell is tuned on the **training** cases of
``beearm.tuning.problem`` (the only thing the optimiser ever sees), scored on a
**validation** set (used for one decision only: which run's table to commit) and
measured on a **test** set that is never used for selection.  The three sets share no
trajectory: other start poses, radii, speeds, step sizes, and plant changes.

Sets (SIL lockstep runs of the firmware, ``beearm.rig.hil.run``, through the firmware's
own IK stream and table download; metrics from ``beearm.rig.metrics``):

  validation  circle r = 30 mm, 3 s/turn from Q_VAL; square wave ±0.1 rad, 0.5 s holds;
              the validation circle with payload ×1.25 and the feedforward 20 % off
  test        the demo circle (r = 40 mm, 4 s, HOME_Q); circle r = 25 mm, 2 s from Q_TEST;
              circle r = 50 mm, 6 s from HOME_Q; the Fig. 10 square wave (±0.15 rad,
              0.75 s); the demo circle with payload ×0.5, ×1.5 and friction ×0.5, ×1.5;
              the demo circle with the feedforward 20 % off and payload ×1.5 / ×0.5

"The feedforward 20 % off" is ``beearm.tuning.problem.perturb_feedforward`` (the recipe
of ``make bench BENCH=robustness``) of the tuned table's own [feedforward], at seeds no
other set uses (FF_SEED_VAL, FF_SEED_TEST; the training set's are 100 and 102, the
bench's 0–3): issue #13's robustness target includes a wrong model, and without such a
case in the validation set the selection could not prefer the tables that tolerate one.

Score of one run on a set (dimensionless, lower is better; 1 = "on target" on average):
the mean over the set's cases of the case's normalised error — a circle: Cartesian RMS
/ 0.1 mm, a robustness case (plant changed or feedforward off): RMS / 0.3 mm, each plus
the duty chatter's excess over its target, max(0, max_j ΔU_j / 0.01 − 1) with ΔU_j the RMS
of joint j's tick-to-tick duty change over the run (the engineer criterion's spec; 0 for
a table that meets it, and for cells stored before it was measured); a square
wave: the mean of overshoot / 2 %, 2 % settling time / 0.3 s and final error / 0.5 mrad (each the worst joint) — the targets of issue #13; a joint that does not
settle within its hold counts as settling in SETTLING_CAP_S = 1 s (longer than any hold),
so "never settles" is a large but finite penalty that still orders tables.  A run that
faults scores ∞; ranks handle that without special cases.

Statistics (scipy.stats and statsmodels, nothing hand-rolled):
  * per (kind, optimiser): median test score and its 95 % bootstrap CI (BCa, 10 000
    resamples; percentile where BCa is degenerate);
  * controllers against each other: paired Wilcoxon signed-rank tests on the test score,
    the pairs being (optimiser, seed) blocks — the same search budget, algorithm and seed
    for both controllers — with the matched-pairs rank-biserial correlation as the
    effect size; optimisers against each other within a kind: Friedman's test blocked
    by seed, then paired Wilcoxon; every family of p-values Holm-corrected
    (``statsmodels.stats.multitest.multipletests``);
  * whether training fitness predicts test score: Spearman's ρ per kind.
The verdict names a winner only where the Holm-adjusted p < α (0.05); otherwise it says
"no significant difference", next to the paper's claim.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import asdict, dataclass, field
from itertools import combinations
from pathlib import Path
from typing import Callable

import numpy as np
from scipy import stats

from beearm import tables
from beearm.optim import minimize
from beearm.paths import DOCS
from beearm.rig import experiments as E
from beearm.rig import hil, metrics
from beearm.sim import model
from beearm.tuning import problem as tuning

ALPHA = 0.05
WORST = 1e12  # stands in for an infinite score inside the statistics: ranks last, sums stay finite
KINDS = tuning.KINDS
METHODS = ("mabc", "abc", "ga", "acor")
COMMITTED = DOCS / "compare.json"  # the study behind the committed tuned tables (docs/compare.md)
PRODUCTION = DOCS / "compare_production" / "compare.json"  # the production study, while it runs (--analyse-only)
PAPER_CLAIM = "ABC-fuzzy FOPID tracks better than fuzzy-PID, which tracks better than PID (paper, Figs. 11-13)"

# targets (issue #13) that normalise each metric
CIRCLE_RMS_MM = 0.1
ROBUST_RMS_MM = 0.3  # the target of a robustness case (plant changed or feedforward off)
OVERSHOOT_PCT, SETTLING_S, FINAL_ERR_RAD = 2.0, 0.3, 0.5e-3
DUTY_INCREMENT_RMS = tuning.ENG_DU_RMS  # duty chatter target, the engineer criterion's
SETTLING_CAP_S = 1.0  # a joint not settled within its hold counts as this (longer than any hold)

Q_VAL = (0.3, -0.5, 0.1, -1.0, 0.2, -0.2)  # rad: validation start pose
Q_TEST = (-0.3, -0.3, -0.1, -1.1, -0.2, 0.3)  # rad: a test start pose
FF_SEED_VAL = 200  # feedforward perturbation seeds (beearm.tuning.problem.perturb_feedforward)
FF_SEED_TEST = (300, 301)


@dataclass(frozen=True)
class Case:
    name: str
    make: Callable[[str, bytes], hil.RunSpec]  # (kind, table image) → run spec
    ff_seed: int | None = None  # run with the table's feedforward 20 % off (this seed), else as tuned
    robust: bool = False  # a robustness case: a circle judged against ROBUST_RMS_MM


def validation_set() -> tuple[Case, ...]:
    return (
        Case("circle-r30-p3-qval", lambda k, img: E.circle_spec(k, radius_mm=30.0, period_s=3.0, q0=Q_VAL,
                                                                 table_image=img, name=f"val-circle-{k}")),
        Case("square-a0.10-h0.5", lambda k, img: E.square_spec(k, amplitude=0.10, half_period_s=0.5,
                                                                table_image=img)),
        Case(f"circle-r30-p3-qval-payload1.25-ff{FF_SEED_VAL}",
             lambda k, img: E.circle_spec(k, radius_mm=30.0, period_s=3.0, q0=Q_VAL, payload_scale=1.25,
                                          table_image=img, name=f"val-circle-ff-{k}"), ff_seed=FF_SEED_VAL,
             robust=True),
    )


def test_set() -> tuple[Case, ...]:
    cases = [
        Case("demo-circle", lambda k, img: E.circle_spec(k, table_image=img, name=f"test-circle-{k}")),
        Case("circle-r25-p2-qtest", lambda k, img: E.circle_spec(k, radius_mm=25.0, period_s=2.0, q0=Q_TEST,
                                                                  table_image=img, name=f"test-c25-{k}")),
        Case("circle-r50-p6", lambda k, img: E.circle_spec(k, radius_mm=50.0, period_s=6.0, table_image=img,
                                                            name=f"test-c50-{k}")),
        Case("square-fig10", lambda k, img: E.square_spec(k, table_image=img)),
    ]
    for what, scale in E.ROBUSTNESS:
        kw = {"payload_scale": scale} if what == "payload" else {"friction_scale": scale}
        cases.append(Case(f"demo-circle-{what}{scale:g}",
                          lambda k, img, kw=kw, n=f"{what}{scale:g}": E.circle_spec(
                              k, table_image=img, name=f"test-circle-{n}-{k}", **kw), robust=True))
    for seed, payload in zip(FF_SEED_TEST, (1.5, 0.5)):
        cases.append(Case(f"demo-circle-payload{payload:g}-ff{seed}",
                          lambda k, img, s=seed, m=payload: E.circle_spec(
                              k, table_image=img, payload_scale=m, name=f"test-circle-ff{s}-{k}"), ff_seed=seed,
                          robust=True))
    return tuple(cases)


def case_score(m: dict, robust: bool = False) -> float:
    """Normalised error of one case's metrics (1 = on target: a circle's RMS / 0.1 mm, a
    robustness case's / 0.3 mm); ∞ for a faulted run."""
    if m.get("fault") or m.get("faults"):
        return math.inf
    if "cart_rms_mm" in m:
        chatter = max(0.0, max(m.get("duty_increment_rms", [0.0])) / DUTY_INCREMENT_RMS - 1.0)
        return m["cart_rms_mm"] / (ROBUST_RMS_MM if robust else CIRCLE_RMS_MM) + chatter
    return (m["overshoot_pct"] / OVERSHOOT_PCT + min(m["settling_s"], SETTLING_CAP_S) / SETTLING_S
            + m["final_err_rad"] / FINAL_ERR_RAD) / 3.0


def measure(kind: str, image: bytes, cases, workdir: Path, params: dict | None = None) -> dict[str, dict]:
    """Metrics of one table on every case of a set (SIL runs); ``params`` (the table's
    parameter dict) is needed for the cases that perturb its feedforward."""
    out = {}
    for c in cases:
        img = image
        if c.ff_seed is not None:
            if params is None:
                raise ValueError(f"case {c.name} perturbs the feedforward: measure() needs the parameters")
            img = tables.encode(tables.from_params(tuning.perturb_feedforward(params, c.ff_seed)))
        spec = c.make(kind, img)
        r = hil.run(spec, workdir=workdir / c.name)
        m = metrics.metrics(r.log, r.meta)
        m["table_ok"] = bool(r.meta.get("table_ok", True))
        if not m["table_ok"]:
            m["fault"] = True
        m["robust"] = c.robust
        m["score"] = case_score(m, c.robust)
        out[c.name] = m
    return out


def set_score(per_case: dict[str, dict]) -> float:
    """Mean case score, recomputed from the stored metrics (so a saved study is re-scored
    by the current definition)."""
    return float(np.mean([case_score(m, m.get("robust", name in _ROBUST_NAMES)) for name, m in per_case.items()]))


# robustness cases by name, for results stored before measure() recorded the flag
_ROBUST_NAMES = frozenset(c.name for c in (*validation_set(), *test_set()) if c.robust)


@dataclass
class Run:
    kind: str
    method: str
    seed: int
    budget: int
    criterion: str
    train_f: float
    params: dict
    wall_s: float
    gains: str = "group"
    structure: str = "paper"
    validation: dict = field(default_factory=dict)
    test: dict = field(default_factory=dict)
    history: list = field(default_factory=list)  # [[evaluations, best-so-far training value], ...]
    # the search space the cell was tuned in, [[gene, lo, hi], ...]: a study resumes only the
    # cells of its own box (a widened box is a different experiment); [] in older results
    box: list = field(default_factory=list)
    # fingerprint of what the numbers rest on besides the options (setup_fingerprint):
    # a changed plant or feedforward file makes a saved cell another experiment; "" in older results
    setup: str = ""

    @property
    def key(self) -> str:
        return f"{self.kind}-{self.method}-s{self.seed}"

    @property
    def val_score(self) -> float:
        return set_score(self.validation)

    @property
    def test_score(self) -> float:
        return set_score(self.test)


def tune_and_measure(kind: str, method: str, seed: int, budget: int, criterion: str, workers: int | None,
                     workdir: Path, val_cases=None, test_cases=None, optim_params: dict | None = None,
                     gains: str = "group", structure: str = "paper", scheduler: str | None = None) -> Run:
    """One cell: tune on the training cases, then measure on validation and test (the
    module's sets unless given)."""
    t0 = time.monotonic()
    lo, hi = tuning.bounds(kind, gains, structure)
    with tuning.evaluator(kind, workers, scheduler, criterion=criterion, gains=gains, structure=structure) as ev:
        res = minimize(ev, lo, hi, method=method, budget=budget, seed=seed, **(optim_params or {}).get(method, {}))
    p = tuning.params(kind, res.x, gains, structure)
    image = tables.encode(tables.from_params(p))
    run = Run(kind, method, seed, budget, criterion, float(res.f), p, 0.0, gains, structure,
              history=thin_history(res.history), box=search_box(kind, gains, structure),
              setup=setup_fingerprint(structure, criterion))
    run.validation = measure(kind, image, val_cases or validation_set(), workdir / run.key / "val", p)
    run.test = measure(kind, image, test_cases or test_set(), workdir / run.key / "test", p)
    run.wall_s = time.monotonic() - t0
    return run


def search_box(kind: str, gains: str = "group", structure: str = "paper") -> list[list]:
    """The tuner's genes with their bounds, as a cell records them."""
    return [[g.name, float(g.lo), float(g.hi)] for g in tuning.space(kind, gains, structure)]


def setup_fingerprint(structure: str = "paper", criterion: str = "mse") -> str:
    """SHA-256 (16 hex digits) of what a cell's numbers rest on besides its options: the
    nominal plant's MJCF, for structure "feedforward" the feedforward file every candidate
    carries, and — behaviourally — the training value ``criterion`` gives the firmware's
    default PID table (repr, exact), which moves with the plant, the firmware core, the
    criterion's definition and the training set, whatever in the code changed them — and
    the criterion's constants (``tuning.criterion_constants``): a hinged term the reference
    table meets (its duty chatter) reads 0 whatever its target, so the score alone would
    not see that target move."""
    h = hashlib.sha256(model.build_xml().encode())
    if structure == "feedforward":
        h.update(tuning.FEEDFORWARD_FILE.read_bytes())
    h.update(repr(tuning.score_params(tables.load_params(tables.DEFAULT_FILES["pid"]), criterion)).encode())
    h.update(repr(tuning.criterion_constants(criterion)).encode())
    return h.hexdigest()[:16]


HISTORY_POINTS = 200  # rows of a run's stored convergence history (the first and last always kept)


def thin_history(history, points: int = HISTORY_POINTS) -> list[list[float]]:
    """The optimiser's (evaluations, best-so-far) rows, at most ``points`` of them: the
    best-so-far is a step function of the evaluations, so keeping rows (never averaging
    them) keeps every stored value one the run really had."""
    h = np.asarray(history, float).reshape(-1, 2)
    if len(h) > points:
        h = h[np.unique(np.linspace(0, len(h) - 1, points).round().astype(int))]
    return [[float(e), float(f)] for e, f in h]


def best_so_far(history, grid) -> np.ndarray:
    """The run's best-so-far training value after each number of evaluations in ``grid``
    (∞ before its first recorded row)."""
    h = np.asarray(history, float).reshape(-1, 2)
    if len(h) == 0:
        return np.full(len(grid), math.nan)
    i = np.searchsorted(h[:, 0], np.asarray(grid, float), side="right") - 1
    return np.where(i >= 0, h[np.maximum(i, 0), 1], math.inf)


def _jsonable(o):
    if isinstance(o, float) and not math.isfinite(o):
        return str(o)
    if isinstance(o, dict):
        return {k: _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, np.generic):
        return _jsonable(o.item())
    return o


def _unjson(o):
    if o in ("inf", "-inf", "nan"):
        return float(o)
    if isinstance(o, dict):
        return {k: _unjson(v) for k, v in o.items()}
    if isinstance(o, list):
        return [_unjson(v) for v in o]
    return o


def save_run(run: Run, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(_jsonable(asdict(run)), indent=1))
    tmp.replace(path)  # a killed study never leaves a torn result behind


def load_run(path: Path) -> Run:
    return Run(**_unjson(json.loads(path.read_text())))


def study(out: Path, kinds=KINDS, methods=METHODS, seeds=range(10), budget: int = 5000, criterion: str = "mse",
          workers: int | None = None, log=print, val_cases=None, test_cases=None,
          optim_params: dict | None = None, gains: str = "group", structure: str = "paper",
          scheduler: str | None = None) -> list[Run]:
    """Every (kind, method, seed) cell, resumable: a cell whose result file exists is read,
    not re-run (the production study takes hours).  ``optim_params``: method → its
    parameters (e.g. smaller populations for a small budget); default the optimisers'."""
    out = Path(out)
    runs = []
    setup = setup_fingerprint(structure, criterion)
    for seed in seeds:  # seed outermost: a study stopped early still has complete (kind, optimiser) blocks
        for kind in kinds:
            for method in methods:
                path = out / "runs" / f"{kind}-{method}-s{seed}.json"
                if path.exists():
                    r = load_run(path)
                    same = (r.budget, r.criterion, r.gains, r.structure) == (budget, criterion, gains, structure)
                    if same and r.box == search_box(kind, gains, structure) and r.setup == setup:
                        runs.append(r)
                        continue
                r = tune_and_measure(kind, method, int(seed), budget, criterion, workers, out / "work",
                                     val_cases, test_cases, optim_params, gains, structure, scheduler)
                save_run(r, path)
                log(f"{r.key}: train {r.train_f:.4g}, validation {r.val_score:.3g}, test {r.test_score:.3g} "
                    f"({r.wall_s:.0f} s)")
                runs.append(r)
    order = {(k, m): i for i, (k, m) in enumerate((k, m) for k in kinds for m in methods)}
    return sorted(runs, key=lambda r: (order[(r.kind, r.method)], r.seed))


# ------------------------------------------------------------------------ statistics

def median_ci(x, *, confidence: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """(median, CI low, CI high): scipy's bootstrap (BCa; percentile if BCa degenerates)."""
    x = np.asarray(x, float)
    med = float(np.median(x))
    if len(x) < 2 or np.all(x == x[0]):
        return med, med, med
    finite = np.minimum(x, WORST)  # ∞ ranks last, medians stay defined
    for method in ("BCa", "percentile"):
        r = stats.bootstrap((finite,), np.median, confidence_level=confidence, n_resamples=10_000,
                            method=method, random_state=np.random.default_rng(seed))
        lo, hi = float(r.confidence_interval.low), float(r.confidence_interval.high)
        if math.isfinite(lo) and math.isfinite(hi):
            return med, (math.inf if lo >= WORST else lo), (math.inf if hi >= WORST else hi)
    return med, math.nan, math.nan


def paired_test(a, b) -> dict:
    """Wilcoxon signed-rank on paired samples a, b (lower is better) and the matched-pairs
    rank-biserial correlation r = (W⁺ − W⁻)/(W⁺ + W⁻) of d = b − a (r > 0: a better)."""
    a, b = np.minimum(np.asarray(a, float), WORST), np.minimum(np.asarray(b, float), WORST)
    d = b - a
    nz = d[d != 0]
    if len(nz) == 0:
        return {"n": len(d), "p": 1.0, "r_rb": 0.0, "statistic": math.nan}
    res = stats.wilcoxon(a, b, zero_method="wilcox", alternative="two-sided")
    ranks = stats.rankdata(np.abs(nz))
    w_plus, w_minus = float(ranks[nz > 0].sum()), float(ranks[nz < 0].sum())
    return {"n": int(len(nz)), "p": float(res.pvalue), "statistic": float(res.statistic),
            "r_rb": (w_plus - w_minus) / (w_plus + w_minus)}


def holm(pvalues: list[float]) -> list[float]:
    from statsmodels.stats.multitest import multipletests  # heavy: statsmodels pulls pandas

    if not pvalues:
        return []
    return [float(p) for p in multipletests(pvalues, alpha=ALPHA, method="holm")[1]]


def analyse(runs: list[Run]) -> dict:
    """Medians with CIs, controller and optimiser tests, Holm-corrected, and the verdict."""
    by = {(r.kind, r.method, r.seed): r for r in runs}
    kinds = sorted({r.kind for r in runs}, key=KINDS.index)
    methods = sorted({r.method for r in runs}, key=lambda m: METHODS.index(m) if m in METHODS else 99)
    cells = {}
    for k in kinds:
        allk = [r.test_score for r in runs if r.kind == k]
        cells[k] = {"all": dict(zip(("median", "ci_low", "ci_high"), median_ci(allk)), n=len(allk))}
        for m in methods:
            x = [r.test_score for r in runs if (r.kind, r.method) == (k, m)]
            if x:
                cells[k][m] = dict(zip(("median", "ci_low", "ci_high"), median_ci(x)), n=len(x))
    # controllers, paired by (method, seed) blocks present for both
    ctrl = []
    for a, b in combinations(kinds, 2):
        blocks = sorted({(m, s) for (k, m, s) in by if k == a} & {(m, s) for (k, m, s) in by if k == b})
        if len(blocks) < 2:
            continue
        xa = [by[(a, m, s)].test_score for m, s in blocks]
        xb = [by[(b, m, s)].test_score for m, s in blocks]
        ctrl.append({"a": a, "b": b, **paired_test(xa, xb),
                     "median_a": float(np.median(xa)), "median_b": float(np.median(xb))})
    for row, p in zip(ctrl, holm([c["p"] for c in ctrl])):
        row["p_holm"] = p
    # optimisers within each kind, blocked by seed: on the test score, and (Fig. 13 redone)
    # on the training value each run reached with the same budget
    optim = {k: _optimiser_tests(by, k, methods, lambda r: r.test_score) for k in kinds}
    convergence = {}
    for k in kinds:
        entry = _optimiser_tests(by, k, methods, lambda r: r.train_f)
        for m in methods:
            x = [r.train_f for r in runs if (r.kind, r.method) == (k, m)]
            if x:
                entry[m] = dict(zip(("median", "ci_low", "ci_high"), median_ci(x)), n=len(x))
        convergence[k] = entry
    # does the training fitness predict the test score?
    predict = {}
    for k in kinds:
        tr = [r.train_f for r in runs if r.kind == k]
        te = [min(r.test_score, WORST) for r in runs if r.kind == k]
        if len(tr) >= 3 and len(set(tr)) > 1 and len(set(te)) > 1:
            rho = stats.spearmanr(tr, te)
            predict[k] = {"spearman_rho": float(rho.statistic), "p": float(rho.pvalue), "n": len(tr)}
    selected = {}
    for k in kinds:
        best = min((r for r in runs if r.kind == k), key=lambda r: (r.val_score, r.seed))
        selected[k] = {"run": best.key, "val_score": best.val_score, "test_score": best.test_score}
    return {"cells": cells, "controllers": ctrl, "optimisers": optim, "convergence": convergence,
            "train_predicts_test": predict,
            "selected": selected, "verdict": verdict(ctrl), "alpha": ALPHA, "paper_claim": PAPER_CLAIM,
            "n_runs": len(runs), "budget": sorted({r.budget for r in runs}),
            "criterion": sorted({r.criterion for r in runs}), "structure": sorted({r.structure for r in runs}),
            "gains": sorted({r.gains for r in runs}), "setup": sorted({r.setup for r in runs})}


def _optimiser_tests(by: dict, kind: str, methods: list[str], value: Callable[[Run], float]) -> dict:
    """Optimisers within one kind on ``value`` (lower is better), blocked by seed:
    Friedman's test (≥ 3 optimisers), then paired Wilcoxon tests, Holm-corrected."""
    seeds = sorted(set.intersection(*[{s for (kk, m, s) in by if kk == kind and m == mm} for mm in methods]))
    entry = {"seeds": len(seeds)}
    if len(methods) >= 3 and len(seeds) >= 2:
        data = [[min(value(by[(kind, m, s)]), WORST) for s in seeds] for m in methods]
        entry["friedman_p"] = float(stats.friedmanchisquare(*data).pvalue)
    pairs = []
    for m1, m2 in combinations(methods, 2):
        if len(seeds) >= 2:
            pairs.append({"a": m1, "b": m2, **paired_test([value(by[(kind, m1, s)]) for s in seeds],
                                                            [value(by[(kind, m2, s)]) for s in seeds])})
    for row, p in zip(pairs, holm([q["p"] for q in pairs])):
        row["p_holm"] = p
    entry["pairs"] = pairs
    return entry


def verdict(ctrl: list[dict]) -> list[str]:
    lines = []
    for c in ctrl:
        p = c["p_holm"]
        stat = (f"median test score {c['median_a']:.3g} vs {c['median_b']:.3g}, n = {c['n']} paired blocks, "
                f"Holm-adjusted p = {p:.3g}, rank-biserial r = {c['r_rb']:+.2f}")
        if p < ALPHA:
            better, worse = (c["a"], c["b"]) if c["r_rb"] > 0 else (c["b"], c["a"])
            lines.append(f"{better} is better than {worse} ({stat}).")
        else:
            lines.append(f"{c['a']} vs {c['b']}: no significant difference at α = {ALPHA} ({stat}).")
    if not ctrl:
        lines.append("No verdict: no two controller kinds have a paired (optimiser, seed) block yet.")
    return lines


def progress(runs: list[Run], plan: tuple | None) -> str | None:
    """The line an unfinished study's report opens with (None when it is complete or no
    ``plan`` = (kinds, methods, seeds) is given): cells done of those planned, and the seeds
    whose every planned (kind, optimiser) cell is done."""
    if plan is None:
        return None
    kinds, methods, seeds = plan
    cells = {(k, m) for k in kinds for m in methods}
    planned = len(cells) * len(seeds)
    done = {(r.kind, r.method, r.seed) for r in runs if (r.kind, r.method) in cells and r.seed in seeds}
    if len(done) >= planned:
        return None
    full = [s for s in seeds if all((k, m, s) in done for k, m in cells)]
    blocks = f"{len(full)} ({'seed' if len(full) == 1 else 'seeds'} {', '.join(map(str, full))})" if full else "none"
    return (f"**Study in progress: {len(done)} of {planned} cells done**; complete seed blocks (every "
            f"(kind, optimiser) cell of the seed done): {blocks}.  Every figure below is on the cells done so far "
            "and will change as the study resumes.")


def _fmt(x: float) -> str:
    return "∞" if x == math.inf else ("n/a" if not math.isfinite(x) else f"{x:.3g}")


def report(runs: list[Run], result: dict, out: Path, command: str, plan: tuple | None = None) -> Path:
    """compare.md (tables, tests, verdict next to the paper's claim) and box plots;
    ``plan`` = (kinds, methods, seeds) of the study, so an unfinished one says how far it is."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    note = progress(runs, plan)
    L = ["# Controller comparison", "", f"Command: `{command}`", "", *([note, ""] if note else []),
         f"{result['n_runs']} tuning runs (budget {', '.join(map(str, result['budget']))} evaluations, "
         f"criterion {', '.join(result['criterion'])}, structure {', '.join(result.get('structure', ['paper']))}, "
         f"gains {', '.join(result.get('gains', ['group']))}); scores are dimensionless, 1 = on the issue #13 targets "
         "on average over the set (docs of beearm.rig.compare); lower is better.", "",
         "## Test score: medians with 95 % bootstrap CIs", "",
         "| kind | all optimisers | " + " | ".join(m for m in METHODS if any(m in c for c in result["cells"].values()))
         + " |", "|---|---|" + "---|" * sum(any(m in c for c in result["cells"].values()) for m in METHODS)]
    for k, c in result["cells"].items():
        cols = [f"{_fmt(v['median'])} [{_fmt(v['ci_low'])}, {_fmt(v['ci_high'])}] (n={v['n']})"
                for m, v in c.items() if m != "all"]
        a = c["all"]
        L.append(f"| {k} | {_fmt(a['median'])} [{_fmt(a['ci_low'])}, {_fmt(a['ci_high'])}] (n={a['n']}) | "
                 + " | ".join(cols) + " |")
    L += ["", "## Controllers (paired Wilcoxon over (optimiser, seed) blocks, Holm-corrected)", "",
          "| a | b | n | median a | median b | p | p (Holm) | rank-biserial r |", "|---|---|---|---|---|---|---|---|"]
    for c in result["controllers"]:
        L.append(f"| {c['a']} | {c['b']} | {c['n']} | {_fmt(c['median_a'])} | {_fmt(c['median_b'])} | "
                 f"{c['p']:.3g} | {c['p_holm']:.3g} | {c['r_rb']:+.2f} |")
    L += ["", "## Verdict", "", f"Paper: {PAPER_CLAIM}.", ""] + [f"- {v}" for v in result["verdict"]]
    L += ["", "## Optimisers within a kind (Friedman blocked by seed; paired Wilcoxon, Holm)", ""]
    for k, o in result["optimisers"].items():
        fr = o.get("friedman_p")
        L.append(f"- {k}: {o['seeds']} common seeds" + (f", Friedman p = {fr:.3g}" if fr is not None else "")
                 + "".join(f"; {q['a']} vs {q['b']} p(Holm) = {q['p_holm']:.3g}, r = {q['r_rb']:+.2f}"
                           for q in o["pairs"]))
    conv = result.get("convergence", {})
    if conv:
        L += ["", "## Fig. 13 redone: the optimisers on the training criterion", "",
              "The value each run reached on the training cases (criterion "
              f"{', '.join(result['criterion'])}) with the same budget: median [95 % bootstrap CI] per optimiser; "
              "Friedman blocked by seed, then paired Wilcoxon tests, Holm-corrected.  Curves: best-so-far "
              "training value, median over the seeds with the interquartile band.", ""]
        for k, o in conv.items():
            cols = [f"{m} {_fmt(o[m]['median'])} [{_fmt(o[m]['ci_low'])}, {_fmt(o[m]['ci_high'])}] (n={o[m]['n']})"
                    for m in METHODS if m in o]
            fr = o.get("friedman_p")
            L.append(f"- {k}: " + "; ".join(cols) + (f"; Friedman p = {fr:.3g}" if fr is not None else "")
                     + "".join(f"; {q['a']} vs {q['b']} p(Holm) = {q['p_holm']:.3g}, r = {q['r_rb']:+.2f}"
                               for q in o["pairs"]))
        if any(r.history for r in runs):
            L += ["", "![convergence](compare_convergence.png)"]
    L += ["", "## Does training fitness predict the test score?", ""]
    for k, v in result["train_predicts_test"].items():
        L.append(f"- {k}: Spearman ρ = {v['spearman_rho']:+.2f} (p = {v['p']:.3g}, n = {v['n']})")
    L += ["", "## Selected on the validation set", ""]
    for k, v in result["selected"].items():
        L.append(f"- {k}: {v['run']} (validation {_fmt(v['val_score'])}, test {_fmt(v['test_score'])})")
    L += ["", "![test scores](compare_box.png)", ""]
    (out / "compare.md").write_text("\n".join(L) + "\n")
    stored = {**result, "progress": note.replace("**", "")} if note else result
    (out / "compare.json").write_text(json.dumps(_jsonable(stored), indent=1))
    _box(runs, out / "compare_box.png")
    if any(r.history for r in runs):
        _convergence(runs, out / "compare_convergence.png")
    return out / "compare.md"


def _box(runs: list[Run], path: Path) -> None:
    import matplotlib  # heavy optional

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds = [k for k in KINDS if any(r.kind == k for r in runs)]
    methods = [m for m in METHODS if any(r.method == m for r in runs)]
    fig, ax = plt.subplots(figsize=(1.6 + 1.2 * len(kinds) * len(methods), 4.0))
    data, labels = [], []
    for k in kinds:
        for m in methods:
            x = [r.test_score for r in runs if (r.kind, r.method) == (k, m) and math.isfinite(r.test_score)]
            data.append(x or [math.nan])
            labels.append(f"{k}\n{m}")
    ax.boxplot(data, showmeans=False)
    ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=7)
    ax.set_yscale("log")
    ax.axhline(1.0, color="grey", lw=0.8, ls="--")
    ax.set_ylabel("test score (1 = on target)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _convergence(runs: list[Run], path: Path) -> None:
    """Fig. 13 the study's way: per kind, each optimiser's best-so-far training value over
    the evaluations, median over the seeds and the interquartile band."""
    import matplotlib  # heavy optional

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds = [k for k in KINDS if any(r.kind == k and r.history for r in runs)]
    methods = [m for m in METHODS if any(r.method == m for r in runs)]
    fig, axes = plt.subplots(1, len(kinds), figsize=(4.2 * len(kinds), 3.6), squeeze=False)
    for ax, k in zip(axes[0], kinds):
        for m in methods:
            hs = [r for r in runs if (r.kind, r.method) == (k, m) and r.history]
            if not hs:
                continue
            grid = np.unique(np.linspace(1, max(r.budget for r in hs), 300).round())
            c = np.array([best_so_far(r.history, grid) for r in hs])
            with np.errstate(invalid="ignore"):
                med = np.median(c, axis=0)
                q1, q3 = np.percentile(c, 25, axis=0), np.percentile(c, 75, axis=0)
            ok = np.isfinite(q3)
            ax.fill_between(grid[ok], q1[ok], q3[ok], alpha=0.2, linewidth=0)
            ax.plot(grid, med, label=f"{m} (n={len(hs)})")
        ax.set_yscale("log")
        ax.set_title(k, fontsize=9)
        ax.set_xlabel("evaluations")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("best-so-far training value")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_selected(runs: list[Run], result: dict, out: Path) -> list[Path]:
    """The validation-selected parameter file of each kind (what `make demo` would run)."""
    paths = []
    for k, sel in result["selected"].items():
        r = next(r for r in runs if r.key == sel["run"])
        header = (f"selected by `beearm compare` on the validation set: {r.key}, budget {r.budget}, criterion "
                  f"{r.criterion}, gains {r.gains}, structure {r.structure}; validation score "
                  f"{sel['val_score']:.4g}, test score {sel['test_score']:.4g}")
        p = Path(out) / f"selected_{k}.toml"
        p.write_text(tuning.to_toml(r.params, header=header))
        paths.append(p)
    return paths


def committed_summary(path: Path = COMMITTED) -> str:
    """The committed study's test-score medians with their CIs and its verdict, in a few
    lines (``beearm demo`` prints them next to its own metrics)."""
    path = Path(path)
    if not path.exists():
        return f"(no committed comparison: {path} is missing; `beearm compare` makes it)"
    r = _unjson(json.loads(path.read_text()))
    lines = [f"Comparison ({path.parent.name}/{path.name}, {r['n_runs']} tuning runs, budget {', '.join(map(str, r['budget']))}, "
             f"criterion {', '.join(r['criterion'])}, structure {', '.join(r.get('structure', ['paper']))}): "
             "test score median [95 % CI], 1 = on target, lower is better"]
    if r.get("progress"):
        lines.append(f"  {r['progress']}")
    for k, c in r["cells"].items():
        a = c["all"]
        lines.append(f"  {k}: {_fmt(a['median'])} [{_fmt(a['ci_low'])}, {_fmt(a['ci_high'])}] (n = {a['n']})")
    lines.append(f"  paper: {r['paper_claim']}")
    lines += [f"  {v}" for v in r["verdict"]]
    stale = stale_setup(r)
    if stale:
        lines.append(f"  note: {stale}")
    return "\n".join(lines)


def stale_setup(result: dict) -> str | None:
    """Why a stored study's figures are not of the current plant and feedforward file
    (None when every cell's fingerprint is the current one)."""
    setups = set(result.get("setup") or [""])
    current = {setup_fingerprint(s, c) for s in result.get("structure", ["paper"])
               for c in result.get("criterion", ["mse"])}
    if setups <= current:
        return None
    if "" in setups:
        return ("this study's cells predate the plant fingerprint: they ran on an earlier plant or "
                "feedforward file than the current one (docs/abc.md)")
    return "this study's cells ran on another plant or feedforward file than the current one (docs/abc.md)"

