"""Motion profiles: synchronised trapezoidal joint moves and Cartesian line/circle paths.

This is the Python reference of ``fw/src/trajectory.c``; both evaluate the same formulas
in the same order in IEEE double, and tests hold them to ≤ 1e-12 on shared random
vectors.  Units: joint positions rad, velocities rad/s, accelerations rad/s²; Cartesian
positions mm, speeds mm/s, accelerations mm/s²; time s.  Poses are 4×4 homogeneous
transforms (row-major in C), as ``beearm.arm.kinematics``.

Trapezoid (one axis, distance D ≥ 0, acceleration a, cruise velocity v_c, ramp t_a, total T):
    x(t) = ½·a·t²                     0   ≤ t < t_a
         = v_c·(t − t_a/2)            t_a ≤ t ≤ T − t_a
         = D − ½·a·(T − t)²           T − t_a < t ≤ T
    with v_c = a·t_a and D = v_c·(T − t_a).  Minimum time under |v| ≤ v_max, |a| ≤ a_max:
    T = D/v_max + v_max/a_max when D ≥ v_max²/a_max (a cruise phase), else T = 2·√(D/a_max)
    (triangular: v_max is never reached).  Stretched to a longer T with the same a:
    v_c = 2D / (T + √(T² − 4D/a))  (the cancellation-free root of v_c² − a·T·v_c + a·D = 0),
    which is ≤ the axis's v_max whenever T ≥ its own minimum time T_i; the discriminant is
    summed as (T − T_i)(T + T_i) + (T_i² − 4D/a), the last term (D/v − v/a)² or 0, so it has
    no cancellation (a triangular axis refitted to its own T stays exactly triangular).

Synchronisation of N axes (all start at t = 0 and arrive at t = T together):
  * SYNC_TIME (default): T = max over axes of each axis's minimum time (the slowest axis
    sets it); every other axis keeps its own a_max and cruises slower (v_c from the root
    above).  Time-optimal; the joint-space path is not a straight line.
  * SYNC_PHASE: every axis follows the same normalised profile s(t) ∈ [0, 1], q = q0 + s·Δq,
    so the joint-space path is a straight line and all axes share t_a.  T is the minimum
    time of s under the tightest normalised limits (max D_i/v_i and max D_i/a_i over the
    axes), which is ≥ the SYNC_TIME duration, with equality when one axis binds both.
  With a sample period ts, T is rounded up to a whole number of periods, so the last
    sample lands exactly on the target, and the profiles are refitted to that T (which can
    only lower velocities and, in SYNC_PHASE, accelerations).  At t ≥ T eval returns q1
    exactly; at t ≤ 0, q0.

Cartesian paths (sampled at the control rate, converted to joints by closed-form IK):
  * Line p0 → p1 at constant orientation, arc length s(t) a trapezoid in mm.
  * Circle p(φ) = c + r·(cos φ·u + sin φ·v), plane by normal n (u, v chosen as documented
    in ``_plane_from_normal``) or by two axes (Gram–Schmidt), φ = φ0 + s(t) with s a
    trapezoid in rad: cruise ω = 2π/period (or speed/r), ramp α = a_t/r.  The smooth start
    is the profile timing: the tool starts at rest *on* the circle at φ0, ramps up, cruises,
    ramps down to rest (centripetal accel r·ω² is not limited by the profile; the joint
    acceleration check catches what the arm cannot do).  Orientation constant, or with
    ``rotate=True`` turned about n by s(t) (Rodrigues).
  Joint conversion seeds each sample's IK with the previous solution (branch continuity)
  and checks every sample: IK failure → PathUnreachable(index, t); |Δq| > jump_max
  (default JUMP_MAX = 0.1 rad per sample, 100 rad/s at 1 kHz) and > v_max·ts → JointJump
  (a branch switch or singular flip; either way also too fast, the label names the cause);
  backward difference |Δq|/ts > v_max, or second difference |q[k+1] − 2q[k] + q[k−1]|/ts²
  > a_max (slack LIMIT_RTOL relative, ACC_ATOL absolute) → JointLimitExceeded.  A
  difference is a window average of the true derivative, so it never exceeds a limit the
  smooth trajectory respects.  The reported qd, qdd are central differences (the path is
  at rest before 0 and after T).  Either the whole path converts or an exception names the
  first bad sample.  ``approach`` plans the joint move from the current joints to the
  path's first IK solution (SYNC_PHASE), so a path always starts from rest where the arm is.

The C core's twins are reachable through ctypes in ``beearm.native.trajectory`` (CJointPlan, CPath,
c_path_to_joints, c_path_check) for cross-checks; docs/trajectory.md has the full text.

Limits: v_max, a_max finite and > 0; positions finite; ts 0 (continuous) or in
[TS_MIN, TS_MAX]; durations ≤ T_MAX.  Bad input raises a TrajectoryError (a ValueError)
with its C error code in ``.code``.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field

import numpy as np

from beearm.arm import kinematics

# ---- constants shared with the C core (generated into fw/include/beearm/gen/traj.h) ----
TS_MIN = 1e-4  # s: 10 kHz, the fastest control rate beearm supports
TS_MAX = 0.1  # s: slower than 10 Hz is not a control loop
T_MAX = 1e6  # s: longest plan; keeps sample counts well inside int64
JUMP_MAX = 0.1  # rad per sample: larger is a branch switch / singular flip
LIMIT_RTOL = 1e-9  # relative slack on v/a checks (rounding of differences)
ACC_ATOL = 1e-3  # rad/s² absolute slack on a checks: IK rounding (≲1e-12 rad) / ts² at 10 kHz
TWO_PI = 6.283185307179586  # math.tau, spelled out so C uses the same double
ORTHO_TOL = 1e-9  # |RᵀR − I| and |det R − 1| accepted for orientations
SYNC_TIME, SYNC_PHASE = 0, 1

ERROR_CODES: dict[str, tuple[int, str]] = {
    "OK": (0, "success"),
    "ENULL": (-1, "null pointer argument"),
    "ELIMIT": (-2, "v_max/a_max/speed/accel not finite and > 0"),
    "EPOS": (-3, "position not finite (or move too large)"),
    "ETS": (-4, "sample period not 0 and not in [TS_MIN, TS_MAX]"),
    "ERANGE": (-5, "duration longer than T_MAX"),
    "EGEOM": (-6, "bad path geometry (radius, plane, orientation, turns, mode)"),
    "EIK": (-7, "IK found no solution for a path sample"),
    "EJUMP": (-8, "a joint jumped more than jump_max between samples"),
    "EVEL": (-9, "a joint exceeded its velocity limit"),
    "EACC": (-10, "a joint exceeded its acceleration limit"),
}
CODE = {name: num for name, (num, _) in ERROR_CODES.items()}


class TrajectoryError(ValueError):
    """Bad plan or path input; ``code`` is the matching C error code."""

    code = CODE["ELIMIT"]

    def __init__(self, msg: str, code: int | None = None):
        super().__init__(msg)
        if code is not None:
            self.code = code


class SampleError(TrajectoryError):
    """A path sample failed; ``index`` and ``t`` name it, ``joint`` (0-based) if one did."""

    def __init__(self, msg: str, code: int, index: int, t: float, joint: int | None = None):
        where = f"sample {index} (t = {t:.6f} s)" + ("" if joint is None else f", joint {joint + 1}")
        super().__init__(f"{where}: {msg}", code)
        self.index, self.t, self.joint = index, t, joint


class PathUnreachable(SampleError):
    pass


class JointJump(SampleError):
    pass


class JointLimitExceeded(SampleError):
    pass


# ------------------------------------------------------------------------------ checks
def _check_ts(ts: float | None) -> float:
    if ts is None:
        return 0.0
    ts = float(ts)
    if ts == 0.0:
        return 0.0
    if not (TS_MIN <= ts <= TS_MAX):  # also rejects NaN
        raise TrajectoryError(f"sample period ts = {ts!r} s not in [{TS_MIN}, {TS_MAX}] (or None)", CODE["ETS"])
    return ts


def _check_limits(name: str, x) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    bad = ~(np.isfinite(arr) & (arr > 0))
    if bad.any():
        raise TrajectoryError(f"{name} must be finite and > 0, got {arr.tolist()}", CODE["ELIMIT"])
    return arr


def _check_positions(name: str, x, n: int | None = None) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
        raise TrajectoryError(f"{name} must be a vector of {n or 'N'} values, got shape {arr.shape}", CODE["EPOS"])
    if not np.isfinite(arr).all():
        raise TrajectoryError(f"{name} must be finite, got {arr.tolist()}", CODE["EPOS"])
    return arr


def _quantise(T: float, ts: float) -> tuple[float, int]:
    """Round T up to whole sample periods (n·ts); the 1e-9 keeps an exact multiple exact.

    A nonzero move takes at least one period, so eval(0) is still q0.
    """
    if T > T_MAX:
        raise TrajectoryError(f"duration {T:.6g} s exceeds T_MAX = {T_MAX:g} s", CODE["ERANGE"])
    if ts == 0.0:
        return T, 0
    n = math.ceil(T / ts - 1e-9)
    n = max(n, 1 if T > 0.0 else 0)  # a move, however tiny, takes at least one period
    return n * ts, n


# ------------------------------------------------------------------ trapezoid, one axis
def _min_time(D: float, v: float, a: float) -> tuple[float, float]:
    """(minimum time T_i, T_i² − 4D/a) of one axis; the second is (D/v − v/a)² or 0."""
    r, s = D / v, v / a
    if r >= s:  # D ≥ v²/a without overflow: reaches v_max
        return r + s, (r - s) * (r - s)
    return 2.0 * math.sqrt(D / a), 0.0


def _cruise(D: float, T: float, Ti: float, ex: float) -> float:
    """Cruise velocity of a trapezoid of distance D stretched from T_i to T ≥ T_i.

    T² − 4D/a is summed as (T − T_i)(T + T_i) + (T_i² − 4D/a): two non-negative terms, so
    a just-triangular axis gets no spurious cruise from cancellation under the root.
    """
    if D == 0.0 or T == 0.0:
        return 0.0
    return 2.0 * D / (T + math.sqrt((T - Ti) * (T + Ti) + ex))


@dataclass(frozen=True)
class _Axes:
    """Per-axis trapezoids sharing one duration: everything eval needs."""

    q0: np.ndarray
    q1: np.ndarray
    sgn: np.ndarray  # ±1 direction
    dist: np.ndarray  # D ≥ 0
    acc: np.ndarray  # acceleration used (≤ a_max)
    vc: np.ndarray  # cruise velocity (≤ v_max)
    ta: np.ndarray  # ramp time (≤ T/2)
    T: float

    def eval(self, t):
        """(x, xd, xdd) at time(s) t: shape (n,) for scalar t, (m, n) for an array."""
        if np.ndim(t) == 0:
            return self._eval_scalar(float(t))
        tt = np.atleast_1d(np.asarray(t, dtype=float))[:, None]
        a, vc, ta, D, T = self.acc, self.vc, self.ta, self.dist, self.T
        tau = T - tt
        ramp_up = tt < ta
        cruise = ~ramp_up & (tt <= T - ta)
        x = np.where(ramp_up, 0.5 * (a * tt) * tt, np.where(cruise, vc * (tt - 0.5 * ta), D - 0.5 * (a * tau) * tau))
        v = np.where(ramp_up, a * tt, np.where(cruise, vc, a * tau))
        ac = np.where(ramp_up, a, np.where(cruise, 0.0, -a))
        q = self.q0 + self.sgn * x
        qd = self.sgn * v
        qdd = self.sgn * ac
        before, after = ~(tt > 0.0), tt >= T  # NaN t counts as before the start (as in C)
        q = np.where(after, self.q1, np.where(before, self.q0, q))
        qd = np.where(after | before, 0.0, qd)
        qdd = np.where(after | before, 0.0, qdd)
        return q, qd, qdd

    def _eval_scalar(self, t: float):
        """One instant in plain floats (the control-loop case: ~50× faster than numpy).

        The same operations in the same order as the array path and the C code, so all
        three agree bit for bit.
        """
        n = len(self.q0)
        q, qd, qdd = np.empty(n), np.zeros(n), np.zeros(n)
        T = self.T
        for i in range(n):
            if t >= T:
                q[i] = self.q1[i]
                continue
            if not t > 0.0:  # t ≤ 0 or NaN
                q[i] = self.q0[i]
                continue
            a, ta, sg = float(self.acc[i]), float(self.ta[i]), float(self.sgn[i])
            if t < ta:
                x, v, ac = 0.5 * (a * t) * t, a * t, a
            elif t <= T - ta:
                vc = float(self.vc[i])
                x, v, ac = vc * (t - 0.5 * ta), vc, 0.0
            else:
                tau = T - t
                x, v, ac = float(self.dist[i]) - 0.5 * (a * tau) * tau, a * tau, -a
            q[i] = float(self.q0[i]) + sg * x
            qd[i], qdd[i] = sg * v, sg * ac
        return q, qd, qdd


def _fit_axes(q0: np.ndarray, q1: np.ndarray, vmax: np.ndarray, amax: np.ndarray, ts: float, sync: int):
    with np.errstate(over="ignore"):  # reported as EPOS just below
        dq = q1 - q0
    dist = np.abs(dq)
    if not np.isfinite(dist).all():
        raise TrajectoryError("move too large (|q1 − q0| overflows)", CODE["EPOS"])
    sgn = np.where(dq < 0, -1.0, 1.0)
    n = len(q0)
    if sync == SYNC_TIME:
        own = [_min_time(float(dist[i]), float(vmax[i]), float(amax[i])) for i in range(n)]
        T = 0.0
        for i in range(n):
            T = max(T, own[i][0])
        T, ns = _quantise(T, ts)
        acc = amax.copy()
        vc = np.array([_cruise(float(dist[i]), T, *own[i]) for i in range(n)])
        ta = np.array([min(vc[i] / amax[i], 0.5 * T) for i in range(n)])
    elif sync == SYNC_PHASE:
        # normalised s ∈ [0, 1]: 1/V = max D/v (cruise time), Q = 1/A = max D/a
        tv = q = 0.0
        for i in range(n):
            tv = max(tv, float(dist[i]) / float(vmax[i]))
            q = max(q, float(dist[i]) / float(amax[i]))
        if tv * tv >= q and tv > 0.0:
            T0, ex = tv + q / tv, (tv - q / tv) * (tv - q / tv)
        else:
            T0, ex = 2.0 * math.sqrt(q), 0.0
        T, ns = _quantise(T0, ts)
        if T > 0.0 and q > 0.0:
            root = T + math.sqrt((T - T0) * (T + T0) + ex)  # T² − 4Q, as in _cruise
            vs = 2.0 / root
            ta_s = min(2.0 * q / root, 0.5 * T)
            vc = np.array([float(dist[i]) * vs for i in range(n)])
            acc = np.array([float(dist[i]) / q for i in range(n)])
        else:
            ta_s = 0.0
            vc = np.zeros(n)
            acc = np.zeros(n)
        ta = np.full(n, ta_s)
    else:
        raise TrajectoryError(f"sync must be SYNC_TIME or SYNC_PHASE, got {sync!r}", CODE["EGEOM"])
    return _Axes(q0, q1, sgn, dist, acc, vc, ta, T), ns


# ----------------------------------------------------------------------- joint profiles
@dataclass(frozen=True)
class Samples:
    """A trajectory sampled at t[k] = k·ts: q, qd, qdd have shape (len(t), n_joints)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


