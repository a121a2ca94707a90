"""The firmware's motion profiles (fw/src/trajectory.c) through ctypes: joint plans and
Cartesian paths computed by the C core, with the interfaces of ``beearm.arm.trajectory``
(rad, rad/s, rad/s², mm, s), for cross-checks and host tools that want the board's
own arithmetic.  The ctypes structures mirror fw/include/beearm/trajectory.h; field
order and types must match the header (tests/arm/test_trajectory.py checks sizes and
results against the Python reference)."""

from __future__ import annotations

import ctypes as _ct

import numpy as np

from beearm import native
from beearm.arm.trajectory import (
    CODE,
    ERROR_CODES,
    JUMP_MAX,
    SYNC_TIME,
    JointJump,
    JointLimitExceeded,
    PathUnreachable,
    Samples,
    TrajectoryError,
)

# ------------------------------------------------------- the C core through ctypes
# Mirrors of fw/include/beearm/trajectory.h, for cross-checks and host tools that want
# the firmware's own arithmetic.  Field order and types must match the header.

_D3, _D6, _D9, _D16 = _ct.c_double * 3, _ct.c_double * 6, _ct.c_double * 9, _ct.c_double * 16


class _CJoint(_ct.Structure):
    _fields_ = [("n", _ct.c_int), ("sync", _ct.c_int)] + [
        (name, _D6) for name in ("q0", "q1", "sgn", "dist", "acc", "vc", "ta")
    ] + [("T", _ct.c_double), ("ts", _ct.c_double), ("n_periods", _ct.c_int64)]


class _CPath(_ct.Structure):
    _fields_ = [
        ("kind", _ct.c_int), ("prof", _CJoint), ("R", _D9),
        ("p0", _D3), ("p1", _D3), ("length", _ct.c_double),
        ("centre", _D3), ("u", _D3), ("v", _D3), ("normal", _D3),
        ("radius", _ct.c_double), ("phase", _ct.c_double), ("omega", _ct.c_double),
        ("alpha", _ct.c_double), ("turns", _ct.c_double), ("rotate", _ct.c_int),
    ]


class _CCircleSpec(_ct.Structure):
    _fields_ = [
        ("centre", _D3), ("radius", _ct.c_double), ("by_axes", _ct.c_int), ("normal", _D3),
        ("axis_u", _D3), ("axis_v", _D3), ("period", _ct.c_double), ("speed", _ct.c_double),
        ("accel", _ct.c_double), ("turns", _ct.c_double), ("phase", _ct.c_double),
        ("rotate", _ct.c_int), ("R", _D9), ("ts", _ct.c_double),
    ]


class _CPathIK(_ct.Structure):
    _fields_ = [
        ("path", _ct.POINTER(_CPath)), ("vmax", _D6), ("amax", _D6), ("jump_max", _ct.c_double),
        ("ts", _ct.c_double), ("n_samples", _ct.c_int64), ("next", _ct.c_int64), ("solved", _ct.c_int64),
        ("q", _D6 * 3), ("status", _ct.c_int), ("err_index", _ct.c_int64), ("err_joint", _ct.c_int),
        ("ik_status", _ct.c_int),
    ]


_DP = _ct.POINTER(_ct.c_double)


