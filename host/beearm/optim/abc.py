"""Artificial Bee Colony: the paper's modified ABC and Karaboga's classic ABC.

Both minimise f over the box [lo, hi] (see ``beearm.optim`` for the common interface).
A colony holds SN food sources x_i (SN employed bees, SN onlookers).  One cycle:

1. Employed phase: for each source i a neighbour k != i and one dimension j are drawn
   and a candidate v_i differs from x_i in coordinate j only,
     classic  (eq. 2): v_ij = x_ij + phi (x_ij - x_kj)
     modified (eq. 4): v_ij = w(t) x_ij + phi (x_ij - x_kj),   phi ~ U[-1, 1]
   clipped to [lo_j, hi_j].  Greedy selection on the *objective* f (not on the fitness
   1/(1+f), which rounds to 1 for f below ~1e-16 and stalls the search there); a
   failure increments the source's trial counter, a success resets it.
2. Onlooker phase: SN onlookers pick sources by fitness fit_i = 1/(1+f_i) (f_i >= 0) or
   1 + |f_i| (f_i < 0) and make the same move from the picked source.
     classic : Karaboga's reference loop, p_i = 0.9 fit_i / max fit + 0.1, sources visited
               cyclically, an onlooker placed at i when U[0,1) < p_i;
     modified: fitness proportion, eq. 1, p_i = fit_i / sum fit (roulette, with replacement).
3. Scout phase: the source with the largest trial counter, if it exceeds ``limit``, is
   abandoned and re-seeded uniformly, eq. 3: x_ij = lo_j + U[0,1] (hi_j - lo_j) (at most
   one scout per cycle).  The modified ABC adds a single-point mutation here: one source
   drawn uniformly gets one coordinate drawn uniformly re-seeded by eq. 3, kept if not
   worse (greedy, like every other move; probability ``mutation_rate`` per cycle).
4. The best source ever evaluated is memorised (``beearm.optim`` keeps it).

w(t) (eq. 5): w(t) = (w(0) - w(n_t)) (n_t - t)/n_t + w(n_t), t = 0, 1, ... the cycle
index, n_t = the number of cycles the budget affords, floor((budget - SN) / (2 SN)),
w(t) = w(n_t) beyond it.  The paper's eq. 4 multiplies x_ij itself by w(t), which
shrinks the move towards the *origin*; for a box not centred on 0 (a fractional order in
[0.05, 1.95], say) that pulls every move towards a corner the paper cannot have meant.
Default ``centre="bounds"``: v_ij = c_j + w(t) (x_ij - c_j) + phi (x_ij - x_kj) with
c = (lo + hi)/2, identical to eq. 4 on boxes symmetric about 0 (every literature test
function here); ``centre="origin"`` is eq. 4 to the letter.  Decision and measurements in
docs/abc.md.

Vectorisation (documented deviation): each phase draws all its candidates from the
population as it was at the start of the phase and evaluates them in one batch; in
Karaboga's sequential C code a later bee may see an earlier bee's update in the same
phase.  Several onlookers on one source all start from it; the best of them that
improves replaces it (trial reset), otherwise its trial counter grows by their number.
Limits: any D >= 1, SN >= 2; evaluations per cycle 2 SN (+1 per scout, +1 per mutation).
"""

from __future__ import annotations

import math

import numpy as np

from beearm.optim.base import Optimizer


def fitness(f: np.ndarray) -> np.ndarray:
    """Karaboga's fitness transform (used only for onlooker probabilities); inf → 0."""
    with np.errstate(divide="ignore", over="ignore"):
        fit = np.where(f >= 0, 1.0 / (1.0 + np.where(f >= 0, f, 0.0)), 1.0 + np.abs(f))
    return np.where(np.isinf(f), 0.0, fit)


