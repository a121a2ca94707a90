"""ACO_R, ant colony optimisation for continuous domains (Socha & Dorigo, EJOR 185, 2008).

Minimises f over [lo, hi].  A solution archive of k points s_1..s_k, kept sorted by f
(best first), defines a Gaussian-kernel probability density.  Each iteration m ants:

* choose a kernel l with probability p_l = omega_l / sum omega, where
    omega_l = exp(-(l - 1)^2 / (2 q^2 k^2)) / (q k sqrt(2 pi))    (l = 1..k);
* sample every coordinate i from N(s_l^i, sigma_l^i) with
    sigma_l^i = xi * sum_e |s_e^i - s_l^i| / (k - 1);
* clip to the box.
The m new points join the archive and the m worst are dropped.

Defaults follow Socha & Dorigo's continuous benchmarks (k = 50, q = 1e-4, xi = 0.85)
except the number of ants: m = 10 instead of 2, so each iteration is one batch worth
evaluating in parallel (Python overhead per batch dominates at m = 2).  The paper's
optional coordinate rotation of the kernels is not used.  Evaluations per iteration: m.
q = 1e-4 (nearly always the best kernel) collapses the archive when many ants sample it
at once (50 ants: the literature bench uses q = 0.1 there, docs/abc.md), but not at the
default 10 ants and interactive budgets: median of 3 seeds at 5000–6000 evaluations,
q = 1e-4 / 0.1: Sphere D10 8e-29 / 6e-15, Rastrigin D10 22.9 / 40.6, Ackley D15 6e-8 /
2.4e-3, Rosenbrock D15 10.5 / 12.4 (measured); so the default stays Socha's.
"""

from __future__ import annotations

import numpy as np

from beearm.optim.base import Optimizer


class ACOR(Optimizer):
    name = "acor"
    defaults = {"k": 50, "ants": 10, "q": 1e-4, "xi": 0.85}
    array_state = ("S", "F")

    def _check_params(self, params):
        p = super()._check_params(params)
        if int(p["k"]) != p["k"] or p["k"] < 2:
            raise ValueError("acor: archive size k must be an integer >= 2")
        if int(p["ants"]) != p["ants"] or p["ants"] < 1:
            raise ValueError("acor: ants must be a positive integer")
        if not (float(p["q"]) > 0 and float(p["xi"]) > 0):
            raise ValueError("acor: q and xi must be > 0")
        return p

    def _init(self):
        k = int(self.params["k"])
        self.S = self._uniform(self.R, k)
        self.F = self._evaluate(self.S.reshape(-1, self.dim)).reshape(self.R, k)
        self._sort()

    def _sort(self):
        o = np.argsort(self.F, axis=1, kind="stable")
        self.S = np.take_along_axis(self.S, o[:, :, None], axis=1)
        self.F = np.take_along_axis(self.F, o, axis=1)

    def weights(self) -> np.ndarray:
        """p_l, l = 1..k (normalised omega_l)."""
        k, q = int(self.params["k"]), float(self.params["q"])
        rank = np.arange(k, dtype=np.float64)  # l = 1..k of the paper, from 0
        # normalise in the log domain: at q = 1e-4 every omega_l but the first underflows
        lw = -(rank**2) / (2 * q * q * k * k)
        w = np.exp(lw - lw.max())
        return w / w.sum()

    def deviations(self, lsel: np.ndarray) -> np.ndarray:
        """sum_e |s_e^i - s_l^i| for the kernel l of every ant, shape (R, m, D).

        Computed once per distinct kernel index in use (at q = 1e-4 nearly always l = 1
        only, so an iteration costs O(k D) instead of O(m k D)).
        """
        ul, inv = np.unique(lsel, return_inverse=True)
        if ul.size < lsel.shape[1]:
            d = np.abs(self.S[:, None, :, :] - self.S[:, ul, None, :]).sum(axis=2)  # (R, |ul|, D)
            return d[np.arange(self.R)[:, None], inv.reshape(lsel.shape)]
        mu = np.take_along_axis(self.S, lsel[:, :, None], axis=1)
        return np.abs(self.S[:, None, :, :] - mu[:, :, None, :]).sum(axis=2)

    def _step(self):
        k, m, R = int(self.params["k"]), int(self.params["ants"]), self.R
        cdf = np.cumsum(self.weights())
        u = self.rng.random((R, m)) * cdf[-1]
        lsel = np.minimum(np.searchsorted(cdf, u, side="right"), k - 1)
        mu = np.take_along_axis(self.S, lsel[:, :, None], axis=1)  # (R, m, D)
        sigma = float(self.params["xi"]) * self.deviations(lsel) / (k - 1)
        X = self._clip(mu + sigma * self.rng.standard_normal((R, m, self.dim)))
        fx = self._evaluate(X.reshape(-1, self.dim)).reshape(R, m)
        self.S = np.concatenate([self.S, X], axis=1)
        self.F = np.concatenate([self.F, fx], axis=1)
        self._sort()
        self.S, self.F = self.S[:, :k], self.F[:, :k]