def _clib():

    lib = native.library()
    if not getattr(lib, "_bk_traj_declared", False):
        lib.bk_traj_joint_plan.argtypes = [_ct.POINTER(_CJoint), _DP, _DP, _DP, _DP, _ct.c_double, _ct.c_int]
        lib.bk_traj_joint_plan.restype = _ct.c_int
        lib.bk_traj_joint_eval.argtypes = [_ct.POINTER(_CJoint), _ct.c_double, _DP, _DP, _DP]
        lib.bk_traj_joint_eval.restype = None
        lib.bk_path_line_init.argtypes = [_ct.POINTER(_CPath), _DP, _DP, _DP, _ct.c_double, _ct.c_double,
                                          _ct.c_double]
        lib.bk_path_line_init.restype = _ct.c_int
        lib.bk_path_circle_init.argtypes = [_ct.POINTER(_CPath), _ct.POINTER(_CCircleSpec)]
        lib.bk_path_circle_init.restype = _ct.c_int
        lib.bk_path_eval.argtypes = [_ct.POINTER(_CPath), _ct.c_double, _DP]
        lib.bk_path_eval.restype = _ct.c_int
        lib.bk_path_ik_init.argtypes = [_ct.POINTER(_CPathIK), _ct.POINTER(_CPath), _DP, _DP, _DP, _ct.c_double]
        lib.bk_path_ik_init.restype = _ct.c_int
        lib.bk_path_ik_next.argtypes = [_ct.POINTER(_CPathIK), _DP, _DP, _DP, _DP]
        lib.bk_path_ik_next.restype = _ct.c_int
        lib.bk_path_ik_check.argtypes = [_ct.POINTER(_CPath), _DP, _DP, _DP, _ct.c_double,
                                         _ct.POINTER(_ct.c_int64), _ct.POINTER(_ct.c_int)]
        lib.bk_path_ik_check.restype = _ct.c_int
        lib._bk_traj_declared = True
    return lib


def _carr(ctype, values) -> _ct.Array:
    return ctype(*[float(x) for x in np.asarray(values, dtype=float).ravel()])


def _raise_code(rc: int, what: str) -> None:
    if rc != 0:
        name = next((k for k, (num, _) in ERROR_CODES.items() if num == rc), str(rc))
        raise TrajectoryError(f"C core {what}: BK_TRAJ_{name} ({ERROR_CODES.get(name, ('', '?'))[1]})", rc)


class CJointPlan:
    """A plan made by the C core's bk_traj_joint_plan (same interface as JointProfile.eval)."""

    def __init__(self, q0, q1, vmax, amax, ts: float | None = 1e-3, sync: int = SYNC_TIME):
        self._lib = _clib()
        self.raw = _CJoint()
        rc = self._lib.bk_traj_joint_plan(
            _ct.byref(self.raw), _carr(_D6, q0), _carr(_D6, q1), _carr(_D6, vmax), _carr(_D6, amax),
            0.0 if ts is None else float(ts), int(sync),
        )
        self.rc = rc
        _raise_code(rc, "bk_traj_joint_plan")

    @property
    def duration(self) -> float:
        return self.raw.T

    @property
    def n_periods(self) -> int:
        return self.raw.n_periods

    def eval(self, t):
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        q, qd, qdd = (np.empty((len(ts), 6)) for _ in range(3))
        a, b, c = _D6(), _D6(), _D6()
        for k, tk in enumerate(ts):
            self._lib.bk_traj_joint_eval(_ct.byref(self.raw), float(tk), a, b, c)
            q[k], qd[k], qdd[k] = a, b, c
        return (q[0], qd[0], qdd[0]) if np.ndim(t) == 0 else (q, qd, qdd)


