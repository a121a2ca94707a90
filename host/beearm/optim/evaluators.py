"""Batch evaluators for ``beearm.optim``: one population (n, D) in, (n,) objective values out.

An evaluator wraps a *row function* ``rows(X_chunk) -> list[float]`` (picklable: a
module-level function or a ``functools.partial`` of one) and spreads the rows of each
population over some executor:

  ``PoolEvaluator``  a local process pool (``workers=1``: in-process, no pool);
  ``DaskEvaluator``  the workers of a running Dask ``distributed`` scheduler
                     (``tcp://host:port``), for users with a cluster.

Both split X into at most one contiguous chunk per worker slot (``split``) and
concatenate the chunk results *in chunk order*, so the output row i is always the value
of population row i whatever order the workers finish in.  Since each row is evaluated
independently by the same deterministic code, the result is bit-identical to the serial
evaluation (and so is an optimiser run, which is reproducible to the bit for a seed):
chunking changes where a row runs, never what is computed.  That holds across machines
only if every worker runs the same beearm, numpy and native library build: a remote
worker must have beearm installed (the same commit) — Dask ships the call, not the code.

Failure: an unreachable scheduler raises ``SchedulerUnreachable`` (a ``ConnectionError``)
after ``connect_timeout`` seconds (default ``CONNECT_TIMEOUT_S`` = 10 s) instead of waiting; an exception in a
row function on a worker is re-raised here by ``distributed``.  ``distributed`` is an
optional dependency (extra ``cluster``); it is imported only when a DaskEvaluator is made.
"""

from __future__ import annotations

import os
import socket
import threading
from concurrent.futures import ProcessPoolExecutor
from functools import partial
from typing import Callable, Sequence

import numpy as np

Rows = Callable[[np.ndarray], Sequence[float]]

# Seconds to wait for a scheduler to answer; read at construction (a test lowers it).
CONNECT_TIMEOUT_S = 10.0
DEFAULT_PORT = 8786  # dask-scheduler's default


def _bounded(rows: Rows, X: np.ndarray, bound: np.ndarray):
    return rows(X, bound=bound)


def split(X: np.ndarray, slots: int) -> list[np.ndarray]:
    """X's rows as at most ``slots`` contiguous non-empty chunks, in order."""
    return [c for c in np.array_split(X, max(1, min(int(slots), len(X)))) if len(c)]


def _join(parts) -> np.ndarray:
    out: list[float] = []
    for r in parts:
        out += list(r)
    return np.array(out, dtype=np.float64)


class _Closing:
    def close(self) -> None:  # pragma: no cover - overridden
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class PoolEvaluator(_Closing):
    """Rows split over a local process pool (``workers`` processes; 1 = in-process).

    ``bounded``: the row function takes ``bound=`` (per-row early-termination bounds, see
    ``beearm.optim.base.Optimizer._evaluate``); a subclass whose row function does sets it.
    """

    bounded = False

    def __init__(self, rows: Rows, workers: int | None = None):
        self.rows = rows
        self.workers = max(1, int(workers or os.cpu_count() or 1))
        self.pool = ProcessPoolExecutor(self.workers) if self.workers > 1 else None

    def __call__(self, X: np.ndarray, bound: np.ndarray | None = None) -> np.ndarray:
        X = np.asarray(X, dtype=float)
        if bound is not None and not self.bounded:
            raise TypeError("this evaluator's row function takes no bound")
        if self.pool is None:
            r = self.rows(X) if bound is None else self.rows(X, bound=np.asarray(bound, float))
            return np.array(list(r), dtype=np.float64)
        if bound is None:
            return _join(self.pool.map(self.rows, split(X, self.workers)))
        return _join(self.pool.map(partial(_bounded, self.rows), split(X, self.workers),
                                   split(np.asarray(bound, float), self.workers)))

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown()
            self.pool = None


class SchedulerUnreachable(ConnectionError):
    """No Dask scheduler answered at the given address within the connect timeout."""