@dataclass(frozen=True)
class JointProfile:
    """A synchronised multi-axis trapezoidal move; build it with :func:`plan_joint`."""

    vmax: np.ndarray
    amax: np.ndarray
    ts: float  # 0 = continuous (duration not quantised)
    n_periods: int  # duration / ts when ts > 0
    sync: int
    axes: _Axes = field(repr=False)

    @property
    def q0(self) -> np.ndarray:
        return self.axes.q0

    @property
    def q1(self) -> np.ndarray:
        return self.axes.q1

    @property
    def duration(self) -> float:
        return self.axes.T

    @property
    def triangular(self) -> np.ndarray:
        """Per axis: no cruise phase, and the move is not zero.

        "No cruise" is T − 2·t_a ≤ 1e-6·T: √(T² − 4D/a) turns the rounding of a triangular
        T² ≈ 4D/a (~1e-16 relative) into a cruise of up to ~1e-8·T.
        """
        return (self.axes.dist > 0) & (self.axes.T - 2.0 * self.axes.ta <= 1e-6 * self.axes.T)

    @property
    def peak_velocity(self) -> np.ndarray:
        return self.axes.vc

    @property
    def peak_acceleration(self) -> np.ndarray:
        return self.axes.acc

    def eval(self, t):
        """(q, qd, qdd) at t (s); shape (n,) for scalar t, (m, n) for an array of times."""
        return self.axes.eval(t)

    def sample(self, ts: float | None = None) -> Samples:
        """Samples at k·ts, k = 0 … K with K·ts ≥ duration (K = n_periods for the plan's ts)."""
        ts = self.ts if ts is None else _check_ts(ts)
        if ts == 0.0:
            raise TrajectoryError("continuous plan: give sample(ts=...)", CODE["ETS"])
        K = self.n_periods if ts == self.ts else max(0, math.ceil(self.duration / ts - 1e-9))
        t = np.arange(K + 1) * ts
        return Samples(t, *self.eval(t))


