"""Real-coded genetic algorithm (the paper's GA baseline), minimising f over [lo, hi].

Generational GA with elitism, after Deb & Agrawal (1995) and Deb (2001):

* population N (default 50) drawn uniformly in the box (eq. 3 of the paper);
* binary tournament selection (size ``tournament``, ties to the lower index) of N - E
  parents, E = ``elite`` (default 2) best individuals copied unchanged;
* simulated binary crossover (SBX) on consecutive parent pairs with probability
  ``p_c`` (0.9), distribution index eta_c (15): per gene with probability 1/2,
    beta = (2u)^(1/(eta_c+1))            u <= 1/2
         = (1/(2(1-u)))^(1/(eta_c+1))    u >  1/2,   u ~ U[0,1)
    c1,2 = ((1 -+ beta) p1 + (1 +- beta) p2) / 2;
* polynomial mutation with per-gene probability ``p_m`` (default 1/D), eta_m (20):
    delta = (2u)^(1/(eta_m+1)) - 1 (u < 1/2),  1 - (2(1-u))^(1/(eta_m+1)) (u >= 1/2),
    x += delta (hi - lo);
* children clipped to the box; the next generation is elites + N - E children.

Evaluations per generation: N - E.  Plain (unbounded) SBX plus clipping is used rather
than Deb's bounded SBX variant: simpler, and the clip keeps every point feasible.
"""

from __future__ import annotations

import numpy as np

from beearm.optim.base import Optimizer


class RealGA(Optimizer):
    name = "ga"
    defaults = {"pop": 50, "elite": 2, "tournament": 2, "p_c": 0.9, "eta_c": 15.0, "p_m": None, "eta_m": 20.0}
    array_state = ("P", "F")

    def _check_params(self, params):
        p = super()._check_params(params)
        if int(p["pop"]) != p["pop"] or p["pop"] < 4:
            raise ValueError(f"ga: pop must be an integer >= 4, got {p['pop']!r}")
        if not 0 <= int(p["elite"]) < int(p["pop"]) - 1:
            raise ValueError(f"ga: elite must be in [0, pop - 2], got {p['elite']!r}")
        if int(p["tournament"]) < 1:
            raise ValueError("ga: tournament size must be >= 1")
        for k in ("p_c",):
            if not 0.0 <= float(p[k]) <= 1.0:
                raise ValueError(f"ga: {k} must be in [0, 1]")
        if p["p_m"] is not None and not 0.0 <= float(p["p_m"]) <= 1.0:
            raise ValueError("ga: p_m must be in [0, 1] (or None for 1/D)")
        if float(p["eta_c"]) < 0 or float(p["eta_m"]) < 0:
            raise ValueError("ga: distribution indices must be >= 0")
        return p

    def _init(self):
        n = int(self.params["pop"])
        self.P = self._uniform(self.R, n)
        self.F = self._evaluate(self.P.reshape(-1, self.dim)).reshape(self.R, n)

    def _tournament(self, n: int) -> np.ndarray:
        """(R, n) indices of tournament winners (ties to the first drawn)."""
        t = int(self.params["tournament"])
        cand = (self.rng.random((self.R, n, t)) * self.P.shape[1]).astype(np.int64)
        fc = np.take_along_axis(self.F[:, None, :].repeat(n, axis=1), cand, axis=2)
        return np.take_along_axis(cand, np.argmin(fc, axis=2)[:, :, None], axis=2)[:, :, 0]

    def _step(self):
        N, E, D, R = int(self.params["pop"]), int(self.params["elite"]), self.dim, self.R
        n = N - E
        m = n + (n & 1)  # whole pairs
        par = np.take_along_axis(self.P, self._tournament(m)[:, :, None], axis=1)
        p1, p2 = par[:, 0::2], par[:, 1::2]
        eta_c = float(self.params["eta_c"])
        u = self.rng.random((3, R, m // 2, D))
        gene = (u[1] < 0.5) & (u[2, :, :, :1] < float(self.params["p_c"]))  # gene of a crossing pair
        beta = np.ones((R, m // 2, D))  # beta = 1: the children are the parents
        ug = u[0][gene]
        beta[gene] = np.where(ug <= 0.5, 2 * ug, 1 / (2 * (1 - ug))) ** (1 / (eta_c + 1))
        C = np.empty((R, m, D))
        C[:, 0::2] = 0.5 * ((1 + beta) * p1 + (1 - beta) * p2)
        C[:, 1::2] = 0.5 * ((1 - beta) * p1 + (1 + beta) * p2)
        C = C[:, :n]
        pm = 1.0 / D if self.params["p_m"] is None else float(self.params["p_m"])
        eta_m = float(self.params["eta_m"])
        v = self.rng.random((2, R, n, D))
        mut = v[1] < pm
        vm = v[0][mut]
        delta = np.where(vm < 0.5, (2 * vm) ** (1 / (eta_m + 1)) - 1, 1 - (2 * (1 - vm)) ** (1 / (eta_m + 1)))
        C[mut] += delta * np.broadcast_to(self.hi - self.lo, C.shape)[mut]
        C = self._clip(C)
        fc = self._evaluate(C.reshape(-1, D)).reshape(R, n)
        el = np.argsort(self.F, axis=1, kind="stable")[:, :E]
        self.P = np.concatenate([np.take_along_axis(self.P, el[:, :, None], axis=1), C], axis=1)
        self.F = np.concatenate([np.take_along_axis(self.F, el, axis=1), fc], axis=1)
