"""The firmware's kinematics (fw/src/kinematics.c) through ctypes: the API of
``beearm.arm.kinematics`` (rad, mm, 4×4 poses), raising the same exceptions — for
cross-checks of the C twin and for host tools that want the board's own arithmetic."""

from __future__ import annotations

import ctypes

import numpy as np

from beearm import native
from beearm.arm.kinematics import MAX_SOLUTIONS, N_JOINTS, BadArgument, error_for_code

_C_READY = False


def _clib():
    """libbeearm with the kinematics prototypes declared (built on first use)."""
    global _C_READY


    lib = native.library()
    if not _C_READY:
        dp = ctypes.POINTER(ctypes.c_double)
        ip = ctypes.POINTER(ctypes.c_int)
        lib.bk_fk.argtypes = [dp, dp]
        lib.bk_fk.restype = ctypes.c_int
        lib.bk_ik.argtypes = [dp, dp, dp, ctypes.c_int]
        lib.bk_ik.restype = ctypes.c_int
        lib.bk_ik_nearest.argtypes = [dp, dp, dp]
        lib.bk_ik_nearest.restype = ctypes.c_int
        lib.bk_ik_nearest_batch.argtypes = [ctypes.c_int, dp, dp, dp, ip]
        lib.bk_ik_nearest_batch.restype = ctypes.c_int
        lib.bk_within_limits.argtypes = [dp]
        lib.bk_within_limits.restype = ctypes.c_int
        lib.bk_strerror.argtypes = [ctypes.c_int]
        lib.bk_strerror.restype = ctypes.c_char_p
        _C_READY = True
    return lib


def _dptr(a: np.ndarray):

    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def _c_raise(code: int):
    msg = _clib().bk_strerror(code).decode()
    raise error_for_code(code)(f"C solver: {msg} (status {code})")


def c_fk(q) -> np.ndarray:
    """bk_fk of one joint vector (rad) → 4×4 (mm)."""
    qa = np.ascontiguousarray(q, dtype=float)
    if qa.shape != (N_JOINTS,):
        raise BadArgument(f"q must have shape (6,), got {qa.shape}")
    T = np.zeros(16)
    rc = _clib().bk_fk(_dptr(qa), _dptr(T))
    if rc != 0:
        _c_raise(rc)
    return T.reshape(4, 4)


def c_ik(T, seed=None) -> list[np.ndarray]:
    """bk_ik: every in-limit solution nearest-first, raising the Python exceptions."""
    Ta = np.ascontiguousarray(T, dtype=float)
    if Ta.shape != (4, 4):
        raise BadArgument(f"T must be 4x4, got shape {Ta.shape}")
    sols = np.zeros((MAX_SOLUTIONS, N_JOINTS))
    if seed is None:
        n = _clib().bk_ik(_dptr(Ta), None, _dptr(sols), MAX_SOLUTIONS)
    else:
        sa = np.ascontiguousarray(seed, dtype=float)
        if sa.shape != (N_JOINTS,):
            raise BadArgument(f"seed must have shape (6,), got {sa.shape}")
        n = _clib().bk_ik(_dptr(Ta), _dptr(sa), _dptr(sols), MAX_SOLUTIONS)
    if n < 0:
        _c_raise(n)
    return [sols[k].copy() for k in range(n)]


def c_ik_nearest(T, seed) -> np.ndarray:
    """bk_ik_nearest."""
    if seed is None:
        raise BadArgument("ik_nearest needs a seed (the current joint vector)")
    sols = c_ik(T, seed)
    return sols[0]


def c_ik_nearest_batch(Ts, seeds) -> tuple[np.ndarray, np.ndarray]:
    """bk_ik_nearest_batch over N poses (N, 4, 4) and seeds (N, 6) → (q (N, 6), status (N,))."""
    Ta = np.ascontiguousarray(Ts, dtype=float)
    Sa = np.ascontiguousarray(seeds, dtype=float)
    if Ta.ndim != 3 or Ta.shape[1:] != (4, 4) or Sa.shape != (Ta.shape[0], N_JOINTS):
        raise BadArgument(f"need poses (N, 4, 4) and seeds (N, 6), got {Ta.shape}, {Sa.shape}")

    n = Ta.shape[0]
    q = np.zeros((n, N_JOINTS))
    status = np.zeros(n, dtype=np.intc)
    rc = _clib().bk_ik_nearest_batch(
        n, _dptr(Ta), _dptr(Sa), _dptr(q), status.ctypes.data_as(ctypes.POINTER(ctypes.c_int))
    )
    if rc < 0:
        _c_raise(rc)
    return q, status


# ---------------------------------------------------------------------------------------
