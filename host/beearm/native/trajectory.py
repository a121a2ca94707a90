"""The firmware's motion profiles (fw/src/trajectory.c) through ctypes: joint plans and
Cartesian paths computed by the C core, with the interfaces of ``beearm.arm.trajectory``
(rad, rad/s, rad/s², mm, s), for cross-checks and host tools that want the board's
own arithmetic.  The firmware's structs stay opaque (fw/host/traj_host.c sizes them and
reads them out), so no layout is written twice; tests/arm/test_trajectory.py checks the
results against the Python reference."""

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
# The firmware's structs stay opaque: buffers of bk_host_traj_sizeof() bytes, filled and
# read by the C core and the accessors of fw/host/traj_host.c, so no layout is copied here.

_D3, _D6, _D9, _D16 = _ct.c_double * 3, _ct.c_double * 6, _ct.c_double * 9, _ct.c_double * 16
_DP = _ct.POINTER(_ct.c_double)
_VP = _ct.c_void_p
_JOINT, _PATH, _PATH_IK = 0, 1, 2  # bk_host_traj_sizeof's selectors


def _clib():
    lib = native.library()
    if not getattr(lib, "_bk_traj_declared", False):
        I64P, IP = _ct.POINTER(_ct.c_int64), _ct.POINTER(_ct.c_int)
        lib.bk_host_traj_sizeof.argtypes = [_ct.c_int]
        lib.bk_host_traj_sizeof.restype = _ct.c_size_t
        lib.bk_traj_joint_plan.argtypes = [_VP, _DP, _DP, _DP, _DP, _ct.c_double, _ct.c_int]
        lib.bk_traj_joint_plan.restype = _ct.c_int
        lib.bk_traj_joint_eval.argtypes = [_VP, _ct.c_double, _DP, _DP, _DP]
        lib.bk_traj_joint_eval.restype = None
        lib.bk_path_line_init.argtypes = [_VP, _DP, _DP, _DP, _ct.c_double, _ct.c_double, _ct.c_double]
        lib.bk_path_line_init.restype = _ct.c_int
        lib.bk_host_circle_init.argtypes = [_VP, _DP, _ct.c_double, _ct.c_int, _DP, _DP, _DP, _ct.c_double,
                                            _ct.c_double, _ct.c_double, _ct.c_double, _ct.c_double, _ct.c_int,
                                            _DP, _ct.c_double]
        lib.bk_host_circle_init.restype = _ct.c_int
        lib.bk_path_eval.argtypes = [_VP, _ct.c_double, _DP]
        lib.bk_path_eval.restype = _ct.c_int
        lib.bk_path_ik_init.argtypes = [_VP, _VP, _DP, _DP, _DP, _ct.c_double]
        lib.bk_path_ik_init.restype = _ct.c_int
        lib.bk_path_ik_next.argtypes = [_VP, _DP, _DP, _DP, _DP]
        lib.bk_path_ik_next.restype = _ct.c_int
        lib.bk_path_ik_check.argtypes = [_VP, _DP, _DP, _DP, _ct.c_double, I64P, IP]
        lib.bk_path_ik_check.restype = _ct.c_int
        for name in ("bk_host_joint_info", "bk_host_path_info"):
            getattr(lib, name).argtypes = [_VP, _DP, _DP, I64P]
            getattr(lib, name).restype = None
        lib.bk_host_path_ik_error.argtypes = [_VP, I64P, IP, IP]
        lib.bk_host_path_ik_error.restype = None
        lib._bk_traj_declared = True
    return lib


def _opaque(lib, which: int) -> _ct.Array:
    return _ct.create_string_buffer(lib.bk_host_traj_sizeof(which))


def _info(lib, fn: str, raw) -> tuple[float, float, int]:
    """(duration s, sample period s, periods) of a joint plan or a path."""
    T, ts, n = _ct.c_double(), _ct.c_double(), _ct.c_int64()
    getattr(lib, fn)(raw, _ct.byref(T), _ct.byref(ts), _ct.byref(n))
    return T.value, ts.value, n.value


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
        self.raw = _opaque(self._lib, _JOINT)
        rc = self._lib.bk_traj_joint_plan(
            self.raw, _carr(_D6, q0), _carr(_D6, q1), _carr(_D6, vmax), _carr(_D6, amax),
            0.0 if ts is None else float(ts), int(sync),
        )
        self.rc = rc
        _raise_code(rc, "bk_traj_joint_plan")

    @property
    def duration(self) -> float:
        return _info(self._lib, "bk_host_joint_info", self.raw)[0]

    @property
    def n_periods(self) -> int:
        return _info(self._lib, "bk_host_joint_info", self.raw)[2]

    def eval(self, t):
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        q, qd, qdd = (np.empty((len(ts), 6)) for _ in range(3))
        a, b, c = _D6(), _D6(), _D6()
        for k, tk in enumerate(ts):
            self._lib.bk_traj_joint_eval(self.raw, float(tk), a, b, c)
            q[k], qd[k], qdd[k] = a, b, c
        return (q[0], qd[0], qdd[0]) if np.ndim(t) == 0 else (q, qd, qdd)