def plan_joint(q0, q1, vmax, amax, ts: float | None = 1e-3, sync: int = SYNC_TIME) -> JointProfile:
    """Plan a synchronised trapezoidal move q0 → q1 (rad) under per-joint v_max, a_max.

    ``ts`` (s) rounds the duration up to whole sample periods (None: continuous).  ``sync``
    is SYNC_TIME (time-optimal, slowest axis sets T) or SYNC_PHASE (straight line in joint
    space).  Raises TrajectoryError on bad input.
    """
    q0 = _check_positions("q0", q0)
    q1 = _check_positions("q1", q1, len(q0))
    vmax = _check_limits("v_max", vmax)
    amax = _check_limits("a_max", amax)
    if vmax.shape != q0.shape or amax.shape != q0.shape:
        raise TrajectoryError("v_max and a_max need one value per joint", CODE["ELIMIT"])
    ts = _check_ts(ts)
    if sync not in (SYNC_TIME, SYNC_PHASE):
        raise TrajectoryError(f"sync must be SYNC_TIME or SYNC_PHASE, got {sync!r}", CODE["EGEOM"])
    axes, ns = _fit_axes(q0, q1, vmax, amax, ts, sync)
    return JointProfile(vmax, amax, ts, ns, sync, axes)


# ------------------------------------------------------------------------ Cartesian paths
def _unit(v, what: str) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    if v.shape != (3,) or not np.isfinite(v).all():
        raise TrajectoryError(f"{what} must be 3 finite numbers", CODE["EGEOM"])
    n = math.sqrt(float(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))
    if not n > 1e-12:
        raise TrajectoryError(f"{what} has zero length", CODE["EGEOM"])
    return v / n


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[0] + a[1] * b[1] + a[2] * b[2])


