"""The Dask evaluation backend against the local one, on a real local cluster (2 worker
processes on 127.0.0.1): same values, in population order whatever order workers finish
in, bit for bit — for a cheap objective, for a tiny optimisation, for the real tuning
fitness and through `beearm tune --scheduler`; and a clear, quick error when no
scheduler answers."""

from __future__ import annotations

import socket
import sys
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from support import IN_CI  # noqa: E402

try:
    import distributed
except ImportError:  # in the dev extra, so `make test` has it; CI must never skip this
    if IN_CI:
        raise
    pytest.skip("distributed not installed (pip install -e '.[dev]')", allow_module_level=True)

# Worker processes cannot import this test module by name: ship its functions by value.
import cloudpickle  # noqa: E402

from beearm import optim  # noqa: E402
from beearm.optim import evaluators
from beearm.tuning import problem as tuning

cloudpickle.register_pickle_by_value(sys.modules[__name__])


def _wavy(X):
    """Cheap, order-sensitive objective (row i's value depends on all of row i only)."""
    X = np.asarray(X, dtype=float)
    k = np.arange(1, X.shape[1] + 1)
    return list(np.sum(np.sin(X * k) * k, axis=1) + 0.1 * np.sum(X * X, axis=1))


def _slow_when_negative(X):
    # The chunk that starts with a negative gene sleeps: the first half of the population
    # then finishes last, and the result must still be in population order.
    if X[0, 0] < 0:
        time.sleep(0.4)
    return _wavy(X)


def _rastrigin(X):
    X = np.asarray(X, dtype=float)
    return list(10.0 * X.shape[1] + np.sum(X * X - 10.0 * np.cos(2 * np.pi * X), axis=1))


@pytest.fixture(scope="module")
def address():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        yield cluster.scheduler_address


@pytest.fixture(scope="module")
def dask_wavy(address):
    with evaluators.DaskEvaluator(_wavy, address) as ev:
        yield ev


@settings(max_examples=15, deadline=None)
@given(n=st.integers(0, 9), d=st.integers(1, 5), seed=st.integers(0, 2**32 - 1))
def test_dask_equals_serial_on_random_populations(dask_wavy, n, d, seed):
    X = np.random.default_rng(seed).uniform(-5, 5, (n, d))
    assert dask_wavy.slots() == 2
    got = dask_wavy(X)
    assert got.shape == (n,)
    assert got.tobytes() == np.array(_wavy(X), dtype=np.float64).tobytes()


def test_results_follow_population_order_not_completion_order(address):
    X = np.random.default_rng(7).uniform(0.5, 2.0, (6, 3))
    X[:3, 0] *= -1  # first chunk (rows 0-2) is the slow one
    with evaluators.DaskEvaluator(_slow_when_negative, address) as ev:
        t0 = time.perf_counter()
        got = ev(X)
        assert time.perf_counter() - t0 >= 0.4  # the slow chunk did run
    want = np.array(_wavy(X))
    assert got.tobytes() == want.tobytes()
    assert not np.array_equal(got, np.concatenate([want[3:], want[:3]]))


def test_tiny_optimisation_is_bit_identical(address):
    lo, hi = np.full(4, -5.12), np.full(4, 5.12)
    with evaluators.DaskEvaluator(_rastrigin, address) as ev:
        rd = optim.make("mabc", ev, lo, hi, budget=240, seed=11, sn=6).run()
    with evaluators.PoolEvaluator(_rastrigin, workers=1) as ev:
        rl = optim.make("mabc", ev, lo, hi, budget=240, seed=11, sn=6).run()
    assert rd.evaluations == rl.evaluations == 240
    assert rd.x.tobytes() == rl.x.tobytes() and rd.f == rl.f
    assert rd.history.tobytes() == rl.history.tobytes()


def test_real_tuning_fitness_on_the_cluster_equals_local(address):
    lo, hi = tuning.bounds("pid")
    X = lo + np.random.default_rng(3).random((3, lo.size)) * (hi - lo)
    with tuning.evaluator("pid", scheduler=address) as ev:
        assert isinstance(ev, tuning.DaskEvaluator)
        got = ev(X)
    with tuning.evaluator("pid", workers=1) as ev:
        want = ev(X)
    assert np.all(np.isfinite(want))
    assert got.tobytes() == want.tobytes()


def _body(path):
    return [ln for ln in path.read_text().splitlines() if not ln.startswith("#")]


def test_beearm_tune_with_scheduler_gives_the_local_result(address, tmp_path):
    from beearm import cli
    cfg = tmp_path / "tune.toml"
    cfg.write_text('[tune]\nkind = "pid"\nmethod = "abc"\nseed = 5\n[optimiser]\nsn = 2\n')
    common = ["tune", "--config", str(cfg), "--budget", "6"]
    assert cli.main(common + ["--scheduler", address, "--out", str(tmp_path / "d.toml")]) == 0
    assert cli.main(common + ["--workers", "1", "--out", str(tmp_path / "l.toml")]) == 0
    assert _body(tmp_path / "d.toml") == _body(tmp_path / "l.toml")
    best = [[r.split(",")[:3] for r in (tmp_path / f"{n}.log.csv").read_text().splitlines()[1:]] for n in "dl"]
    assert best[0] == best[1] and best[0][-1][1] == "6"


# -- error paths -------------------------------------------------------------------------

def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_refused_port_is_a_clear_error_at_once():
    addr = f"tcp://127.0.0.1:{_free_port()}"
    t0 = time.perf_counter()
    with pytest.raises(evaluators.SchedulerUnreachable, match="cannot reach a Dask scheduler at"):
        tuning.DaskEvaluator("pid", addr, connect_timeout=5)
    assert time.perf_counter() - t0 < 5


def test_silent_listener_times_out_instead_of_hanging():
    """Something accepts the TCP connection but never speaks Dask: the connect timeout fires."""
    with socket.socket() as srv:
        srv.bind(("127.0.0.1", 0))
        srv.listen(4)
        addr = f"tcp://127.0.0.1:{srv.getsockname()[1]}"
        t0 = time.perf_counter()
        with pytest.raises(evaluators.SchedulerUnreachable, match="within 1 s"):
            evaluators.DaskEvaluator(_wavy, addr, connect_timeout=1)
        assert time.perf_counter() - t0 < 8  # 1 s timeout plus distributed's own slack


@pytest.mark.parametrize("addr", ["bogus://127.0.0.1:1", "tcp://127.0.0.1:notaport", ""])
def test_malformed_address_is_a_value_error(addr):
    with pytest.raises(ValueError, match="address"):
        evaluators.DaskEvaluator(_wavy, addr)


def test_cli_reports_an_unreachable_scheduler(tmp_path, capsys, monkeypatch):
    from beearm import cli
    monkeypatch.setattr(evaluators, "CONNECT_TIMEOUT_S", 1.0)
    out = tmp_path / "x.toml"
    rc = cli.main(["tune", "--kind", "pid", "--budget", "4", "--scheduler", f"tcp://127.0.0.1:{_free_port()}",
                   "--out", str(out)])
    assert rc == 1
    assert "cannot reach a Dask scheduler" in capsys.readouterr().err
    assert not out.exists()
    rc = cli.main(["tune", "--kind", "pid", "--budget", "4", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"])
    assert rc == 1
    assert "exclude each other" in capsys.readouterr().err