class CPath:
    """A path built by the C core (bk_path_line_init / bk_path_circle_init)."""

    def __init__(self, raw: _ct.Array):
        self._lib = _clib()
        self.raw = raw

    @classmethod
    def line(cls, p0, p1, orientation, speed, accel, ts: float | None = 1e-3) -> "CPath":
        lib = _clib()
        raw = _opaque(lib, _PATH)
        R = np.asarray(orientation, dtype=float)
        R = R[:3, :3] if R.shape == (4, 4) else R
        rc = lib.bk_path_line_init(raw, _carr(_D3, p0), _carr(_D3, p1), _carr(_D9, R), float(speed),
                                   float(accel), 0.0 if ts is None else float(ts))
        _raise_code(rc, "bk_path_line_init")
        return cls(raw)

    @classmethod
    def circle(cls, centre, radius, orientation, *, normal=None, axes=None, period=None, speed=None, accel,
               turns=1.0, phase=0.0, rotate=False, ts: float | None = 1e-3) -> "CPath":
        R = np.asarray(orientation, dtype=float)
        R = R[:3, :3] if R.shape == (4, 4) else R
        lib = _clib()
        raw = _opaque(lib, _PATH)
        rc = lib.bk_host_circle_init(
            raw, _carr(_D3, centre), float(radius), int(axes is not None),
            _carr(_D3, normal if normal is not None else np.zeros(3)),
            _carr(_D3, axes[0] if axes is not None else np.zeros(3)),
            _carr(_D3, axes[1] if axes is not None else np.zeros(3)),
            0.0 if period is None else float(period), 0.0 if speed is None else float(speed),
            float(accel), float(turns), float(phase), int(bool(rotate)), _carr(_D9, R),
            0.0 if ts is None else float(ts))
        _raise_code(rc, "bk_path_circle_init")
        return cls(raw)

    @property
    def duration(self) -> float:
        return _info(self._lib, "bk_host_path_info", self.raw)[0]

    @property
    def ts(self) -> float:
        return _info(self._lib, "bk_host_path_info", self.raw)[1]

    @property
    def n_periods(self) -> int:
        return _info(self._lib, "bk_host_path_info", self.raw)[2]

    def pose(self, t):
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.empty((len(ts), 4, 4))
        buf = _D16()
        for k, tk in enumerate(ts):
            _raise_code(self._lib.bk_path_eval(self.raw, float(tk), buf), "bk_path_eval")
            out[k] = np.frombuffer(buf, dtype=float).reshape(4, 4)
        return out[0] if np.ndim(t) == 0 else out


_SAMPLE_ERRORS = {CODE["EIK"]: PathUnreachable, CODE["EJUMP"]: JointJump, CODE["EVEL"]: JointLimitExceeded,
                  CODE["EACC"]: JointLimitExceeded}


def c_path_to_joints(path: CPath, seed, vmax, amax, jump_max: float = JUMP_MAX) -> Samples:
    """The C streamer (bk_path_ik_init/next) over the whole path; errors as path_to_joints."""
    lib = path._lib
    st = _opaque(lib, _PATH_IK)  # holds a pointer to path.raw, which outlives it here
    args = (_carr(_D6, seed), _carr(_D6, vmax), _carr(_D6, amax), float(jump_max))
    rc = lib.bk_path_ik_init(st, path.raw, *args)
    K = path.n_periods + 1
    t, q, qd, qdd = np.empty(K), np.empty((K, 6)), np.empty((K, 6)), np.empty((K, 6))
    tk, a, b, c = _ct.c_double(), _D6(), _D6(), _D6()
    k = 0
    while rc == 0:
        rc = lib.bk_path_ik_next(st, _ct.byref(tk), a, b, c)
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
        err_index, err_joint, ik_status = _ct.c_int64(), _ct.c_int(), _ct.c_int()
        lib.bk_host_path_ik_error(st, _ct.byref(err_index), _ct.byref(err_joint), _ct.byref(ik_status))
        idx = int(err_index.value)
        raise cls(f"C core: {ERROR_CODES[next(n for n, (v, _) in ERROR_CODES.items() if v == rc)][1]}"
                  + (f" (IK status {ik_status.value})" if rc == CODE["EIK"] else ""),
                  rc, idx, idx * path.ts, None if err_joint.value < 0 else int(err_joint.value))
    assert k == K, (k, K)
    return Samples(t, q, qd, qdd)


def c_path_check(path: CPath, seed, vmax, amax, jump_max: float = JUMP_MAX) -> tuple[int, int, int]:
    """bk_path_ik_check: (code, first failing sample index or −1, joint or −1)."""
    idx, joint = _ct.c_int64(), _ct.c_int()
    rc = path._lib.bk_path_ik_check(path.raw, _carr(_D6, seed), _carr(_D6, vmax), _carr(_D6, amax),
                                    float(jump_max), _ct.byref(idx), _ct.byref(joint))
    return rc, idx.value, joint.value