def _plane_from_normal(normal) -> tuple[np.ndarray, np.ndarray]:
    """u ⟂ n from the world axis least aligned with n (first on ties), v = n × u."""
    n = _unit(normal, "normal")
    k = int(np.argmin(np.abs(n)))
    e = np.zeros(3)
    e[k] = 1.0
    u = _unit(e - n[k] * n, "u axis")
    return u, _cross(n, u)


def _plane_from_axes(a1, a2) -> tuple[np.ndarray, np.ndarray]:
    u = _unit(a1, "first axis")
    w = np.asarray(a2, dtype=float)
    if w.shape != (3,) or not np.isfinite(w).all():
        raise TrajectoryError("second axis must be 3 finite numbers", CODE["EGEOM"])
    wn = math.sqrt(_dot(w, w))
    perp = w - _dot(w, u) * u
    if not math.sqrt(_dot(perp, perp)) > 1e-9 * wn:
        raise TrajectoryError("the two plane axes are parallel", CODE["EGEOM"])
    return u, _unit(perp, "second axis")


def _check_rotation(R) -> np.ndarray:
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3) or not np.isfinite(R).all():
        raise TrajectoryError("orientation must be a finite 3×3 rotation matrix", CODE["EGEOM"])
    if np.abs(R.T @ R - np.eye(3)).max() > ORTHO_TOL or abs(np.linalg.det(R) - 1.0) > ORTHO_TOL:
        raise TrajectoryError("orientation is not a rotation matrix (RᵀR = I, det R = 1)", CODE["EGEOM"])
    return R