class _ABCBase(Optimizer):
    array_state = ("X", "F", "trial")

    def _check_params(self, params):
        p = super()._check_params(params)
        if int(p["sn"]) != p["sn"] or p["sn"] < 2:
            raise ValueError(f"{self.name}: sn (food sources) must be an integer >= 2, got {p['sn']!r}")
        if p["limit"] is None:
            p["limit"] = int(p["sn"]) * self.dim  # Karaboga: limit = SN * D
        elif int(p["limit"]) != p["limit"] or p["limit"] < 1:
            raise ValueError(f"{self.name}: limit must be a positive integer, got {p['limit']!r}")
        return p

    def __init__(self, objective, lo, hi, budget, seed, runs=1, **params):
        super().__init__(objective, lo, hi, budget, seed, runs=runs, **params)
        self.sn = int(self.params["sn"])
        self.limit = int(self.params["limit"])
        # global source id g = r * SN + i: the ensemble is one flat colony whose
        # neighbours are restricted to their own run
        self._base = (self._run_ids * self.sn)[:, None]

    def _init(self):
        self.X = self._uniform(self.R, self.sn)
        self.F = self._evaluate(self.X.reshape(-1, self.dim)).reshape(self.R, self.sn)
        self.trial = np.zeros((self.R, self.sn), dtype=np.int64)

    # candidate coordinate; the two ABCs differ here only
    def _move(self, xij, xkj, phi, j):
        raise NotImplementedError

    def _candidates(self, idx: np.ndarray):
        """idx (R, n) local source indices → candidates (R*n, D), run-major."""
        R, n = idx.shape
        # one generator call per phase (Python overhead dominates at SN = 25):
        # k uniform over the other SN - 1 sources, j uniform over D, phi ~ U[-1, 1)
        u = self.rng.random((3, R, n))
        k = (u[0] * (self.sn - 1)).astype(np.int64)
        k = k + (k >= idx)
        j = (u[1] * self.dim).astype(np.int64).ravel()
        phi = (2.0 * u[2] - 1.0).ravel()
        Xf = self.X.reshape(-1, self.dim)
        gi = (idx + self._base).ravel()
        gk = (k + self._base).ravel()
        V = Xf[gi]
        rows = np.arange(gi.size)
        v = self._move(V[rows, j], Xf[gk, j], phi, j)
        V[rows, j] = np.minimum(np.maximum(v, self.lo[j]), self.hi[j])
        return gi, V

    def _greedy(self, gi: np.ndarray, V: np.ndarray, fv: np.ndarray, unique: bool = False):
        """Per source (global id), the best candidate replaces it if strictly better on f."""
        Xf = self.X.reshape(-1, self.dim)
        Ff = self.F.reshape(-1)
        tf = self.trial.reshape(-1)
        if unique:
            src, row, counts = gi, np.arange(gi.size), 1
        else:
            order = np.lexsort((fv, gi))
            sidx = gi[order]
            first = np.empty(sidx.size, dtype=bool)
            first[0] = True
            np.not_equal(sidx[1:], sidx[:-1], out=first[1:])
            src = sidx[first]
            row = order[first]
            counts = np.diff(np.flatnonzero(first), append=sidx.size)
        better = fv[row] < Ff[src]
        s, r = src[better], row[better]
        Xf[s] = V[r]
        Ff[s] = fv[r]
        tf[s] = 0
        worse = ~better
        tf[src[worse]] += counts if unique else counts[worse]

    def _phase(self, idx: np.ndarray, unique: bool = False):
        gi, V = self._candidates(idx)
        # a move replaces its source only if strictly better: the source's value bounds it
        fv = self._evaluate(V, bound=self.F.reshape(-1)[gi] if self.params["prune"] else None)
        self._greedy(gi, V, fv, unique)

    def _onlookers(self) -> np.ndarray:
        raise NotImplementedError

    def _scout(self):
        i = np.argmax(self.trial, axis=1)
        r = np.flatnonzero(self.trial[self._run_ids, i] > self.limit)
        if r.size:
            x = self._uniform(r.size)
            i = i[r]
            self.X[r, i] = x
            self.F[r, i] = self._evaluate(x, r)
            self.trial[r, i] = 0

    def _step(self):
        self._phase(np.broadcast_to(np.arange(self.sn), (self.R, self.sn)), unique=True)
        self._phase(self._onlookers())
        self._scout()


