"""Optimisers of beearm: one interface (``beearm.optim.base``) and the algorithms.

``minimize(objective, lo, hi, method=..., budget=..., seed=...)`` runs one by name:
``mabc`` (the paper's modified ABC) and ``abc`` (Karaboga's classic) from
``beearm.optim.abc``, ``ga`` (real-coded GA, ``beearm.optim.ga``), ``acor`` (ACO_R,
``beearm.optim.acor``).  The interface — bounds, budget, seeds, batch evaluation,
checkpoints — is documented in ``beearm.optim.base``; docs/abc.md has the algorithms.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

from beearm.optim import abc as optim_abc
from beearm.optim import acor as optim_acor
from beearm.optim import ga as optim_ga
from beearm.optim.base import Objective, Optimizer, Progress, Result, as_bounds

__all__ = ["Objective", "Optimizer", "Progress", "Result", "as_bounds", "methods", "make", "minimize"]


def methods() -> dict[str, type[Optimizer]]:
    """Name → optimiser class for every algorithm in beearm."""
    return {c.name: c for c in (optim_abc.ModifiedABC, optim_abc.ClassicABC, optim_ga.RealGA, optim_acor.ACOR)}


def make(method: str, objective: Objective, lo, hi, budget: int, seed: int, runs: int = 1, **params) -> Optimizer:
    table = methods()
    if method not in table:
        raise ValueError(f"unknown method {method!r}; have {sorted(table)}")
    return table[method](objective, lo, hi, budget, seed, runs=runs, **params)


def minimize(objective: Objective, lo, hi, *, method: str = "mabc", budget: int, seed: int = 0,
             callback: Callable[[Progress], Any] | None = None, checkpoint: str | Path | None = None,
             checkpoint_every: int = 0, resume: str | Path | None = None, **params) -> Result:
    """Minimise ``objective`` over [lo, hi] with ``method`` ('mabc', 'abc', 'ga', 'acor').

    ``resume`` names a checkpoint written by an earlier run of the same problem, method,
    seed and parameters; the run continues from it exactly as if never interrupted.
    """
    opt = make(method, objective, lo, hi, budget, seed, **params)
    if resume is not None:
        opt.load(resume)
    return opt.run(callback=callback, checkpoint=checkpoint, checkpoint_every=checkpoint_every)