def _orientation_of(R_or_T) -> np.ndarray:
    R = np.asarray(R_or_T, dtype=float)
    if R.shape == (4, 4):
        R = R[:3, :3]
    return _check_rotation(R)


class Path:
    """A timed Cartesian path: pose(t) for 0 ≤ t ≤ duration, at rest at both ends."""

    ts: float
    n_periods: int
    _prof: _Axes

    @property
    def duration(self) -> float:
        return self._prof.T

    def _poses(self, s: np.ndarray) -> np.ndarray:  # (m,) path parameter → (m, 4, 4)
        raise NotImplementedError

    def pose(self, t):
        """4×4 pose(s) at t (s): (4, 4) for scalar t, (m, 4, 4) for an array."""
        s = self._prof.eval(np.atleast_1d(np.asarray(t, dtype=float)))[0][:, 0]
        out = self._poses(s)
        return out[0] if np.ndim(t) == 0 else out

    def times(self) -> np.ndarray:
        if self.ts == 0.0:
            raise TrajectoryError("continuous path: no sample times", CODE["ETS"])
        return np.arange(self.n_periods + 1) * self.ts

    def to_joints(self, seed, vmax, amax, jump_max: float = JUMP_MAX) -> Samples:
        """IK of every sample (seeded with the previous one) with jump and v/a checks."""
        return path_to_joints(self, seed, vmax, amax, jump_max)


def _path_profile(length: float, speed: float, accel: float, ts: float) -> tuple[_Axes, int]:
    speed = float(_check_limits("speed", [speed])[0])
    accel = float(_check_limits("accel", [accel])[0])
    axes, ns = _fit_axes(np.zeros(1), np.array([length]), np.array([speed]), np.array([accel]), ts, SYNC_TIME)
    return axes, ns


class Line(Path):
    """Straight line p0 → p1 (mm) at constant orientation, trapezoidal in arc length."""

    def __init__(self, p0, p1, orientation, speed: float, accel: float, ts: float | None = 1e-3):
        self.p0 = _check_positions("p0", p0, 3)
        self.p1 = _check_positions("p1", p1, 3)
        self.R = _orientation_of(orientation)
        self.ts = _check_ts(ts)
        d = self.p1 - self.p0
        self.length = math.sqrt(_dot(d, d))
        if not math.isfinite(self.length):
            raise TrajectoryError("line too long", CODE["EPOS"])
        self._prof, self.n_periods = _path_profile(self.length, speed, accel, self.ts)

    def _poses(self, s):
        out = np.zeros((len(s), 4, 4))
        out[:, :3, :3] = self.R
        out[:, 3, 3] = 1.0
        if self.length > 0.0:
            f = (s / self.length)[:, None]
            p = self.p0 + f * (self.p1 - self.p0)
            p = np.where((s >= self.length)[:, None], self.p1, p)
        else:
            p = np.broadcast_to(self.p0, (len(s), 3))
        out[:, :3, 3] = p
        return out