class ClassicABC(_ABCBase):
    """Karaboga's reference ABC (one dimension per move, limit, one scout per cycle)."""

    name = "abc"
    defaults = {"sn": 25, "limit": None, "prune": True}

    def _move(self, xij, xkj, phi, j):
        return xij + phi * (xij - xkj)

    def _onlookers(self):
        fit = fitness(self.F)
        m = fit.max(axis=1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            prob = np.where(m > 0, 0.9 * fit / m + 0.1, 1.0)
        # Karaboga's loop: visit i = 0, 1, ... cyclically, place an onlooker when
        # U[0,1) < p_i, until SN are placed.  p_i >= 0.1, so 10 SN visits suffice on
        # average; more are drawn while any run still lacks onlookers.
        chunk = 10 * self.sn
        pos = np.arange(chunk) % self.sn
        acc = np.empty((self.R, 0), dtype=bool)
        while True:
            acc = np.concatenate([acc, self.rng.random((self.R, chunk)) < prob[:, pos]], axis=1)
            if acc.sum(axis=1).min() >= self.sn:
                break
        acc &= np.cumsum(acc, axis=1) <= self.sn
        return (np.nonzero(acc)[1] % self.sn).reshape(self.R, self.sn)


class ModifiedABC(_ABCBase):
    """The paper's modified ABC: dynamic inertia weight (eqs. 4-5), eq. 1 onlookers,
    single-point mutation in the scout phase."""

    name = "mabc"
    defaults = {"sn": 25, "limit": None, "w0": 0.9, "w_end": 0.4, "centre": "bounds", "mutation_rate": 1.0,
                "prune": True}

    def _check_params(self, params):
        p = super()._check_params(params)
        if p["centre"] not in ("bounds", "origin"):
            raise ValueError(f"mabc: centre must be 'bounds' or 'origin', got {p['centre']!r}")
        w0, wn = float(p["w0"]), float(p["w_end"])
        if not (math.isfinite(w0) and math.isfinite(wn) and w0 > wn >= 0):
            raise ValueError(f"mabc: need w0 > w_end >= 0 (paper: w(0) > w(n_t)), got {w0}, {wn}")
        if not 0.0 <= float(p["mutation_rate"]) <= 1.0:
            raise ValueError(f"mabc: mutation_rate must be in [0, 1], got {p['mutation_rate']!r}")
        return p

    def __init__(self, objective, lo, hi, budget, seed, runs=1, **params):
        super().__init__(objective, lo, hi, budget, seed, runs=runs, **params)
        self.n_t = max(1, (self.budget - self.sn) // (2 * self.sn))
        self.c = (self.lo + self.hi) / 2 if self.params["centre"] == "bounds" else np.zeros(self.dim)

    def weight(self, t: int) -> float:
        """Eq. 5 at cycle t (clamped to w(n_t) beyond n_t)."""
        w0, wn = float(self.params["w0"]), float(self.params["w_end"])
        t = min(max(int(t), 0), self.n_t)
        return (w0 - wn) * (self.n_t - t) / self.n_t + wn

    def _move(self, xij, xkj, phi, j):
        w = self.weight(self.step_count)
        c = self.c[j]
        return c + w * (xij - c) + phi * (xij - xkj)

    def _onlookers(self):
        fit = fitness(self.F)
        s = fit.sum(axis=1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            p = np.where(s > 0, fit / s, 1.0 / self.sn)
        cdf = np.cumsum(p, axis=1)
        u = self.rng.random((self.R, self.sn)) * cdf[:, -1:]
        # roulette (eq. 1): the first source whose cumulative probability exceeds u
        idx = (u[:, :, None] >= cdf[:, None, :]).sum(axis=2)
        return np.minimum(idx, self.sn - 1)

    def mutate(self, runs: np.ndarray | None = None):
        """Single-point mutation: per run, one source, one coordinate, re-seeded by eq. 3."""
        r = self._run_ids if runs is None else runs
        u = self.rng.random((3, r.size))
        i = (u[0] * self.sn).astype(np.int64)
        j = (u[1] * self.dim).astype(np.int64)
        V = self.X[r, i].copy()
        rows = np.arange(r.size)
        V[rows, j] = self.lo[j] + u[2] * (self.hi[j] - self.lo[j])
        b = self.F[r, i] if self.params["prune"] else None
        self._greedy(r * self.sn + i, V, self._evaluate(V, r, bound=b), unique=True)

    def _scout(self):
        super()._scout()
        rate = float(self.params["mutation_rate"])
        if rate >= 1.0:
            self.mutate()
        elif rate > 0.0:
            r = np.flatnonzero(self.rng.random(self.R) < rate)
            if r.size:
                self.mutate(r)