class CPath:
    """A path built by the C core (bk_path_line_init / bk_path_circle_init)."""

    def __init__(self, raw: _CPath):
        self._lib = _clib()
        self.raw = raw

    @classmethod
    def line(cls, p0, p1, orientation, speed, accel, ts: float | None = 1e-3) -> "CPath":
        raw, lib = _CPath(), _clib()
        R = np.asarray(orientation, dtype=float)
        R = R[:3, :3] if R.shape == (4, 4) else R
        rc = lib.bk_path_line_init(_ct.byref(raw), _carr(_D3, p0), _carr(_D3, p1), _carr(_D9, R), float(speed),
                                   float(accel), 0.0 if ts is None else float(ts))
        _raise_code(rc, "bk_path_line_init")
        return cls(raw)

    @classmethod
    def circle(cls, centre, radius, orientation, *, normal=None, axes=None, period=None, speed=None, accel,
               turns=1.0, phase=0.0, rotate=False, ts: float | None = 1e-3) -> "CPath":
        R = np.asarray(orientation, dtype=float)
        R = R[:3, :3] if R.shape == (4, 4) else R
        spec = _CCircleSpec(
            centre=_carr(_D3, centre), radius=float(radius), by_axes=int(axes is not None),
            normal=_carr(_D3, normal if normal is not None else np.zeros(3)),
            axis_u=_carr(_D3, axes[0] if axes is not None else np.zeros(3)),
            axis_v=_carr(_D3, axes[1] if axes is not None else np.zeros(3)),
            period=0.0 if period is None else float(period), speed=0.0 if speed is None else float(speed),
            accel=float(accel), turns=float(turns), phase=float(phase), rotate=int(bool(rotate)),
            R=_carr(_D9, R), ts=0.0 if ts is None else float(ts),
        )
        raw, lib = _CPath(), _clib()
        _raise_code(lib.bk_path_circle_init(_ct.byref(raw), _ct.byref(spec)), "bk_path_circle_init")
        return cls(raw)

    @property
    def duration(self) -> float:
        return self.raw.prof.T

    @property
    def n_periods(self) -> int:
        return self.raw.prof.n_periods

    def pose(self, t):
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.empty((len(ts), 4, 4))
        buf = _D16()
        for k, tk in enumerate(ts):
            _raise_code(self._lib.bk_path_eval(_ct.byref(self.raw), float(tk), buf), "bk_path_eval")
            out[k] = np.frombuffer(buf, dtype=float).reshape(4, 4)
        return out[0] if np.ndim(t) == 0 else out


_SAMPLE_ERRORS = {CODE["EIK"]: PathUnreachable, CODE["EJUMP"]: JointJump, CODE["EVEL"]: JointLimitExceeded,
                  CODE["EACC"]: JointLimitExceeded}


def c_path_to_joints(path: CPath, seed, vmax, amax, jump_max: float = JUMP_MAX) -> Samples:
    """The C streamer (bk_path_ik_init/next) over the whole path; errors as path_to_joints."""
    lib = path._lib
    st = _CPathIK()
    args = (_carr(_D6, seed), _carr(_D6, vmax), _carr(_D6, amax), float(jump_max))
    rc = lib.bk_path_ik_init(_ct.byref(st), _ct.byref(path.raw), *args)
    K = path.n_periods + 1
    t, q, qd, qdd = np.empty(K), np.empty((K, 6)), np.empty((K, 6)), np.empty((K, 6))
    tk, a, b, c = _ct.c_double(), _D6(), _D6(), _D6()
    k = 0
    while rc == 0:
        rc = lib.bk_path_ik_next(_ct.byref(st), _ct.byref(tk), a, b, c)
        if rc == 1:
            t[k], q[k], qd[k], qdd[k] = tk.value, a, b, c
            k += 1
            rc = 0
        elif rc == 0:
            break
    if rc < 0:
        cls = _SAMPLE_ERRORS.get(rc)
        if cls is None:
            _raise_code(rc, "bk_path_ik")
        idx = int(st.err_index)
        raise cls(f"C core: {ERROR_CODES[next(n for n, (v, _) in ERROR_CODES.items() if v == rc)][1]}"
                  + (f" (IK status {st.ik_status})" if rc == CODE["EIK"] else ""),
                  rc, idx, idx * path.raw.prof.ts, None if st.err_joint < 0 else int(st.err_joint))
    assert k == K, (k, K)
    return Samples(t, q, qd, qdd)


def c_path_check(path: CPath, seed, vmax, amax, jump_max: float = JUMP_MAX) -> tuple[int, int, int]:
    """bk_path_ik_check: (code, first failing sample index or −1, joint or −1)."""
    idx, joint = _ct.c_int64(), _ct.c_int()
    rc = path._lib.bk_path_ik_check(_ct.byref(path.raw), _carr(_D6, seed), _carr(_D6, vmax), _carr(_D6, amax),
                                    float(jump_max), _ct.byref(idx), _ct.byref(joint))
    return rc, idx.value, joint.value