class Circle(Path):
    """Circle (mm) of centre c, radius r in a plane, traced ``turns`` times from ``phase``.

    Plane: ``normal`` (u, v as in _plane_from_normal) or ``axes=(u, v)``; direction is
    u → v (negative ``turns`` goes the other way).  Timing: ``period`` (s per turn) or
    ``speed`` (mm/s) at cruise, ``accel`` (mm/s², tangential) for the ramps.
    """

    def __init__(
        self,
        centre,
        radius: float,
        orientation,
        *,
        normal=None,
        axes=None,
        period: float | None = None,
        speed: float | None = None,
        accel: float,
        turns: float = 1.0,
        phase: float = 0.0,
        rotate: bool = False,
        ts: float | None = 1e-3,
    ):
        self.centre = _check_positions("centre", centre, 3)
        self.radius = float(radius)
        if not (math.isfinite(self.radius) and self.radius > 0.0):
            raise TrajectoryError(f"radius must be finite and > 0, got {radius!r}", CODE["EGEOM"])
        if (normal is None) == (axes is None):
            raise TrajectoryError("give exactly one of normal= or axes=(u, v)", CODE["EGEOM"])
        self.u, self.v = _plane_from_normal(normal) if normal is not None else _plane_from_axes(*axes)
        self.n = _cross(self.u, self.v)
        self.R = _orientation_of(orientation)
        if (period is None) == (speed is None):
            raise TrajectoryError("give exactly one of period= or speed=", CODE["ELIMIT"])
        if period is not None:
            period = float(_check_limits("period", [period])[0])
            omega = TWO_PI / period
        else:
            omega = float(_check_limits("speed", [speed])[0]) / self.radius
        alpha = float(_check_limits("accel", [accel])[0]) / self.radius
        self.turns, self.phase = float(turns), float(phase)
        if not (math.isfinite(self.turns) and math.isfinite(self.phase)):
            raise TrajectoryError("turns and phase must be finite", CODE["EGEOM"])
        self.rotate = bool(rotate)
        self.ts = _check_ts(ts)
        self.omega, self.alpha = omega, alpha
        sweep = TWO_PI * self.turns
        self._prof, self.n_periods = _fit_axes(
            np.zeros(1), np.array([sweep]), np.array([_check_limits("omega", [omega])[0]]),
            np.array([_check_limits("alpha", [alpha])[0]]), self.ts, SYNC_TIME,
        )

    def _poses(self, s):
        phi = self.phase + s
        c, sn = np.cos(phi)[:, None], np.sin(phi)[:, None]
        out = np.zeros((len(s), 4, 4))
        out[:, :3, 3] = self.centre + self.radius * (c * self.u + sn * self.v)
        out[:, 3, 3] = 1.0
        if self.rotate:
            A, B = _rodrigues(self.n, s), self.R
            # explicit sum order (C does the same loop) rather than a BLAS matmul
            out[:, :3, :3] = A[:, :, 0, None] * B[0] + A[:, :, 1, None] * B[1] + A[:, :, 2, None] * B[2]
        else:
            out[:, :3, :3] = self.R
        return out


def _rodrigues(n: np.ndarray, th: np.ndarray) -> np.ndarray:
    """Rot(n, θ) = cos θ·I + sin θ·[n]× + (1 − cos θ)·n·nᵀ for each θ: (m, 3, 3)."""
    K = np.array([[0.0, -n[2], n[1]], [n[2], 0.0, -n[0]], [-n[1], n[0], 0.0]])
    N = n[:, None] * n[None, :]
    c, s = np.cos(th)[:, None, None], np.sin(th)[:, None, None]
    return c * np.eye(3) + s * K + (1.0 - c) * N


# ------------------------------------------------------------- Cartesian → joint space
def path_to_joints(path: Path, seed, vmax, amax, jump_max: float = JUMP_MAX) -> Samples:
    """Convert a sampled path to joints: IK seeded sample by sample, every sample checked.

    Raises PathUnreachable / JointJump / JointLimitExceeded naming the first bad sample;
    never returns a partial path.
    """

    ts = path.ts
    if ts == 0.0:
        raise TrajectoryError("path_to_joints needs a sampled path (ts > 0)", CODE["ETS"])
    seed = _check_positions("seed", seed, 6)
    vmax = _check_limits("v_max", vmax)
    amax = _check_limits("a_max", amax)
    jump_max = JUMP_MAX if jump_max == 0.0 else float(_check_limits("jump_max", [jump_max])[0])  # 0: default, as C
    t = path.times()
    poses = path.pose(t)
    K = len(t)
    q = np.empty((K, 6))
    prev = seed
    # Same order as the C streamer: sample m is solved, then checked against m − 1 (jump,
    # velocity), then the acceleration of m − 1 (it needs m) — the first failure wins.
    for m in range(K):
        try:
            prev = np.asarray(kinematics.ik_nearest(poses[m], prev), dtype=float)
        except kinematics.KinematicsError as exc:
            raise PathUnreachable(f"pose unreachable: {exc}", CODE["EIK"], m, float(t[m])) from exc
        q[m] = prev
        if m > 0:
            _check_step(q, m, t, ts, vmax, jump_max)
            _check_acc(q[max(m - 2, 0)], q[m - 1], q[m], m - 1, t, ts, amax)
    _check_acc(q[max(K - 2, 0)], q[K - 1], q[K - 1], K - 1, t, ts, amax)
    # at rest before t = 0 and after T: pad one repeated sample at each end
    qp = np.concatenate([q[:1], q, q[-1:]])
    qd = (qp[2:] - qp[:-2]) / (2.0 * ts)
    qdd = (qp[2:] - 2.0 * qp[1:-1] + qp[:-2]) / (ts * ts)
    return Samples(t, q, qd, qdd)


