"""Optimisers: interface contract, the paper's operators, resumability, small literature check."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beearm import optim
from beearm.optim.abc import ClassicABC, ModifiedABC, fitness
from beearm.optim.acor import ACOR
from optim_functions import FUNCTIONS, rastrigin, sphere

METHODS = ["mabc", "abc", "ga", "acor"]


class Recorder:
    """Batch objective that records every row it is handed."""

    def __init__(self, f=sphere):
        self.f = f
        self.rows = []
        self.calls = 0

    def __call__(self, X):
        assert X.ndim == 2
        self.rows.append(X.copy())
        self.calls += 1
        return self.f(X)

    @property
    def X(self):
        return np.concatenate(self.rows)


# -- interface ------------------------------------------------------------------------

@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(method=st.sampled_from(METHODS), seed=st.integers(0, 2**32 - 1), dim=st.integers(1, 6),
       budget=st.integers(1, 400), data=st.data())
def test_bounds_and_budget_respected(method, seed, dim, budget, data):
    lo = np.array(data.draw(st.lists(st.floats(-1e3, 1e3), min_size=dim, max_size=dim)))
    width = np.array(data.draw(st.lists(st.floats(1e-3, 1e3), min_size=dim, max_size=dim)))
    hi = lo + width
    rec = Recorder(lambda X: ((X - (lo + 0.3 * width)) ** 2).sum(axis=1))
    res = optim.minimize(rec, lo, hi, method=method, budget=budget, seed=seed)
    X = rec.X
    assert X.shape[0] == budget == res.evaluations  # exactly the budget, never more
    assert np.all(X >= lo) and np.all(X <= hi)
    assert np.all(res.x >= lo) and np.all(res.x <= hi)
    assert res.f == pytest.approx(float(rec.f(res.x[None])[0]), rel=0, abs=0)
    assert res.f == float(np.min(rec.f(X)))  # the memorised best is the best ever seen
    h = res.history
    assert np.all(np.diff(h[:, 0]) >= 0) and np.all(np.diff(h[:, 1]) <= 0)
    assert h[-1, 0] == budget and h[-1, 1] == res.f


@pytest.mark.parametrize("method", METHODS)
def test_same_seed_bit_identical_other_seed_differs(method):
    lo, hi = -5.12 * np.ones(8), 5.12 * np.ones(8)
    a = optim.minimize(rastrigin, lo, hi, method=method, budget=3000, seed=7)
    b = optim.minimize(rastrigin, lo, hi, method=method, budget=3000, seed=7)
    c = optim.minimize(rastrigin, lo, hi, method=method, budget=3000, seed=8)
    assert a.x.tobytes() == b.x.tobytes() and a.f == b.f
    assert a.history.tobytes() == b.history.tobytes()
    assert a.x.tobytes() != c.x.tobytes()


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("split", [0, 1, 17])
def test_checkpoint_resume_identical(method, split, tmp_path):
    lo, hi = -30 * np.ones(5), 30 * np.ones(5)
    f = FUNCTIONS["rosenbrock"][0]
    whole = optim.make(method, f, lo, hi, budget=2500, seed=3, runs=2)
    whole.run()
    first = optim.make(method, f, lo, hi, budget=2500, seed=3, runs=2)
    first.run(max_steps=split, checkpoint=tmp_path / "c.npz")
    second = optim.make(method, f, lo, hi, budget=2500, seed=3, runs=2)
    second.load(tmp_path / "c.npz")
    second.run()
    for r in range(2):
        a, b = whole.result(r), second.result(r)
        assert a.x.tobytes() == b.x.tobytes() and a.f == b.f and a.evaluations == b.evaluations
        assert a.history.tobytes() == b.history.tobytes()
    for k in whole.array_state:
        assert getattr(whole, k).tobytes() == getattr(second, k).tobytes()


def test_checkpoint_every_and_minimize_resume(tmp_path):
    lo, hi = -np.ones(3), np.ones(3)
    ck = tmp_path / "run.npz"
    seen = []

    def stop_after_five(p):
        seen.append(p.evaluations)
        return len(seen) >= 5

    opt = optim.make("mabc", sphere, lo, hi, budget=900, seed=1)
    opt.run(callback=stop_after_five, checkpoint=ck, checkpoint_every=2)
    assert len(seen) == 5 and seen == sorted(seen) and not opt.done
    resumed = optim.minimize(sphere, lo, hi, method="mabc", budget=900, seed=1, resume=ck)
    whole = optim.minimize(sphere, lo, hi, method="mabc", budget=900, seed=1)
    assert resumed.history.tobytes() == whole.history.tobytes()


def test_checkpoint_mismatch_is_refused(tmp_path):
    lo, hi = -np.ones(3), np.ones(3)
    opt = optim.make("abc", sphere, lo, hi, budget=300, seed=1)
    opt.run(max_steps=3, checkpoint=tmp_path / "c.npz")
    with pytest.raises(ValueError, match="seed"):
        optim.make("abc", sphere, lo, hi, budget=300, seed=2).load(tmp_path / "c.npz")
    with pytest.raises(ValueError, match="for 'abc'"):
        optim.make("ga", sphere, lo, hi, budget=300, seed=1).load(tmp_path / "c.npz")
    with pytest.raises(ValueError, match="bounds"):
        optim.make("abc", sphere, lo, 2 * hi, budget=300, seed=1).load(tmp_path / "c.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a checkpoint")
    with pytest.raises(Exception):
        optim.make("abc", sphere, lo, hi, budget=300, seed=1).load(tmp_path / "junk.npz")


@pytest.mark.parametrize("lo,hi", [([0, 0], [1]), ([1.0], [1.0]), ([0.0], [np.inf]), ([np.nan], [1.0]), ([], [])])
def test_bad_bounds(lo, hi):
    with pytest.raises(ValueError):
        optim.minimize(sphere, lo, hi, budget=10)


def test_bad_arguments():
    lo, hi = [-1.0], [1.0]
    for kw in ({"budget": 0}, {"budget": 2.5}, {"budget": 10, "seed": -1}, {"budget": 10, "method": "pso"},
               {"budget": 10, "method": "mabc", "w0": 0.2, "w_end": 0.4}, {"budget": 10, "method": "abc", "sn": 1},
               {"budget": 10, "method": "mabc", "centre": "middle"}, {"budget": 10, "method": "ga", "bogus": 1}):
        with pytest.raises(ValueError):
            optim.minimize(sphere, lo, hi, **kw)
    with pytest.raises(ValueError, match="shape"):
        optim.minimize(lambda X: X, [-1.0, -1.0], [1.0, 1.0], budget=100)
    with pytest.raises(ValueError, match="-inf"):
        optim.minimize(lambda X: np.full(X.shape[0], -np.inf), lo, hi, budget=100)


@pytest.mark.parametrize("method", METHODS)
def test_nan_objective_is_worst_never_best(method):
    def f(X):
        y = sphere(X)
        return np.where(X[:, 0] > 0, np.nan, y)  # half the box "infeasible"

    res = optim.minimize(f, -np.ones(2), np.ones(2), method=method, budget=600, seed=5)
    assert np.isfinite(res.f) and res.x[0] <= 0


@pytest.mark.parametrize("method", METHODS)
def test_ensemble_runs_each_within_budget(method):
    rec = Recorder()
    opt = optim.make(method, rec, -np.ones(4), np.ones(4), budget=777, seed=2, runs=3)
    opt.run()
    assert np.all(opt.evaluations == 777)
    assert rec.X.shape[0] == 3 * 777
    for r in opt.results():
        assert r.evaluations == 777 and r.history[-1, 1] == r.f


# -- the paper's operators -------------------------------------------------------------

def test_weight_schedule_eq5():
    opt = ModifiedABC(sphere, -np.ones(2), np.ones(2), budget=2 * 25 * 100 + 25, seed=0, w0=0.9, w_end=0.4)
    assert opt.n_t == 100
    w = np.array([opt.weight(t) for t in range(0, 130)])
    assert w[0] == 0.9 and w[100] == pytest.approx(0.4, abs=1e-15)
    assert np.allclose(np.diff(w[:101]), -0.005)  # linear, (w0 - w_end) / n_t per cycle
    assert np.all(w[100:] == w[100])  # held at w(n_t) beyond n_t


@pytest.mark.parametrize("centre", ["bounds", "origin"])
@pytest.mark.parametrize("cls", [ModifiedABC, ClassicABC])
def test_candidate_moves_one_dimension_by_the_stated_rule(cls, centre):
    lo, hi = np.array([1.0, -3.0, 10.0, 0.0]), np.array([5.0, 7.0, 30.0, 0.5])
    kw = {"centre": centre, "w0": 0.8, "w_end": 0.3} if cls is ModifiedABC else {}
    opt = cls(sphere, lo, hi, budget=10_000, seed=11, runs=2, **kw)
    opt.step()
    for _ in range(7):
        opt.step()
    idx = np.broadcast_to(np.arange(opt.sn), (2, opt.sn))
    clone = np.random.Generator(np.random.PCG64())
    clone.bit_generator.state = opt.rng.bit_generator.state
    gi, V = opt._candidates(idx)
    u = clone.random((3, 2, opt.sn))
    k = (u[0] * (opt.sn - 1)).astype(int)
    k = k + (k >= idx)
    j = (u[1] * 4).astype(int)
    phi = 2 * u[2] - 1
    X = opt.X
    for r in range(2):
        for i in range(opt.sn):
            v = V[r * opt.sn + i]
            jj = j[r, i]
            others = np.delete(np.arange(4), jj)
            assert np.array_equal(v[others], X[r, i, others])  # one dimension changed only
            x, xk = X[r, i, jj], X[r, k[r, i], jj]
            assert k[r, i] != i
            if cls is ClassicABC:
                want = x + phi[r, i] * (xk * -1 + x)
            else:
                w = opt.weight(opt.step_count)
                c = (lo[jj] + hi[jj]) / 2 if centre == "bounds" else 0.0
                want = c + w * (x - c) + phi[r, i] * (x - xk)
            assert v[jj] == pytest.approx(np.clip(want, lo[jj], hi[jj]), rel=1e-15, abs=1e-15)


def test_origin_mode_is_eq4_literally_and_differs_off_centre():
    """On a box symmetric about 0 both readings coincide; off-centre they do not."""
    sym = [ModifiedABC(sphere, -np.ones(3), np.ones(3), budget=2000, seed=4, centre=c).run() for c in ("bounds", "origin")]
    assert sym[0].history.tobytes() == sym[1].history.tobytes()
    off = [ModifiedABC(sphere, np.ones(3), 3 * np.ones(3), budget=2000, seed=4, centre=c).run() for c in ("bounds", "origin")]
    assert off[0].history.tobytes() != off[1].history.tobytes()
    opt = ModifiedABC(sphere, np.ones(3), 3 * np.ones(3), budget=2000, seed=4, centre="origin")
    assert opt._move(np.array([2.0]), np.array([1.5]), np.array([0.5]), np.array([0])) == pytest.approx(
        opt.weight(0) * 2.0 + 0.5 * 0.5)


@pytest.mark.parametrize("better", [True, False])
def test_single_point_mutation(better):
    lo, hi = np.array([-1.0, 0.0, 5.0, -2.0, 3.0]), np.array([1.0, 2.0, 6.0, 2.0, 9.0])
    opt = ModifiedABC(lambda X: np.zeros(X.shape[0]), lo, hi, budget=10_000, seed=9, runs=50)
    opt.step()  # initial colony, all f = 0
    opt.F[:] = 1.0 if better else -1.0  # a mutant (f = 0) is better / worse than every source
    X0, T0 = opt.X.copy(), opt.trial.copy()
    opt.mutate()
    changed = (opt.X != X0)
    if better:
        assert np.all(changed.sum(axis=2).sum(axis=1) == 1)  # per run exactly one coordinate of one source
        assert np.all(opt.X >= lo) and np.all(opt.X <= hi)
        assert np.all(opt.trial[changed.any(axis=2)] == 0)
        coords = np.nonzero(changed)[2]
        assert len(set(coords.tolist())) > 1  # the coordinate is drawn, not fixed
    else:
        assert not changed.any()
        assert np.all((opt.trial - T0).sum(axis=1) == 1)


def test_scout_reseeds_uniformly_at_most_one_per_cycle():
    lo, hi = np.zeros(3), np.ones(3)
    opt = ClassicABC(sphere, lo, hi, budget=10_000, seed=1, runs=4, limit=5)
    opt.step()
    opt.trial[:] = 0
    opt.trial[:, 2] = 9
    opt.trial[:, 4] = 7
    X0 = opt.X.copy()
    opt._scout()
    assert np.all(opt.trial[:, 2] == 0) and np.all(opt.trial[:, 4] == 7)  # only the most-tried one
    assert not np.any(opt.X[:, 2] == X0[:, 2]) and np.array_equal(np.delete(opt.X, 2, 1), np.delete(X0, 2, 1))
    assert np.allclose(opt.F[:, 2], sphere(opt.X[:, 2]))


def test_onlookers_fitness_proportion_eq1():
    F = np.array([0.0, 1.0, 3.0, 9.0, np.inf])
    opt = ModifiedABC(sphere, -np.ones(1), np.ones(1), budget=10_000, seed=3, runs=4000, sn=5)
    opt.step()
    opt.F = np.tile(F, (opt.R, 1))
    picks = opt._onlookers()
    freq = np.bincount(picks.ravel(), minlength=5) / picks.size
    p = fitness(F) / fitness(F).sum()
    assert p[4] == 0 and freq[4] == 0
    sd = np.sqrt(p * (1 - p) / picks.size)
    assert np.all(np.abs(freq - p) < 5 * sd + 1e-12)


def test_classic_onlookers_follow_karabogas_loop():
    opt = ClassicABC(sphere, -np.ones(1), np.ones(1), budget=10_000, seed=3, runs=3000, sn=5)
    opt.step()
    opt.F[:] = 0.5  # equal fitness: p_i = 1, the loop places one onlooker at each source
    assert np.array_equal(opt._onlookers(), np.tile(np.arange(5), (3000, 1)))
    F = np.array([0.0, 1.0, 3.0, 9.0, 99.0])
    opt.F = np.tile(F, (opt.R, 1))
    fit = fitness(F)
    prob = 0.9 * fit / fit.max() + 0.1
    # simulate the reference loop (scalar, as in Karaboga's C) for the expected frequencies
    rng = np.random.default_rng(0)
    counts = np.zeros(5)
    for _ in range(3000):
        t = i = 0
        while t < 5:
            if rng.random() < prob[i]:
                counts[i] += 1
                t += 1
            i = (i + 1) % 5
    picks = opt._onlookers()
    freq = np.bincount(picks.ravel(), minlength=5) / picks.size
    assert np.all(np.abs(freq - counts / counts.sum()) < 0.02)


def test_greedy_on_objective_does_not_stall_below_1e16():
    # fitness 1/(1+f) == 1.0 for f < 1.1e-16: compared on it the search would stall there
    res = optim.minimize(sphere, -100 * np.ones(5), 100 * np.ones(5), method="abc", budget=30_000, seed=0)
    assert res.f < 1e-30


def test_acor_weights_and_kernel():
    opt = ACOR(sphere, -np.ones(2), np.ones(2), budget=100, seed=0, k=10, q=0.3)
    w = opt.weights()
    rank = np.arange(10)
    ref = np.exp(-rank**2 / (2 * 0.09 * 100)) / (0.3 * 10 * np.sqrt(2 * np.pi))
    assert np.allclose(w, ref / ref.sum(), rtol=1e-14)
    opt.step()
    lsel = np.array([[0, 3, 3, 9]])
    dev = opt.deviations(lsel)
    for a, l_ in enumerate(lsel[0]):
        assert np.allclose(dev[0, a], np.abs(opt.S[0] - opt.S[0, l_]).sum(axis=0))
    assert np.all(np.diff(opt.F[0]) >= 0)  # archive sorted best first


# -- small-budget literature check ---------------------------------------------------------

def test_classic_abc_sphere_d10():
    res = optim.minimize(sphere, -100 * np.ones(10), 100 * np.ones(10), method="abc", budget=20_000, seed=1)
    assert res.f < 1e-8


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("fname", ["sphere", "rastrigin"])
def test_beats_random_search(method, fname):
    f, h = FUNCTIONS[fname]
    D, budget = 10, 6000
    lo, hi = -h * np.ones(D), h * np.ones(D)
    rnd = f(np.random.default_rng(123).uniform(lo, hi, (budget, D))).min()
    res = optim.minimize(f, lo, hi, method=method, budget=budget, seed=5)
    factor = 1e-3 if fname == "sphere" else 0.5
    assert res.f < factor * rnd, (res.f, rnd)
