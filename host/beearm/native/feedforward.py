"""ctypes binding of the firmware's feedforward (fw/src/feedforward.c, host glue
fw/host/ff_host.c): the regressor, the gravity torque, the double duty and its
quantisation, and the tick's bk_ff_step on a parsed table (``NativeCtrl.table``).
The numpy twins are :mod:`beearm.arm.gravity` and :mod:`beearm.control.feedforward`."""

from __future__ import annotations

import ctypes as C
from functools import lru_cache

import numpy as np

from beearm.arm.dh import N_JOINTS
from beearm.native.ctrl import lib as ctrl_lib

D, I32, SZ, VP = C.c_double, C.c_int32, C.c_size_t, C.c_void_p
P = C.POINTER


@lru_cache(maxsize=None)
def lib() -> C.CDLL:
    L = ctrl_lib()
    L.bk_ff_regressor_run.argtypes = [SZ, P(D), P(D)]
    L.bk_ff_gravity_run.argtypes = [SZ, P(D), P(D), P(D)]
    L.bk_ff_quantise_run.argtypes = [SZ, P(D), P(I32)]
    L.bk_table_ff_run.argtypes = [VP, SZ, P(I32), P(I32), P(I32), P(I32)]
    L.bk_table_ff_duty_run.argtypes = [VP, SZ, P(D), P(D), P(D), P(D)]
    L.bk_table_ff_on.argtypes = [VP]
    L.bk_table_ff_on.restype = I32
    for f in ("bk_ff_regressor_run", "bk_ff_gravity_run", "bk_ff_quantise_run", "bk_table_ff_run",
              "bk_table_ff_duty_run"):
        getattr(L, f).restype = None
    return L


def _rows(a, dtype) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=dtype)
    return a.reshape(-1, N_JOINTS)


def _p(a, t):
    return a.ctypes.data_as(P(t))


def regressor(q) -> np.ndarray:
    """Y_g for each row of q (n, 6) → (n, 6, 24)."""
    q = _rows(q, np.float64)
    Y = np.zeros((q.shape[0], N_JOINTS, 4 * N_JOINTS))
    lib().bk_ff_regressor_run(q.shape[0], _p(q, D), _p(Y, D))
    return Y


def gravity(q, theta) -> np.ndarray:
    q = _rows(q, np.float64)
    th = np.ascontiguousarray(theta, dtype=np.float64).reshape(4 * N_JOINTS)
    g = np.zeros_like(q)
    lib().bk_ff_gravity_run(q.shape[0], _p(th, D), _p(q, D), _p(g, D))
    return g


def quantise(u) -> np.ndarray:
    u = np.ascontiguousarray(u, dtype=np.float64).reshape(-1)
    out = np.zeros(u.shape, np.int32)
    lib().bk_ff_quantise_run(u.size, _p(u, D), _p(out, I32))
    return out.astype(np.int64)


def table_on(ctrl) -> bool:
    """Does the parsed table of a ``NativeCtrl`` have feedforward (bk_table_t.ff_on)?"""
    return bool(lib().bk_table_ff_on(ctrl.table))


def table_duty(ctrl, q, qd, qdd) -> np.ndarray:
    """bk_ff_duty (double) on a NativeCtrl's table, rows of (q, q̇, q̈) → (n, 6)."""
    q, qd, qdd = (_rows(a, np.float64) for a in (q, qd, qdd))
    u = np.zeros_like(q)
    lib().bk_table_ff_duty_run(ctrl.table, q.shape[0], _p(q, D), _p(qd, D), _p(qdd, D), _p(u, D))
    return u


def table_step(ctrl, q16, qd16, qdd16) -> np.ndarray:
    """bk_ff_step on a NativeCtrl's table, as the runtime: rows of Q16.16 set-points →
    (n, 6) Q16.16 duties (zero if the table has no feedforward)."""
    q, qd, qdd = (_rows(a, np.int32) for a in (q16, qd16, qdd16))
    u = np.zeros_like(q)
    lib().bk_table_ff_run(ctrl.table, q.shape[0], _p(q, I32), _p(qd, I32), _p(qdd, I32), _p(u, I32))
    return u.astype(np.int64)