def _check_step(q, m, t, ts, vmax, jump_max):
    d = np.abs(q[m] - q[m - 1])
    vstep = vmax * ts * (1.0 + LIMIT_RTOL)  # the most a joint may move in one sample
    # a jump: beyond jump_max *and* beyond what the velocity limit allows (so a slow loop
    # with legitimately large steps never reports one); the largest such joint is named
    jumps = np.where((d > jump_max) & (d > vstep), d, -1.0)
    j = int(np.argmax(jumps))
    if jumps[j] > 0.0:
        raise JointJump(
            f"joint moved {d[j]:.4g} rad in one sample (> jump_max {jump_max:g} rad): IK branch switch "
            "(a singularity, or the branch left its joint limits)",
            CODE["EJUMP"], m, float(t[m]), j,
        )
    over = d / ts > vmax * (1.0 + LIMIT_RTOL)
    if over.any():  # over the velocity limit, below jump_max: too fast, not a flip
        j = int(np.argmax(over))
        raise JointLimitExceeded(
            f"velocity {d[j] / ts:.4g} rad/s > v_max {vmax[j]:g}", CODE["EVEL"], m,
            float(t[m]), j,
        )


def _check_acc(qa, qb, qc, k, t, ts, amax):
    acc = np.abs((qc - 2.0 * qb + qa) / (ts * ts))
    over = acc > amax * (1.0 + LIMIT_RTOL) + ACC_ATOL
    if over.any():
        j = int(np.argmax(over))
        raise JointLimitExceeded(
            f"acceleration {acc[j]:.4g} rad/s² > a_max {amax[j]:g}",
            CODE["EACC"], k, float(t[k]), j,
        )


def approach(q_now, path: Path, vmax, amax, sync: int = SYNC_PHASE) -> JointProfile:
    """Joint move from ``q_now`` to the joint solution of the path's first pose (seeded with q_now)."""

    q_now = _check_positions("q_now", q_now, 6)
    try:
        q_start = kinematics.ik_nearest(path.pose(0.0), q_now)
    except kinematics.KinematicsError as exc:
        raise PathUnreachable(f"path start unreachable: {exc}", CODE["EIK"], 0, 0.0) from exc
    return plan_joint(q_now, q_start, vmax, amax, ts=path.ts or 1e-3, sync=sync)


