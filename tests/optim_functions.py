"""Literature test functions, vectorised over a population X of shape (n, D).

All have the global minimum f = 0 (Sphere, Rastrigin, Griewank, Ackley at x = 0,
Rosenbrock at x = 1) and the boxes of Karaboga & Basturk (2007/2008):
Sphere ±100, Rosenbrock ±30, Rastrigin ±5.12, Griewank ±600, Ackley ±32.

  Sphere      sum x_i^2
  Rosenbrock  sum_{i<D} 100 (x_{i+1} - x_i^2)^2 + (1 - x_i)^2
  Rastrigin   10 D + sum x_i^2 - 10 cos(2 pi x_i)
  Griewank    1 + sum x_i^2 / 4000 - prod cos(x_i / sqrt(i))   (i = 1..D)
  Ackley      20 + e - 20 exp(-0.2 sqrt(mean x_i^2)) - exp(mean cos(2 pi x_i))
"""

from __future__ import annotations

import numpy as np


def sphere(X):
    return np.einsum("ij,ij->i", X, X)


def rosenbrock(X):
    a, b = X[:, :-1], X[:, 1:]
    return (100.0 * (b - a * a) ** 2 + (1.0 - a) ** 2).sum(axis=1)


def rastrigin(X):
    return 10.0 * X.shape[1] + (X * X - 10.0 * np.cos(2 * np.pi * X)).sum(axis=1)


def griewank(X):
    i = np.sqrt(np.arange(1, X.shape[1] + 1, dtype=np.float64))
    return 1.0 + np.einsum("ij,ij->i", X, X) / 4000.0 - np.prod(np.cos(X / i), axis=1)


def ackley(X):
    D = X.shape[1]
    return (20.0 + np.e - 20.0 * np.exp(-0.2 * np.sqrt(np.einsum("ij,ij->i", X, X) / D))
            - np.exp(np.cos(2 * np.pi * X).sum(axis=1) / D))


#: name → (function, half-width of the symmetric box)
FUNCTIONS = {
    "sphere": (sphere, 100.0),
    "rosenbrock": (rosenbrock, 30.0),
    "rastrigin": (rastrigin, 5.12),
    "griewank": (griewank, 600.0),
    "ackley": (ackley, 32.0),
}