def _client(distributed, address: str, timeout: float):
    """distributed.Client(address), giving up after ``timeout`` s (plus a 2 s grace).

    The Client's own timeout covers the TCP connect but not a peer that accepts and then
    never completes the Dask handshake (measured: it waited forever), so the connection
    is made on a daemon thread and abandoned at the deadline.
    """
    box: dict = {}

    def connect():
        try:
            box["client"] = distributed.Client(address, timeout=timeout, set_as_default=False)
        except BaseException as exc:  # handed to the caller's thread
            box["error"] = exc

    th = threading.Thread(target=connect, name="beearm-dask-connect", daemon=True)
    th.start()
    th.join(timeout + 2.0)
    if "client" in box:
        return box["client"]
    exc = box.get("error")
    if exc is None or isinstance(exc, (OSError, TimeoutError)):
        # Listening but not a scheduler, or a transport that did not answer.
        why = f" ({type(exc).__name__}: {exc})" if exc is not None else ""
        raise SchedulerUnreachable(f"no Dask scheduler answered at {address!r} within {timeout:g} s{why}") from exc
    raise exc


class DaskEvaluator(_Closing):
    """Rows split over the workers of a Dask ``distributed`` scheduler at ``address``.

    ``address`` is a scheduler address (``tcp://host:port``) or an existing
    ``distributed.Client`` (then not closed here).  The chunk count is the cluster's
    total worker threads, re-read at every call (workers may join or leave).
    """

    def __init__(self, rows: Rows, address, connect_timeout: float | None = None):
        try:
            import distributed
            import distributed.comm
            import distributed.comm.registry
        except ImportError as exc:
            raise ImportError("the Dask backend needs the optional 'cluster' dependencies: "
                              "pip install 'beearm[cluster]' (or: pip install distributed)") from exc
        self.rows = rows
        connect_timeout = CONNECT_TIMEOUT_S if connect_timeout is None else float(connect_timeout)
        if isinstance(address, distributed.Client):
            self.client, self._own = address, False
            return
        if not isinstance(address, str) or not address.strip():
            raise ValueError(f"scheduler address must be a string like tcp://host:port, not {address!r}")
        try:
            scheme, loc = distributed.comm.parse_address(address)
            distributed.comm.registry.get_backend(scheme)  # unknown scheme -> ValueError
            if scheme == "tcp":
                host, port = distributed.comm.parse_host_port(loc, DEFAULT_PORT)
        except ValueError as exc:
            raise ValueError(f"bad Dask scheduler address {address!r}: {exc}") from exc
        if scheme == "tcp":
            # A plain TCP probe first: it fails at once on a refused port and within the
            # timeout on a silent host, without leaving a half-made Client behind (whose
            # finaliser would stall and complain at interpreter exit).
            try:
                socket.create_connection((host, port), timeout=connect_timeout).close()
            except OSError as exc:
                raise SchedulerUnreachable(
                    f"cannot reach a Dask scheduler at {address!r} within {connect_timeout:g} s "
                    f"({type(exc).__name__}: {exc})") from exc
        self.client = _client(distributed, address, connect_timeout)
        self._own = True

    def slots(self) -> int:
        return max(1, sum(self.client.nthreads().values()))

    bounded = False

    def __call__(self, X: np.ndarray, bound: np.ndarray | None = None) -> np.ndarray:
        X = np.asarray(X, dtype=float)
        if len(X) == 0:
            return np.zeros(0)
        if bound is not None and not self.bounded:
            raise TypeError("this evaluator's row function takes no bound")
        # pure=False: never reuse a result cached under the same arguments (an objective may
        # be stateful); the futures list is in chunk order and gather keeps that order.
        n = self.slots()
        if bound is None:
            futures = self.client.map(self.rows, split(X, n), pure=False)
        else:
            futures = self.client.map(partial(_bounded, self.rows), split(X, n),
                                      split(np.asarray(bound, float), n), pure=False)
        try:
            return _join(self.client.gather(futures))
        finally:
            for f in futures:
                f.release()

    def close(self) -> None:
        if getattr(self, "_own", False) and self.client is not None:
            self.client.close()
        self.client = None
