"""One interface for every optimiser: bounded, budgeted, seeded, batch-evaluated, resumable.

Problem: minimise f(x) over the box lo <= x <= hi (x in R^D, lo < hi elementwise, all
finite).  The objective is a *batch evaluator*: it receives a whole population as an
(n, D) float64 array and returns (n,) objective values.  A NaN or +inf value is taken
as "infeasible / worst" (it never becomes the best); a wrong shape or -inf is an error.

Budget: the number of objective evaluations (rows evaluated) per run.  A step that would
exceed it is truncated: only the first rows that still fit are passed to the objective,
the rest are scored +inf (never accepted), so a run uses at most ``budget`` evaluations
and stops once it has used them all.

Reproducibility: every random number comes from one ``numpy.random.Generator``
(PCG64) seeded from ``seed``; there is no global state.  Same seed, same bounds, same
parameters and a deterministic objective give a bit-identical result.

Checkpoints: the complete state (population, counters, memorised best, history and the
generator's bit state) is a flat dict of numpy arrays and a JSON header, written with
``numpy.savez`` (no pickle).  Resuming from a checkpoint continues the *identical*
trajectory of the uninterrupted run (tested).

The algorithms live in ``beearm.optim.abc`` (modified ABC of the paper, Karaboga's classic
ABC), ``beearm.optim.ga`` (real-coded GA) and ``beearm.optim.acor`` (ACO_R);
``beearm.optim.minimize`` picks one by name.
See docs/abc.md for the algorithms, their parameters and the literature check.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

Objective = Callable[[np.ndarray], np.ndarray]

STATE_VERSION = 1


@dataclass
class Result:
    """Outcome of a run: best point and value, evaluations used, convergence history.

    ``history`` is an (m, 2) array of (evaluations so far, best-so-far objective), one row
    per algorithm step (cycle / generation / iteration) plus the initial population.
    """

    x: np.ndarray
    f: float
    evaluations: int
    steps: int
    history: np.ndarray
    method: str
    params: dict = field(default_factory=dict)


@dataclass
class Progress:
    """What a progress callback sees after every step (read-only)."""

    method: str
    step: int
    evaluations: int
    budget: int
    best_f: float
    best_x: np.ndarray


def as_bounds(lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """Validate and return the box as two float64 arrays of equal shape (D,)."""
    lo = np.atleast_1d(np.asarray(lo, dtype=np.float64)).copy()
    hi = np.atleast_1d(np.asarray(hi, dtype=np.float64)).copy()
    if lo.ndim != 1 or lo.shape != hi.shape or lo.size == 0:
        raise ValueError(f"bounds must be two 1-D arrays of the same length, got {lo.shape} and {hi.shape}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ValueError("bounds must be finite")
    if not np.all(lo < hi):
        bad = np.flatnonzero(~(lo < hi))
        raise ValueError(f"bounds need lo < hi in every dimension; not so in {bad.tolist()}")
    return lo, hi


class Optimizer:
    """Base class.  Subclasses implement ``_init`` and ``_step`` and list their state.

    ``runs`` independent runs advance in lockstep (one objective call per phase for all
    of them): the literature benchmark needs hundreds of runs and the per-call Python
    overhead, not the arithmetic, dominates at SN = 25.  ``runs = 1`` is the normal case;
    every state array has a leading run axis.  All runs draw from the one generator, so a
    run of an ensemble is not the run of the same seed alone (each is reproducible).

    ``_init`` draws and evaluates the first population; ``_step`` performs one cycle
    (ABC) / generation (GA) / iteration (ACO_R).  Both evaluate only through
    ``self._evaluate`` so the budget, the memorised best and the counters stay exact.
    """

    name = "base"
    #: names of the numpy-array attributes that make up the algorithm state
    array_state: tuple[str, ...] = ()
    defaults: dict[str, Any] = {}

    def __init__(self, objective: Objective, lo, hi, budget: int, seed: int, runs: int = 1, **params: Any):
        self.lo, self.hi = as_bounds(lo, hi)
        self.dim = self.lo.size
        if int(budget) != budget or budget < 1:
            raise ValueError(f"budget must be a positive integer, got {budget!r}")
        self.budget = int(budget)
        if int(seed) != seed or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        if int(runs) != runs or runs < 1:
            raise ValueError(f"runs must be a positive integer, got {runs!r}")
        self.seed = int(seed)
        self.R = int(runs)
        self.objective = objective
        self.params = self._check_params(dict(params))
        self.rng = np.random.Generator(np.random.PCG64(self.seed))
        self.evaluations = np.zeros(self.R, dtype=np.int64)
        self.step_count = 0
        self.best_x = np.full((self.R, self.dim), np.nan)
        self.best_f = np.full(self.R, np.inf)
        self._hist_e: list[np.ndarray] = []
        self._hist_f: list[np.ndarray] = []
        self.initialised = False
        self._run_ids = np.arange(self.R)

    # -- to override -----------------------------------------------------------------
    def _check_params(self, params: dict) -> dict:
        unknown = set(params) - set(self.defaults)
        if unknown:
            raise ValueError(f"{self.name}: unknown parameter(s) {sorted(unknown)}; known: {sorted(self.defaults)}")
        out = dict(self.defaults)
        out.update(params)
        return out

    def _init(self) -> None:
        raise NotImplementedError

    def _step(self) -> None:
        raise NotImplementedError

    # -- evaluation ------------------------------------------------------------------
    def _evaluate(self, X: np.ndarray, run: np.ndarray | None = None, bound: np.ndarray | None = None) -> np.ndarray:
        """Evaluate the rows of X (n, D); ``run`` (n,) names each row's run, rows grouped
        by run in ascending order (None: n = R c rows, c per run, run-major).

        Rows beyond their run's budget are not evaluated and score +inf.

        ``bound`` (n,) or None — early termination: row i's value matters to the method only
        if it is below bound[i] (an ABC move is kept only if strictly better than its
        source, bound = the source's value).  An objective with ``bounded = True`` gets
        them (``objective(X, bound=b)``) and may stop a row as soon as it knows the value
        is ≥ bound[i], returning any value ≥ bound[i] (the tuning fitness returns its
        partial sum, a lower bound of the full value).  Every bound is ≥ the run's best
        value (a source's value was evaluated in full), so such a row changes neither the
        selection, nor the memorised best, nor the counters: the run is the same to the
        bit, only the returned values of rejected rows differ.  Scouts, initial
        populations, GA and ACO_R pass no bound (they use every value).
        """
        X = np.ascontiguousarray(X, dtype=np.float64)
        n = X.shape[0]
        if run is None:
            run = np.repeat(self._run_ids, n // self.R)
        left = self.budget - self.evaluations
        if n and np.all(left[run] >= np.bincount(run, minlength=self.R)[run]):
            ok = None  # the common case: everything fits
            Xe, re = X, run
        else:
            first = np.searchsorted(run, run)  # rows grouped by run: start of each row's group
            ok = (np.arange(n) - first) < left[run]
            Xe, re = X[ok], run[ok]
        m = Xe.shape[0]
        f = np.full(n, np.inf)
        if m == 0:
            return f
        if bound is not None and getattr(self.objective, "bounded", False):
            be = np.asarray(bound, dtype=np.float64) if ok is None else np.asarray(bound, dtype=np.float64)[ok]
            y = np.asarray(self.objective(Xe, bound=be), dtype=np.float64)
        else:
            y = np.asarray(self.objective(Xe), dtype=np.float64)
        if y.shape != (m,):
            raise ValueError(f"objective must return shape ({m},) for a ({m}, {self.dim}) batch, got {y.shape}")
        if not np.all(np.isfinite(y)):
            if np.any(y == -np.inf):
                raise ValueError("objective returned -inf")
            y = np.where(np.isnan(y), np.inf, y)
        self.evaluations += np.bincount(re, minlength=self.R)
        # per run, the best row of this batch (lexsort: by run, then by value)
        order = np.lexsort((y, re))
        rs = re[order]
        head = np.empty(m, dtype=bool)
        head[0] = True
        np.not_equal(rs[1:], rs[:-1], out=head[1:])
        rows = order[head]
        rr = re[rows]
        better = y[rows] < self.best_f[rr]
        self.best_f[rr[better]] = y[rows[better]]
        self.best_x[rr[better]] = Xe[rows[better]]
        if ok is None:
            return y
        f[ok] = y
        return f

    def _clip(self, X: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(X, self.lo), self.hi)

    def _uniform(self, *shape: int) -> np.ndarray:
        """Eq. 3: x_j = lo_j + rand[0,1] (hi_j - lo_j), an array of shape (*shape, D)."""
        return self.lo + self.rng.random((*shape, self.dim)) * (self.hi - self.lo)

    # -- driving ---------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return bool(np.all(self.evaluations >= self.budget))

    def step(self) -> None:
        """One algorithm step (the first call draws the initial population)."""
        if not self.initialised:
            self._init()
            self.initialised = True
        else:
            self._step()
            self.step_count += 1
        self._hist_e.append(self.evaluations.copy())
        self._hist_f.append(self.best_f.copy())

    def run(
        self,
        callback: Callable[[Progress], Any] | None = None,
        checkpoint: str | Path | None = None,
        checkpoint_every: int = 0,
        max_steps: int | None = None,
    ) -> Result:
        """Step until the budget is used (or ``max_steps`` more steps were made).

        ``callback(progress)`` is called after every step; returning True stops the run
        early (the state stays resumable).  With ``checkpoint`` and
        ``checkpoint_every > 0`` the state is saved every that many steps and at the end.
        Returns the result of run 0 (see ``results`` for an ensemble).
        """
        made = 0
        while not self.done and (max_steps is None or made < max_steps):
            self.step()
            made += 1
            stop = False
            if callback is not None:
                i = int(np.argmin(self.best_f))
                stop = bool(callback(Progress(self.name, self.step_count, int(self.evaluations.min()), self.budget,
                                              float(self.best_f[i]), self.best_x[i].copy())))
            if checkpoint is not None and checkpoint_every > 0 and made % checkpoint_every == 0:
                self.save(checkpoint)
            if stop:
                break
        if checkpoint is not None:
            self.save(checkpoint)
        return self.result()

    def result(self, r: int = 0) -> Result:
        e = np.array(self._hist_e, dtype=np.float64).reshape(-1, self.R)[:, r]
        f = np.array(self._hist_f, dtype=np.float64).reshape(-1, self.R)[:, r]
        return Result(x=self.best_x[r].copy(), f=float(self.best_f[r]), evaluations=int(self.evaluations[r]),
                      steps=self.step_count, history=np.stack([e, f], axis=1), method=self.name,
                      params=dict(self.params))

    def results(self) -> list[Result]:
        return [self.result(r) for r in range(self.R)]

    # -- state -----------------------------------------------------------------------
    def state_dict(self) -> dict[str, np.ndarray]:
        header = {
            "version": STATE_VERSION, "method": self.name, "seed": self.seed, "runs": self.R,
            "params": self.params, "step_count": self.step_count, "initialised": self.initialised,
            "rng": self.rng.bit_generator.state,
        }
        out = {"header": np.array(json.dumps(header, default=_json_default)),
               "lo": self.lo, "hi": self.hi, "best_x": self.best_x, "best_f": self.best_f,
               "evaluations": self.evaluations,
               "hist_e": np.array(self._hist_e, dtype=np.int64).reshape(-1, self.R),
               "hist_f": np.array(self._hist_f, dtype=np.float64).reshape(-1, self.R)}
        if self.initialised:
            for k in self.array_state:
                out["a_" + k] = getattr(self, k)
        return out

    def load_state(self, state: dict[str, np.ndarray]) -> None:
        try:
            header = json.loads(str(state["header"]))
        except (KeyError, ValueError) as exc:
            raise ValueError(f"not an optimiser checkpoint: {exc}") from None
        if header.get("version") != STATE_VERSION:
            raise ValueError(f"checkpoint version {header.get('version')} is not {STATE_VERSION}")
        if header.get("method") != self.name:
            raise ValueError(f"checkpoint is for {header.get('method')!r}, not {self.name!r}")
        if not (np.array_equal(state["lo"], self.lo) and np.array_equal(state["hi"], self.hi)):
            raise ValueError("checkpoint bounds differ from this problem's bounds")
        # "prune" (early termination) does not change the trajectory: a checkpoint of either
        # setting, or of before it existed, resumes under the other
        mine = {k: v for k, v in json.loads(json.dumps(self.params, default=_json_default)).items() if k != "prune"}
        if (header["seed"] != self.seed or header["runs"] != self.R
                or {k: v for k, v in header["params"].items() if k != "prune"} != mine):
            raise ValueError("checkpoint seed, run count or parameters differ from this run's")
        # the budget is this run's (a resumed run may be given a larger one)
        self.step_count = int(header["step_count"])
        self.initialised = bool(header["initialised"])
        self.rng.bit_generator.state = header["rng"]
        self.best_x = np.array(state["best_x"], dtype=np.float64)
        self.best_f = np.array(state["best_f"], dtype=np.float64)
        self.evaluations = np.array(state["evaluations"], dtype=np.int64)
        self._hist_e = list(np.array(state["hist_e"], dtype=np.int64))
        self._hist_f = list(np.array(state["hist_f"], dtype=np.float64))
        if self.initialised:
            for k in self.array_state:
                setattr(self, k, np.array(state["a_" + k]))

    def save(self, path: str | Path) -> None:
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "wb") as fh:  # a file handle keeps numpy from appending ".npz"
            np.savez(fh, **self.state_dict())
        tmp.replace(path)  # atomic: a crash mid-write never leaves a torn checkpoint

    def load(self, path: str | Path) -> None:
        with np.load(Path(path), allow_pickle=False) as z:
            self.load_state({k: z[k] for k in z.files})


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON-serialisable: {type(o).__name__}")