# --------------------------------------------------------------------- code generation
def _vectors_header() -> str:
    """Reference results of this module for fw/tests/test_trajectory.c, so every C build
    (native, sanitizers, Cortex-A9 under qemu) is checked against Python to ≤ 1e-12."""

    rnd = random.Random(20261213)  # random.Random is reproducible across Python versions
    f = repr
    out = [
        "/* GENERATED by beearm.arm.trajectory (make generate) -- do not edit.",
        " * Python reference results the C unit test compares against (<= 1e-12). */",
        "#ifndef BEEARM_TRAJECTORY_VECTORS_H",
        "#define BEEARM_TRAJECTORY_VECTORS_H",
        "",
        "typedef struct {",
        "    double q0[6], q1[6], v[6], a[6], ts;",
        "    int sync;",
        "    double T;",
        "    long long n_periods;",
        "    double t[6], q[6][6], qd[6][6], qdd[6][6];",
        "} bk_traj_vec_move;",
        "",
        "static const bk_traj_vec_move BK_TRAJ_VEC_MOVES[] = {",
    ]
    for n in range(16):
        q0 = [rnd.uniform(-3.0, 3.0) for _ in range(6)]
        q1 = []
        for i in range(6):
            r = rnd.random()
            q1.append(q0[i] if r < 0.15 else q0[i] + rnd.uniform(-0.02, 0.02) if r < 0.35 else rnd.uniform(-3, 3))
        v = [rnd.uniform(0.1, 10.0) for _ in range(6)]
        a = [rnd.uniform(0.1, 100.0) for _ in range(6)]
        ts = (0.0, 1e-3, 1e-4, 5e-3)[n % 4]
        sync = SYNC_PHASE if n % 3 == 2 else SYNC_TIME
        p = plan_joint(q0, q1, v, a, ts=ts or None, sync=sync)
        T = p.duration
        t = [0.0, T, T * rnd.random(), T * rnd.random(), T * rnd.random(), T + 0.5]
        q, qd, qdd = p.eval(np.array(t))

        def arr(x):
            return "{" + ", ".join(f(float(y)) for y in x) + "}"

        def mat(m):
            return "{" + ", ".join(arr(r) for r in m) + "}"

        out.append(
            f"    {{{arr(q0)}, {arr(q1)}, {arr(v)}, {arr(a)}, {f(ts)}, {sync}, {f(T)}, {p.n_periods}LL,\n"
            f"     {arr(t)},\n     {mat(q)},\n     {mat(qd)},\n     {mat(qdd)}}},"
        )
    out += ["};", "", "typedef struct {", "    bk_circle_spec spec;", "    double t[5], T[5][16];",
            "} bk_traj_vec_circle;", "", "static const bk_traj_vec_circle BK_TRAJ_VEC_CIRCLES[] = {"]
    for n in range(4):
        centre = [rnd.uniform(-300, 300) for _ in range(3)]
        radius = rnd.uniform(5, 150)
        normal = [rnd.uniform(-1, 1) for _ in range(3)]
        au = [rnd.uniform(-1, 1) for _ in range(3)]
        av = [rnd.uniform(-1, 1) for _ in range(3)]
        by_axes = n % 2
        period, speed = (rnd.uniform(0.5, 5), 0.0) if n < 2 else (0.0, rnd.uniform(10, 300))
        accel, turns, phase = rnd.uniform(50, 2000), rnd.uniform(-2, 2), rnd.uniform(-4, 4)
        rotate = n % 3 == 1
        qq = [rnd.gauss(0, 1) for _ in range(4)]
        nq = math.sqrt(sum(x * x for x in qq))
        w, x, y, z = (c / nq for c in qq)
        R = [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
             2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
             2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]
        kw = dict(axes=(au, av)) if by_axes else dict(normal=normal)
        kw |= dict(period=period) if period else dict(speed=speed)
        c = Circle(centre, radius, np.array(R).reshape(3, 3), accel=accel, turns=turns, phase=phase,
                   rotate=rotate, ts=1e-3, **kw)
        t = [0.0, c.duration, c.duration * rnd.random(), c.duration * rnd.random(), c.duration * 0.5]
        P = c.pose(np.array(t)).reshape(5, 16)

        def arr(xs):
            return "{" + ", ".join(f(float(y)) for y in xs) + "}"

        spec = (f"{{{arr(centre)}, {f(radius)}, {by_axes}, {arr(normal)}, {arr(au)}, {arr(av)}, {f(period)}, "
                f"{f(speed)}, {f(accel)}, {f(turns)}, {f(phase)}, {int(rotate)}, {arr(R)}, {f(1e-3)}}}")
        out.append(f"    {{{spec},\n     {arr(t)},\n     {{{', '.join(arr(r) for r in P)}}}}},")
    out += ["};", "", "#endif", ""]
    return "\n".join(out)


def generated_files() -> dict[str, str]:
    """codegen entry: the constants and error codes the C core shares with this module."""
    lines = [
        "/* GENERATED by beearm.arm.trajectory (make generate) -- do not edit.",
        " *",
        " * Constants and error codes shared by fw/src/trajectory.c and host/beearm/arm/trajectory.py",
        " * (the single source of truth).  Units: s, rad.  Meaning: docs/trajectory.md. */",
        "#ifndef BEEARM_GEN_TRAJ_H",
        "#define BEEARM_GEN_TRAJ_H",
        "",
        f"#define BK_TRAJ_TS_MIN {TS_MIN!r} /* s: fastest control rate (10 kHz) */",
        f"#define BK_TRAJ_TS_MAX {TS_MAX!r} /* s */",
        f"#define BK_TRAJ_T_MAX {T_MAX!r} /* s: longest plan */",
        f"#define BK_TRAJ_JUMP_MAX {JUMP_MAX!r} /* rad per sample: default jump threshold */",
        f"#define BK_TRAJ_LIMIT_RTOL {LIMIT_RTOL!r} /* relative slack on v/a checks */",
        f"#define BK_TRAJ_ACC_ATOL {ACC_ATOL!r} /* rad/s^2 absolute slack on a checks */",
        f"#define BK_TRAJ_TWO_PI {TWO_PI!r}",
        f"#define BK_TRAJ_ORTHO_TOL {ORTHO_TOL!r}",
        "",
        "/* synchronisation of the axes of a joint move */",
        f"#define BK_TRAJ_SYNC_TIME {SYNC_TIME}  /* time-optimal: slowest axis sets T */",
        f"#define BK_TRAJ_SYNC_PHASE {SYNC_PHASE} /* straight line in joint space */",
        "",
        "/* error codes (0 = success) */",
    ]
    for name, (num, what) in ERROR_CODES.items():
        lines.append(f"#define BK_TRAJ_{name} ({num}) /* {what} */")
    lines += ["", "#endif", ""]
    return {"fw/include/beearm/gen/traj.h": "\n".join(lines), "fw/tests/trajectory_vectors.h": _vectors_header()}
