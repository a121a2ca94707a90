"""Feedforward parameters by identification (issue #13; docs/identification.md).

What a lab does, on the project's own runner (:func:`beearm.rig.hil.run`), in closed loop
with the firmware's controller (SIL fw-host, the emulated board or a real board in HIL
mode), against the MuJoCo plant:

1. **Excitation** (:func:`static_spec`, :func:`sweep_spec`): static poses held (gravity;
   seeded random poses spread over the joint ranges, collision-free with the base and the
   floor, visited in nearest-neighbour order through ``traj_joint_move``), and per joint
   constant-velocity sweeps in both directions at several speeds (back-EMF + viscous +
   Coulomb, and q̈ on the ramps for the inertia term), the other joints holding.
2. **Data** (:func:`samples`): the merged log's encoder ``counts`` → rad (counts_per_rad
   of the plant file), q̇ and q̈ by a zero-phase Savitzky–Golay filter, the applied duty
   (``duty_applied``, the same filter: parallel filtering of input and output) as the
   output; only ARMED, fault-free ticks inside the schedule's measurement windows (the
   transients after each move and after arming are discarded), decimated.
3. **Fit** (:func:`fit`): per joint j and sample k

       u_j = ff_tau_j·Y_g,j(q)·θ_g + ff_v_j·q̇_j + ff_c_j·sat(q̇_j/ff_c_vel_j) + ff_a_j·q̈_j

   with Y_g from pinocchio's joint-torque regressor (:mod:`beearm.arm.dynamics`) and
   ff_tau, ff_c_vel KNOWN (datasheet: R/(Kt·G·V_bus), or the user's file).  ff_tau cannot
   be identified jointly with θ_g: duty data alone fixes only the products ff_tau_j·θ_g
   (scale ff_tau_j by α and θ_g by 1/α and every duty is the same; the model is bilinear,
   and no column of Y has an absolute torque in it).  A known calibration mass would
   break the tie; a datasheet value does it here.  In the stiction band (|q̇_j| <
   :data:`BAND_VEL`: held joints, holds, the ends of a sweep) the Coulomb term is a
   nuisance of its own, so ff_c is the sliding level.  Least squares on the column-scaled
   regressor, two-step weighted per joint by the residual RMS (Gautier's method), the
   rank decided on the singular values (:data:`RANK_RTOL`), QR with column pivoting names
   the base parameters, and the min-norm θ_g (in physical units) is written.
4. **File** (:func:`feedforward_toml`, :func:`write`): the ``[feedforward]`` section of
   docs/tables.md (lists of six; ``gravity`` six rows [m, hx, hy, hz]), alone or merged
   into a controller parameter file, ready for ``beearm export``.

Units: SI, angles rad, duties fractions of full (±1); θ_g in kg and kg·m (D-H frames).
"""

from __future__ import annotations

import math
import re

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from beearm import tables
from beearm.arm import dynamics
from beearm.arm import trajectory as traj
from beearm.arm.dh import DH_TABLE, JOINT_LIMITS_RAD, N_JOINTS
from beearm.rig import experiments, hil
from beearm.rig.hil import Command, RunSpec
from beearm.sim import armconfig
from beearm.sim import model as arm_model
from beearm.sim import params as plant_params

# The controller the excitation runs with when no --merge file is given: a linear PID loop
# (the PID tuned on 2026-12-16 before integral separation, with its feedforward).  Not the
# committed tuned PID: its joint-5/6 derivative gains (Kd 1.03 / 0.66 on the error, 100 Hz
# cutoff) turn every encoder count into a 0.015 / 0.010 duty kick (2.3× / 1.6× ff_c), and
# under that chatter MuJoCo's soft frictionloss constraint pushes along the motion in up to
# 38 % of the ticks of a slow sweep: the plant's mean friction there is 25-80 % of its
# Coulomb level and does not scale with friction × 1.5 (docs/identification.md, "Why the
# excitation's loop matters").  A plant property, not a fit error; joints 1-4 identify the
# same with either loop since the stiction band (BAND_VEL) is fitted apart.
EXCITATION_TABLE = tables.DATA / "identify_pid.toml"
FF_C_VEL = tables.FF_C_VEL_DEFAULT  # rad/s: the Coulomb ramp half-width fixed in the fit (the table's default)
# rad/s: the stiction band.  A joint's equation with |q̇_j| below this (held joints, holds
# at the static poses, the ends of a sweep) gets its own Coulomb nuisance term c_j·sat(q̇_j/
# ff_c_vel) instead of ff_c_j's: in the band the friction is whatever the hold / the
# hunting of the loop makes it (any value in ±ff_c), not the sliding level, and fitting
# ff_c's ramp to it biased ff_c by up to 12 % (friction-change ratio 1.64 for 1.5 on joint
# 4, quick run, default loop).  ff_c is then fitted from the sliding equations only (|q̇| ≥ BAND_VEL,
# where the ramp is saturated); ff_v, ff_a and gravity use every equation.  0: no band.
BAND_VEL = 0.05
ARM_TICK = experiments.ARM_TICK  # arm at once: an unpowered arm sags
START_TICK = 300  # first motion: 0.3 s of holding after arming
RANK_RTOL = 1e-6  # σ_i/σ_max of the column-scaled regressor below this: not identifiable
DECIMATE = 10  # keep every 10th filtered tick (100 Hz; the filter passes ≈ 30 Hz)
SG_WINDOW = 41  # ticks (41 ms) of the Savitzky–Golay filter, cubic
SG_ORDER = 3
WEAK_REL = 0.1  # a friction/inertia gain whose standard error exceeds this fraction of it is flagged
MIN_ROWS = 200  # fewer usable samples than this: refuse to fit
STATIC_SETTLE_S = 0.5  # s after a move ends before its hold is measured
SWEEP_SETTLE_S = 0.06  # s after a sweep starts (the controller picks up the ramp) before measuring
LIMIT_MARGIN = 0.25  # rad kept from every joint limit by the excitation
SPEED_MOVE = 0.8  # rad/s peak joint speed of the moves between static poses
# base clearance (m): no link point within this radius of the base axis below SHOULDER_Z_CLEAR
# (pedestal r 70 mm, post r 40 mm, the link-1 column), and none near the floor
BASE_CLEAR_R = 0.11
SHOULDER_Z_CLEAR = 0.06
FLOOR_CLEAR = 0.05
NAMES = ("m", "hx", "hy", "hz")


class IdentifyError(ValueError):
    """Bad input to the identification: a log that cannot be used, a bad file."""


# ----------------------------------------------------------------------------- model values

def _params(plant: plant_params.PlantParams | str | Path | None) -> plant_params.PlantParams:
    if isinstance(plant, plant_params.PlantParams):
        return plant
    try:
        return plant_params.load(plant)
    except OSError as exc:
        raise IdentifyError(f"plant parameter file: {exc}") from None


def datasheet(plant=None, *, friction_scale: float = 1.0) -> dict:
    """The feedforward values a user types in from the motor datasheet and the plant file
    (docs/control.md "Feedforward"), per joint: ff_tau = R/(Kt·G·V_bus) [duty/(N·m)],
    ff_v = (Ke·G + R·b/(Kt·G))/V_bus [duty·s/rad] with b = B_M·G² + B_gear,
    ff_c = ff_tau·(G·F_M + F_gear) [duty] (friction terms × ``friction_scale``, as the
    plant applies them), ff_c_vel = :data:`FF_C_VEL`, and ff_a = ff_tau·J_M·G² [duty·s²/rad]
    (the rotor part only; the link part M_jj(q) depends on the pose)."""
    p = _params(plant)
    out = {k: [] for k in ("ff_tau", "ff_v", "ff_c", "ff_c_vel", "ff_a")}
    for j in range(N_JOINTS):
        m, jp = p.motor(j), p.joints[j]
        G, R = jp.gear, m.resistance
        tau = R / (m.kt * G * p.v_bus)
        b = friction_scale * (m.viscous * G * G + jp.gear_viscous)
        out["ff_tau"].append(tau)
        out["ff_v"].append((m.ke * G + R * b / (m.kt * G)) / p.v_bus)
        out["ff_c"].append(tau * friction_scale * (G * m.coulomb + jp.gear_coulomb))
        out["ff_c_vel"].append(FF_C_VEL)
        out["ff_a"].append(tau * m.rotor_inertia * G * G)
    return {k: np.asarray(v) for k, v in out.items()}


def true_links(plant=None, *, payload_scale: float = 1.0) -> list[dynamics.LinkInertia]:
    """The MuJoCo model's link parameters (``beearm.sim.model.link_inertial``, body frames)
    re-expressed in D-H frames: the truth an identification on the plant is compared to."""
    p = _params(plant)
    links = []
    for i in range(N_JOINTS):
        m, c, inertia = arm_model.link_inertial(p, i, payload_scale)
        Rc, pc = dynamics.dh_frame_in_joint(i)
        links.append(dynamics.LinkInertia(m, tuple(Rc.T @ (c - pc)), tuple(map(tuple, Rc.T @ inertia @ Rc))))
    return links


# ----------------------------------------------------------------------------- excitation

def _limits(margin: float = LIMIT_MARGIN) -> np.ndarray:
    lim = np.array(JOINT_LIMITS_RAD, float)
    return np.stack([lim[:, 0] + margin, lim[:, 1] - margin], axis=1)


def _link_points(dyn: dynamics.Dynamics, q) -> np.ndarray:
    """Points (m) along the links that can reach the base: upper arm, forearm, tool."""
    T = [np.eye(4)] + dyn.dh_frames(q)
    o = [t[:3, 3] for t in T]
    pts = []
    for a, b in ((o[2], o[3]), (o[4], o[5]), (o[5], o[6])):  # o2→o3 upper arm, o4→o5 forearm, o5→o6 tool
        for s in np.linspace(0.0, 1.0, 12):
            pts.append(a + s * (b - a))
    shoulder = np.array([0.0, 0.0, DH_TABLE[0].d / 1000.0])
    pts = np.array(pts)
    return pts[np.linalg.norm(pts - shoulder, axis=1) > 0.10]  # the shoulder block itself


def collision_free(dyn: dynamics.Dynamics, q) -> bool:
    """q keeps every link point clear of the base column (radius :data:`BASE_CLEAR_R`
    below :data:`SHOULDER_Z_CLEAR`) and :data:`FLOOR_CLEAR` above the floor."""
    pts = _link_points(dyn, q)
    floor_z = (DH_TABLE[0].d - sum(abs(r.d) + abs(r.a) for r in DH_TABLE[1:])) / 1000.0 - 0.04
    r = np.hypot(pts[:, 0], pts[:, 1])
    if np.any((r < BASE_CLEAR_R) & (pts[:, 2] < SHOULDER_Z_CLEAR)):
        return False
    return bool(np.all(pts[:, 2] > floor_z + FLOOR_CLEAR))


def _path_free(dyn, qa, qb, n: int = 12) -> bool:
    return all(collision_free(dyn, qa + s * (qb - qa)) for s in np.linspace(0.0, 1.0, n))


def random_poses(n: int, seed: int = 0, start=None) -> np.ndarray:
    """``n`` collision-free poses (rad) uniformly spread over the joint ranges (less
    :data:`LIMIT_MARGIN`), in greedy nearest-neighbour order from ``start``, every straight
    joint-space move between consecutive poses collision-free too."""
    dyn = dynamics.Dynamics()
    rng = np.random.default_rng(seed)
    lim = _limits()
    pool = []
    tries = 0
    while len(pool) < n:
        tries += 1
        if tries > 200 * n:
            raise IdentifyError(f"found only {len(pool)} collision-free poses of {n}")
        q = rng.uniform(lim[:, 0], lim[:, 1])
        if collision_free(dyn, q):
            pool.append(q)
    cur = np.asarray(experiments.HOME_Q if start is None else start, float)
    out = []
    pool = list(pool)
    while pool:
        order = np.argsort([np.abs(p - cur).max() for p in pool])
        for k in order:
            if _path_free(dyn, cur, pool[k]):
                break
        else:
            k = order[0]  # no free straight path: go through the home pose
            home = np.asarray(experiments.HOME_Q, float)
            if not (_path_free(dyn, cur, home) and _path_free(dyn, home, pool[k])):
                pool.pop(k)
                continue
            out.append(home)
        cur = pool.pop(k)
        out.append(cur)
    return np.array(out)


def move_duration(qa, qb, speed: float) -> float:
    """Duration (s) of ``traj_joint_move`` qa → qb whose fastest joint peaks at ``speed``
    rad/s: the firmware's minimum-time SYNC_PHASE plan (armconfig v/a limits) stretched
    (it time-scales: v/s, a/s²)."""
    cfg = armconfig.derive()
    plan = traj.plan_joint(np.asarray(qa, float), np.asarray(qb, float), np.asarray(cfg["vmax"]),
                           np.asarray(cfg["amax"]), ts=None, sync=traj.SYNC_PHASE)
    T = plan.duration
    if T <= 0:
        return 0.0
    peak = float(np.max(np.abs(plan.peak_velocity)))
    return max(T, T * peak / speed) + 0.002


@dataclass
class Schedule:
    """A command schedule under construction and its measurement windows (ticks)."""

    q: np.ndarray
    tick: int = START_TICK
    commands: list = field(default_factory=list)
    windows: list = field(default_factory=list)  # [start, end, kind, joint]

    def move(self, q_goal, speed: float, measure: str | None = None, joint: int = -1, settle_s: float = 0.0,
             hold_s: float = 0.0) -> None:
        q_goal = np.asarray(q_goal, float)
        T = move_duration(self.q, q_goal, speed)
        if T > 0:
            self.commands.append(Command(self.tick, "traj_joint_move", (tuple(float(x) for x in q_goal),),
                                         {"duration_s": round(T, 3)}))
        n_move = int(math.ceil(T * 1000))
        if measure == "sweep":
            self.windows.append([self.tick + int(SWEEP_SETTLE_S * 1000), self.tick + n_move + 100, "sweep", joint])
        self.tick += n_move
        if measure == "static":
            self.windows.append([self.tick + int(settle_s * 1000), self.tick + int(hold_s * 1000), "static", -1])
        self.tick += int(hold_s * 1000)
        self.q = q_goal


def static_spec(n_poses: int = 24, *, hold_s: float = 1.2, seed: int = 0, move_speed: float = SPEED_MOVE,
                kind: str = "pid", table_image: bytes | None = None, payload_scale: float = 1.0,
                friction_scale: float = 1.0, name: str = "identify-static") -> RunSpec:
    """Static poses held ``hold_s`` s each (the last ``hold_s − STATIC_SETTLE_S`` measured),
    reached by moves whose fastest joint peaks at ``move_speed`` rad/s."""
    q0 = np.asarray(experiments.HOME_Q, float)
    s = Schedule(q0.copy())
    for q in random_poses(n_poses, seed, q0):
        s.move(q, move_speed, "static", settle_s=STATIC_SETTLE_S, hold_s=hold_s)
    s.move(q0, SPEED_MOVE, hold_s=0.2)
    return _spec(name, kind, q0, s, table_image, payload_scale, friction_scale, {"poses": n_poses, "hold_s": hold_s})


SWEEP_POSE = (0.0, -0.5, 0.0, -1.2, 0.0, 0.0)  # rad: the others' pose while one joint sweeps


def sweep_range(j: int, span: float, centre=SWEEP_POSE) -> tuple[float, float]:
    """[lo, hi] (rad) of joint j's sweep: ``span`` about the sweep pose, inside the
    margined limits, both ends and the path collision-free (shrunk until they are)."""
    dyn = dynamics.Dynamics()
    lim = _limits()
    c = np.asarray(centre, float)
    half = span / 2
    while half > 0.05:
        lo, hi = max(c[j] - half, lim[j, 0]), min(c[j] + half, lim[j, 1])
        qa, qb = c.copy(), c.copy()
        qa[j], qb[j] = lo, hi
        if _path_free(dyn, qa, qb, 24):
            return lo, hi
        half *= 0.85
    raise IdentifyError(f"joint {j + 1}: no collision-free sweep about {centre}")


def sweep_spec(speeds=(0.2, 0.5, 1.0), *, span: float = 1.6, joints=range(N_JOINTS), kind: str = "pid",
               table_image: bytes | None = None, payload_scale: float = 1.0, friction_scale: float = 1.0,
               name: str = "identify-sweep") -> RunSpec:
    """Per joint, sweeps lo → hi and hi → lo at each of ``speeds`` (rad/s cruise), the
    others holding the sweep pose; ``span`` (rad) the sweep length before clipping."""
    q0 = np.asarray(experiments.HOME_Q, float)
    s = Schedule(q0.copy())
    base = np.asarray(SWEEP_POSE, float)
    for j in joints:
        lo, hi = sweep_range(j, span)
        qa, qb = base.copy(), base.copy()
        qa[j], qb[j] = lo, hi
        s.move(qa, SPEED_MOVE, hold_s=0.3)
        for v in speeds:
            s.move(qb, v, "sweep", joint=j, hold_s=0.15)
            s.move(qa, v, "sweep", joint=j, hold_s=0.15)
        s.move(base, SPEED_MOVE, hold_s=0.1)
    s.move(q0, SPEED_MOVE, hold_s=0.2)
    return _spec(name, kind, q0, s, table_image, payload_scale, friction_scale,
                 {"speeds": list(map(float, speeds)), "span": span})


def _spec(name, kind, q0, s: Schedule, table_image, payload_scale, friction_scale, extra) -> RunSpec:
    cmds = [Command(ARM_TICK, "arm")] + s.commands
    return RunSpec(name, kind, tuple(float(x) for x in q0), s.tick + 1, cmds, payload_scale=payload_scale,
                   friction_scale=friction_scale, table_image=table_image,
                   meta={"experiment": "identify", "windows": s.windows, **extra})


def excitation(level: str = "full", seed: int = 0, **kw) -> list[RunSpec]:
    """The excitation runs: ``full`` (the lab's: 40 poses held 1.2 s, sweeps of 1.6 rad at
    0.2, 0.5, 1.0 rad/s; ≈ 5 min of plant time) or ``quick`` (the tests': 12 poses held
    0.8 s, sweeps of 1.0 rad at 0.5, 1.2 rad/s; ≈ 1.7 min)."""
    if level == "full":
        return [static_spec(40, seed=seed, **kw), sweep_spec((0.2, 0.5, 1.0), span=1.6, **kw)]
    if level == "quick":
        return [static_spec(12, hold_s=0.8, move_speed=1.5, seed=seed, **kw),
                sweep_spec((0.5, 1.2), span=1.0, **kw)]
    raise IdentifyError(f"excitation level {level!r}: one of full, quick")


# ----------------------------------------------------------------------------- data

@dataclass
class Samples:
    """Filtered, windowed, decimated measurements (one row per kept tick)."""

    q: np.ndarray  # (n, 6) rad
    qd: np.ndarray  # (n, 6) rad/s
    qdd: np.ndarray  # (n, 6) rad/s²
    u: np.ndarray  # (n, 6) duty
    kind: np.ndarray  # (n,) "static" | "sweep"
    source: list = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.u)

    @staticmethod
    def concat(parts: list["Samples"]) -> "Samples":
        if not parts:
            raise IdentifyError("no data")
        return Samples(*(np.concatenate([getattr(p, f) for p in parts]) for f in ("q", "qd", "qdd", "u", "kind")),
                       source=sum((p.source for p in parts), []))


def _savgol(x: np.ndarray, window: int, order: int, deriv: int, ts: float) -> np.ndarray:
    """Savitzky–Golay filter along axis 0 (zero phase: a centred least-squares polynomial
    of ``order`` over ``window`` ticks, its ``deriv``-th derivative at the centre);
    the half-window at each end is NaN (no one-sided estimates)."""
    h = window // 2
    t = np.arange(-h, h + 1, dtype=float)
    A = np.vander(t, order + 1, increasing=True)  # columns t^0 .. t^order
    coef = np.linalg.pinv(A)[deriv] * math.factorial(deriv) / ts ** deriv
    out = np.full(x.shape, np.nan)
    for j in range(x.shape[1]):
        out[h:len(x) - h, j] = np.convolve(x[:, j], coef[::-1], mode="valid")
    return out


def samples(log: dict, meta: dict, plant=None) -> Samples:
    """The measurement of one merged log (beearm.rig.hil LOG_FIELDS) over the windows its
    schedule recorded (``meta["windows"]``).  IdentifyError on a log it cannot use."""
    p = _params(plant)
    for key in ("counts", "duty_applied", "state", "fault"):
        if key not in log:
            raise IdentifyError(f"log {meta.get('name', '?')}: no '{key}' column (not a beearm hil log?)")
    counts = np.array(log["counts"], float)
    duty = np.array(log["duty_applied"], float)
    n = len(counts)
    if counts.ndim != 2 or counts.shape[1] != N_JOINTS or duty.shape != counts.shape:
        raise IdentifyError(f"log {meta.get('name', '?')}: counts/duty must be (ticks, {N_JOINTS})")
    if n < 4 * SG_WINDOW:
        raise IdentifyError(f"log {meta.get('name', '?')}: {n} ticks, too short to filter (≥ {4 * SG_WINDOW})")
    bad = ~np.all(np.isfinite(counts), axis=1) | ~np.all(np.isfinite(duty), axis=1)
    ts = float(meta.get("ts_s", p.ts))
    cpr = np.array([p.counts_per_rad(j) for j in range(N_JOINTS)])
    q_raw = counts / cpr
    # filter over finite stretches only: fill the (rejected anyway) bad rows by interpolation
    if bad.all():
        raise IdentifyError(f"log {meta.get('name', '?')}: no finite counts/duty")
    if bad.any():
        idx = np.arange(n)
        for a in (q_raw, duty):
            for j in range(N_JOINTS):
                a[bad, j] = np.interp(idx[bad], idx[~bad], a[~bad, j])
    q = _savgol(q_raw, SG_WINDOW, SG_ORDER, 0, ts)
    qd = _savgol(q_raw, SG_WINDOW, SG_ORDER, 1, ts)
    qdd = _savgol(q_raw, 2 * SG_WINDOW + 1, SG_ORDER, 2, ts)
    u = _savgol(duty, SG_WINDOW, SG_ORDER, 0, ts)
    bad |= ~np.all(np.isfinite(qdd), axis=1)  # the filter's edges
    state = np.asarray(log["state"], float)
    fault = np.asarray(log["fault"], float)
    ok = (state == 1) & (fault == 0) & ~bad
    # a rejected tick spoils the filtered values within half a window of it
    spoil = np.convolve((~ok).astype(float), np.ones(2 * SG_WINDOW + 1), mode="same") > 0
    ok &= ~spoil
    windows = meta.get("windows")
    if not windows:
        raise IdentifyError(f"log {meta.get('name', '?')}: no measurement windows in its meta (not an identify run?)")
    keep = np.zeros(n, bool)
    kind = np.empty(n, dtype=object)
    for a, b, what, _j in windows:
        a, b = max(int(a), 0), min(int(b), n)
        keep[a:b] = True
        kind[a:b] = what
    sel = np.flatnonzero(keep & ok)[::DECIMATE]
    return Samples(q[sel], qd[sel], qdd[sel], u[sel], kind[sel].astype(str), [meta.get("name", "?")])


def validate_samples(s: Samples) -> None:
    for name in ("q", "qd", "qdd", "u"):
        a = getattr(s, name)
        if not np.all(np.isfinite(a)):
            raise IdentifyError(f"samples: non-finite values in {name}")
    if len(s) < MIN_ROWS:
        raise IdentifyError(f"only {len(s)} usable samples (need ≥ {MIN_ROWS}): excitation too short, "
                            "or the controller was not ARMED / faulted")


# ----------------------------------------------------------------------------- fit

def param_names() -> list[str]:
    names = [f"{k}{i + 1}" for i in range(N_JOINTS) for k in NAMES]
    for k in ("ff_v", "ff_c", "ff_a"):
        names += [f"{k}[{j + 1}]" for j in range(N_JOINTS)]
    return names


def regressor(s: Samples, ff_tau, ff_c_vel, dyn: dynamics.Dynamics | None = None) -> np.ndarray:
    """W (6n, 42): rows joint-major per sample (sample k, joint j at row 6k + j), columns
    θ_g (24: m, hx, hy, hz per link), ff_v (6), ff_c (6), ff_a (6)."""
    dyn = dyn or dynamics.Dynamics()
    n = len(s)
    ff_tau = np.asarray(ff_tau, float)
    ff_c_vel = np.asarray(ff_c_vel, float)
    W = np.zeros((n, N_JOINTS, 24 + 3 * N_JOINTS))
    for k in range(n):
        W[k, :, :24] = ff_tau[:, None] * dyn.gravity_regressor(s.q[k])
    eye = np.eye(N_JOINTS)
    W[:, :, 24:30] = s.qd[:, :, None] * eye
    W[:, :, 30:36] = np.clip(s.qd / ff_c_vel, -1.0, 1.0)[:, :, None] * eye
    W[:, :, 36:42] = s.qdd[:, :, None] * eye
    return W.reshape(n * N_JOINTS, -1)


@dataclass
class Fit:
    """The identification's result and its conditioning report."""

    theta: np.ndarray  # (42,) min-norm physical parameters (θ_g 24, ff_v, ff_c, ff_a)
    stderr: np.ndarray  # (42,) standard errors of theta (min-norm projection; NaN: not identifiable on its own)
    ff_tau: np.ndarray
    ff_c_vel: np.ndarray
    rank: int
    n_params: int
    cond: float  # condition number of the column-scaled regressor restricted to its rank
    cond_full: float  # σ_max/σ_min over all (non-zero) columns
    singular: np.ndarray  # singular values of the scaled regressor
    base_cols: list  # names of the base parameters (QR with column pivoting)
    base_values: np.ndarray  # base parameters β = θ_b + K_d·θ_d
    base_stderr: np.ndarray
    base_map: np.ndarray  # (rank, 42): β = base_map·θ (any θ consistent with the data gives the same β)
    residual_rms: np.ndarray  # (6,) duty per joint
    residual_rms_by_kind: dict
    rows: int
    samples: int
    zero_cols: list
    band_vel: float = 0.0  # rad/s, the stiction band (BAND_VEL; 0: none)
    band_coulomb: np.ndarray = field(default_factory=lambda: np.zeros(N_JOINTS))  # nuisance c_j (duty), not written
    band_rows: np.ndarray = field(default_factory=lambda: np.zeros(N_JOINTS, int))  # equations in the band per joint

    @property
    def gravity(self) -> np.ndarray:
        return self.theta[:24].reshape(N_JOINTS, 4)

    def ff(self, name: str) -> np.ndarray:
        off = {"ff_v": 24, "ff_c": 30, "ff_a": 36}[name]
        return self.theta[off:off + N_JOINTS]

    def ff_stderr(self, name: str) -> np.ndarray:
        off = {"ff_v": 24, "ff_c": 30, "ff_a": 36}[name]
        return self.stderr[off:off + N_JOINTS]

    def gravity_torque(self, q, dyn: dynamics.Dynamics | None = None) -> np.ndarray:
        """Identified g(q) (N·m) = Y_g(q)·θ_g."""
        dyn = dyn or dynamics.Dynamics()
        return dyn.gravity_regressor(q) @ self.theta[:24]

    def report(self) -> str:
        names = param_names()
        lines = [
            f"samples {self.samples} ({self.rows} equations), parameters {self.n_params} "
            f"({len(self.zero_cols)} structurally zero columns: {', '.join(self.zero_cols) or 'none'})",
            f"rank (σ/σ_max > {RANK_RTOL:g}): {self.rank} identifiable base parameters of {self.n_params}",
            f"condition number of the column-scaled regressor: {self.cond:.4g} over the base parameters "
            f"(σ_max/σ_min of all non-zero columns: {self.cond_full:.4g})",
            "singular values (scaled): " + " ".join(f"{x:.3g}" for x in self.singular),
            "residual RMS per joint (duty): " + " ".join(f"{x:.2e}" for x in self.residual_rms),
        ]
        for k, v in self.residual_rms_by_kind.items():
            lines.append(f"  {k:6s}: " + " ".join(f"{x:.2e}" for x in v))
        if self.band_vel > 0:
            lines.append(f"stiction band |q̇| < {self.band_vel:g} rad/s (ff_c from the sliding equations only): "
                         f"equations in it per joint " + " ".join(str(int(x)) for x in self.band_rows)
                         + "; its own Coulomb term (duty, not written): "
                         + " ".join(f"{x:.2e}" for x in self.band_coulomb))
        lines.append("friction / back-EMF / inertia (value ± standard error):")
        weak = []
        for key, unit in (("ff_v", "duty·s/rad"), ("ff_c", "duty"), ("ff_a", "duty·s²/rad")):
            v, e = self.ff(key), self.ff_stderr(key)
            lines.append(f"  {key:5s} [{unit}]: " + "  ".join(f"{a:.5g}±{b:.1g}" for a, b in zip(v, e)))
            weak += [f"{key}[{j + 1}]" for j in range(N_JOINTS) if not (v[j] > 0 and e[j] < WEAK_REL * v[j])]
        if weak:
            lines.append(f"  POORLY DETERMINED (not identifiable alone, ≤ 0, or a standard error over "
                         f"{100 * WEAK_REL:.0f} %): "
                         + ", ".join(weak) + " — excite those joints (sweeps) before using them")
        lines.append("gravity base parameters (QR pivot column = the combination: value ± standard error, "
                     "kg / kg·m):")
        for k, (nm, v, e) in enumerate(zip(self.base_cols, self.base_values, self.base_stderr)):
            if nm.startswith("ff_"):
                continue
            rel = f" ({100 * e / abs(v):.2g} %)" if v else ""
            terms = [(c, names[i]) for i, c in enumerate(self.base_map[k]) if abs(c) > 1e-6]
            expr = " ".join(f"{'+' if c > 0 else '−'} {abs(c):.4g}·{n}" if abs(c - 1) > 1e-9 else f"+ {n}"
                            for c, n in terms).lstrip("+ ")
            lines.append(f"  {nm:6s} {v: .6g} ± {e:.2g}{rel}   = {expr}")
        lines.append("min-norm θ_g [m kg, hx hy hz kg·m] per link:")
        for i, row in enumerate(self.gravity):
            lines.append(f"  link {i + 1}: " + " ".join(f"{x: .5f}" for x in row))
        return "\n".join(lines)


def _band_split(W: np.ndarray, s: Samples, ff_c_vel: np.ndarray, band_vel: float) -> np.ndarray:
    """Move the Coulomb entries of the equations in the stiction band (|q̇_j| < band_vel)
    out of ff_c's columns of ``W`` (in place) into the returned per-joint nuisance columns
    B (6n, 6): B[:, j] = sat(q̇_j/ff_c_vel_j) on joint j's band equations, else 0."""
    n = len(s)
    B = np.zeros((n, N_JOINTS, N_JOINTS))
    if band_vel > 0:
        low = np.abs(s.qd) < band_vel
        ramp = np.clip(s.qd / ff_c_vel, -1.0, 1.0) * low
        B[:, np.arange(N_JOINTS), np.arange(N_JOINTS)] = ramp
        W3 = W.reshape(n, N_JOINTS, -1)
        W3[:, :, 30:36] *= ~low[:, :, None]
    return B.reshape(n * N_JOINTS, N_JOINTS)


def _project_out(B: np.ndarray, *arrays: np.ndarray) -> list[np.ndarray]:
    """The arrays with the columns of B projected out (B's columns have disjoint supports,
    one joint's band equations each, so they are orthogonal): partial regression
    (Frisch–Waugh–Lovell), the same θ and residual as fitting [W | B] jointly."""
    out = [np.array(a, float, copy=True) for a in arrays]
    for j in range(B.shape[1]):
        idx = np.flatnonzero(B[:, j])
        if not len(idx):
            continue
        b = B[idx, j]
        bb = float(b @ b)
        for a in out:
            a[idx] -= np.outer(b, b @ a[idx]) / bb if a.ndim == 2 else b * (b @ a[idx]) / bb
    return out


def fit(s: Samples, ff_tau, ff_c_vel=None, *, weighted: bool = True, band_vel: float = BAND_VEL) -> Fit:
    """Least squares u = W·θ (:func:`regressor`), rank by SVD, base parameters by QR.

    ``band_vel`` (rad/s, :data:`BAND_VEL`; 0: none): equations with |q̇_j| below it carry
    a Coulomb nuisance c_j·sat(q̇_j/ff_c_vel_j) of their own instead of ff_c_j's; it is
    projected out (the per-joint weights are constant on a joint's equations, so the
    projection and the weighting commute) and reported, not written."""
    from scipy.linalg import qr

    validate_samples(s)
    ff_tau = np.asarray(ff_tau, float)
    ff_c_vel = np.full(N_JOINTS, FF_C_VEL) if ff_c_vel is None else np.asarray(ff_c_vel, float)
    if ff_tau.shape != (N_JOINTS,) or not np.all(np.isfinite(ff_tau)) or np.any(ff_tau == 0):
        raise IdentifyError(f"ff_tau must be {N_JOINTS} finite non-zero numbers (duty per N·m), got {ff_tau!r}")
    if ff_c_vel.shape != (N_JOINTS,) or not np.all(ff_c_vel > 0):
        raise IdentifyError(f"ff_c_vel must be {N_JOINTS} numbers > 0 (rad/s), got {ff_c_vel!r}")
    if not (math.isfinite(band_vel) and band_vel >= 0):
        raise IdentifyError(f"the stiction band must be a speed ≥ 0 (rad/s), got {band_vel!r}")
    W_full = regressor(s, ff_tau, ff_c_vel)
    B = _band_split(W_full, s, ff_c_vel, band_vel)
    y_full = s.u.reshape(-1)
    W, y = _project_out(B, W_full, y_full)
    n_band = int(np.count_nonzero(np.any(B != 0, axis=0)))
    n_par = W.shape[1]
    names = param_names()
    joint_of_row = np.tile(np.arange(N_JOINTS), len(s))
    weights = np.ones(len(y))
    for _pass in range(2 if weighted else 1):
        Ww, yw = W * weights[:, None], y * weights
        col = np.linalg.norm(Ww, axis=0)
        nz = col > 1e-12 * col.max()
        D = np.where(nz, col, 1.0)
        Ws = (Ww / D)[:, nz]
        # one QR of [Ws | y] carries everything the least squares needs: Ws = Q·R,
        # c = Qᵀy; the SVD, the pivoting and the dependencies are then those of R (m×m)
        Ra = np.linalg.qr(np.column_stack([Ws, yw]), mode="r")
        m = Ws.shape[1]
        R, c = Ra[:m, :m], Ra[:m, m]
        Ur, S, Vt = np.linalg.svd(R)
        r = int(np.sum(S > RANK_RTOL * S[0]))
        z = Vt[:r].T @ ((Ur[:, :r].T @ c) / S[:r])
        theta_s = np.zeros(n_par)
        theta_s[nz] = z
        theta = theta_s / D
        res = y - W @ theta  # = the residual of the joint fit [W | B] (partial regression)
        dof = max(len(y) - r - n_band, 1)
        sigma2 = float(np.sum((res * weights) ** 2) / dof)
        rms = np.array([np.sqrt(np.mean(res[joint_of_row == j] ** 2)) for j in range(N_JOINTS)])
        weights = 1.0 / np.maximum(rms[joint_of_row], 1e-9)
    # min-norm in physical units: remove the null-space component (zero columns stay 0)
    Nn = np.zeros((n_par, Vt.shape[0] - r))
    Nn[nz] = Vt[r:].T
    Nn = Nn / D[:, None]
    if Nn.shape[1]:
        theta = theta - Nn @ np.linalg.lstsq(Nn, theta, rcond=None)[0]
    # covariance (σ² from the weighted residual; optimistic: the filtered, closed-loop
    # residual is not white): σ²·V_r S_r⁻² V_rᵀ in scaled coordinates, projected like θ
    cov_s = (Vt[:r].T / S[:r] ** 2) @ Vt[:r]
    C = np.zeros((n_par, n_par))
    C[np.ix_(nz, nz)] = cov_s * sigma2
    C = C / D[:, None] / D[None, :]
    if Nn.shape[1]:
        Pm = np.eye(n_par) - Nn @ np.linalg.pinv(Nn)
        C = Pm @ C @ Pm.T
    stderr = np.sqrt(np.clip(np.diag(C), 0, None))
    # a parameter the null space touches is not determined on its own (only in combination)
    alone = np.zeros(n_par, bool)
    alone[nz] = np.linalg.norm(Vt[r:].T, axis=1) < 1e-6 if r < Vt.shape[0] else True
    stderr[~alone] = np.nan
    # base parameters: QR with column pivoting picks r independent columns; the others are
    # combinations of them (W_d = W_b·K_d), so β = θ_b + K_d·θ_d is what the data fix
    # (pivoting R gives the choice pivoting Ws would: same Gram matrix)
    _, _, piv = qr(R, pivoting=True)
    cols = np.flatnonzero(nz)
    b_loc = np.sort(piv[:r])
    d_loc = np.setdiff1d(np.arange(m), b_loc)
    b_idx, d_idx = cols[b_loc], cols[d_loc]
    Kd = np.zeros((r, len(d_idx)))
    if len(d_idx):
        Kd = np.linalg.lstsq(R[:, b_loc], R[:, d_loc], rcond=None)[0]  # scaled coordinates
        Kd = Kd * D[d_idx][None, :] / D[b_idx][:, None]  # W_d = W_b·Kd in physical units
        Kd[np.abs(Kd) < 1e-9] = 0.0
    base_map = np.zeros((r, n_par))
    base_map[np.arange(r), b_idx] = 1.0
    base_map[:, d_idx] = Kd
    base_vals = base_map @ theta
    base_se = np.sqrt(np.clip(np.diag(base_map @ C @ base_map.T), 0, None))
    by_kind = {}
    kinds = np.repeat(s.kind, N_JOINTS)
    for k in ("static", "sweep"):
        m = kinds == k
        if m.any():
            by_kind[k] = np.array([np.sqrt(np.mean(res[m & (joint_of_row == j)] ** 2)) for j in range(N_JOINTS)])
    # the band's own Coulomb terms: least squares of B on what θ leaves (B's columns are disjoint)
    rest = y_full - W_full @ theta
    bb = np.sum(B * B, axis=0)
    band_c = np.where(bb > 0, (B * rest[:, None]).sum(axis=0) / np.where(bb > 0, bb, 1.0), 0.0)
    band_rows = np.array([int(np.count_nonzero(np.abs(s.qd[:, j]) < band_vel)) for j in range(N_JOINTS)])
    return Fit(theta=theta, stderr=stderr, ff_tau=ff_tau, ff_c_vel=ff_c_vel, rank=r, n_params=n_par,
               cond=float(S[0] / S[r - 1]), cond_full=float(S[0] / S[-1]), singular=S,
               base_cols=[names[i] for i in b_idx], base_values=base_vals, base_stderr=base_se,
               base_map=base_map, residual_rms=np.sqrt(np.array([np.mean(res[joint_of_row == j] ** 2)
                                                                 for j in range(N_JOINTS)])),
               residual_rms_by_kind=by_kind, rows=len(y), samples=len(s),
               zero_cols=[names[i] for i in np.flatnonzero(~nz)], band_vel=float(band_vel),
               band_coulomb=band_c, band_rows=band_rows)


def versus_model(f: Fit, plant=None, *, payload_scale: float = 1.0, friction_scale: float = 1.0,
                 n_poses: int = 200, seed: int = 99) -> str:
    """How far the fit is from the MuJoCo model it was run on (SIL/emulated plant only):
    g(q) at ``n_poses`` held-out random poses, the gravity base parameters, and ff_v,
    ff_c, ff_a against :func:`datasheet` (ff_a: rotor + the link's M_jj at SWEEP_POSE,
    which is what the sweeps of joint j see: M_jj does not depend on q_j)."""
    p = _params(plant)
    links = true_links(p, payload_scale=payload_scale)
    dyn = dynamics.Dynamics(links)
    qs = random_poses(n_poses, seed)
    g = np.array([dyn.gravity(q) for q in qs])
    e = np.array([f.gravity_torque(q, dyn) for q in qs]) - g
    rms_g, rms_e = np.sqrt(np.mean(g ** 2, 0)), np.sqrt(np.mean(e ** 2, 0))
    ds = datasheet(p, friction_scale=friction_scale)
    ff_a = ds["ff_a"] + ds["ff_tau"] * np.diag(dyn.mass_matrix(np.array(SWEEP_POSE)))
    truth = f.base_map @ np.concatenate([dynamics.gravity_params(links).ravel(), ds["ff_v"], ds["ff_c"], ff_a])
    pct = lambda a, b: "  ".join(f"{100 * (x / y - 1):+.1f}" for x, y in zip(a, b))  # noqa: E731
    lines = [f"versus the MuJoCo model (payload ×{payload_scale:g}, friction ×{friction_scale:g}), "
             f"{n_poses} held-out poses (seed {seed}):",
             "  g(q) RMS error per joint (N·m): " + " ".join(f"{x:.4f}" for x in rms_e),
             "  g(q) RMS per joint (N·m):       " + " ".join(f"{x:.4f}" for x in rms_g),
             "  relative (joints 2–6, %):       " + " ".join(f"{100 * a / b:.2f}" for a, b in zip(rms_e[1:], rms_g[1:])),
             f"  g(q) max error (N·m): {np.abs(e).max():.4f}",
             "  gravity base parameters (identified / model):"]
    for nm, v, t in zip(f.base_cols, f.base_values, truth):
        if not nm.startswith("ff_"):
            lines.append(f"    {nm:5s} {v: .5f} / {t: .5f}  (Δ {v - t:+.1e})")
    lines += ["  ff_v vs datasheet (%): " + pct(f.ff("ff_v"), ds["ff_v"]),
              "  ff_c vs datasheet (%): " + pct(f.ff("ff_c"), ds["ff_c"]),
              "  ff_a vs ff_tau·(J_M·G² + M_jj(SWEEP_POSE)) (%): " + pct(f.ff("ff_a"), ff_a)]
    return "\n".join(lines)


# ----------------------------------------------------------------------------- file

def _fmt(x: float) -> str:
    return repr(float(x))


def feedforward_toml(f: Fit, ff_a: bool = True) -> str:
    """The ``[feedforward]`` section (docs/tables.md): lists of six per joint,
    ``gravity`` six rows [m, hx, hy, hz] (kg, kg·m, D-H frame i)."""
    lst = lambda v: "[" + ", ".join(_fmt(x) for x in v) + "]"  # noqa: E731
    out = ["[feedforward]",
           "# identified by beearm identify (docs/identification.md); gravity: min-norm least squares —",
           "# only the base combinations are identified, the torque g(q) = Y_g(q)·θ_g is right for every q",
           "gravity = ["]
    out += [f"    {lst(row)},  # link {i + 1}: m kg, hx hy hz kg·m (D-H frame {i + 1})"
            for i, row in enumerate(f.gravity)]
    out += ["]",
            f"ff_tau = {lst(f.ff_tau)}  # duty/(N·m), known (datasheet or the user's file), not fitted",
            f"ff_v = {lst(f.ff('ff_v'))}  # duty·s/rad",
            f"ff_c = {lst(f.ff('ff_c'))}  # duty",
            f"ff_c_vel = {lst(f.ff_c_vel)}  # rad/s, fixed",
            f"ff_a = {lst(f.ff('ff_a') if ff_a else np.zeros(N_JOINTS))}  # duty·s²/rad"]
    return "\n".join(out) + "\n"


_SECTION = re.compile(r"^\s*\[([^\]]+)\]\s*(#.*)?$")


def merge_text(base_text: str, section: str) -> str:
    """``base_text`` (a controller parameter file) with its ``[feedforward]`` section
    replaced by ``section`` (or appended).  The section must sit before the ``[[joint]]``
    array in TOML only if it were a sub-table of it; a top-level table may go anywhere."""
    lines = base_text.splitlines()
    out, skip = [], False
    for line in lines:
        m = _SECTION.match(line)
        if m:
            skip = m.group(1).strip() == "feedforward"
        if not skip:
            out.append(line)
    text = "\n".join(out).rstrip() + "\n\n" + section
    return text


def write(f: Fit, out: Path, merge: Path | None = None, header: str = "") -> Path:
    """Write the parameter file: the section alone, or merged into ``merge``'s text."""
    sec = feedforward_toml(f)
    if merge is not None:
        try:
            base = Path(merge).read_text(encoding="utf-8")
            tomllib.loads(base)
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise IdentifyError(f"--merge {merge}: {exc}") from None
        text = merge_text(base, sec)
    else:
        text = sec
    if header:
        text = "".join(f"# {h}\n" for h in header.splitlines()) + text
    tomllib.loads(text)  # what we write parses
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text, encoding="utf-8")
    return out


def read_feedforward(path: Path) -> dict:
    """The [feedforward] section of a parameter file as arrays (IdentifyError if malformed)."""
    try:
        doc = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise IdentifyError(f"{path}: {exc}") from None
    ff = doc.get("feedforward")
    if not isinstance(ff, dict):
        raise IdentifyError(f"{path}: no [feedforward] section")
    out = {}
    for k, v in ff.items():
        a = np.asarray(v, float)
        if k == "gravity" and a.shape != (N_JOINTS, 4) or k != "gravity" and a.shape != (N_JOINTS,):
            raise IdentifyError(f"{path}: feedforward.{k} has shape {a.shape}")
        out[k] = a
    return out


# ----------------------------------------------------------------------------- the whole thing

def controller_table(merge: Path | None) -> tuple[str, bytes]:
    """(kind, image) the identification runs with: the ``merge`` file's controller, else
    EXCITATION_TABLE (host/beearm/data/identify_pid.toml)."""
    path = Path(merge) if merge is not None else EXCITATION_TABLE
    try:
        p = tables.load_params(path)
        return p["kind"], tables.encode(tables.from_params(p))
    except (tables.ParamError, KeyError) as exc:
        raise IdentifyError(f"controller parameter file {path}: {exc}") from None


def run_excitation(specs: list[RunSpec], out_dir: Path | None = None, **run_kw) -> list[hil.RunResult]:
    results = []
    for s in specs:
        kw = dict(run_kw)
        if out_dir is not None:
            kw.update(out=Path(out_dir) / f"{s.name}.npz", workdir=Path(out_dir) / "work")
        results.append(hil.run(s, **kw))
    return results


def identify(results, plant=None, ff_tau=None, ff_c_vel=None, band_vel: float = BAND_VEL) -> Fit:
    """Fit the logs of :func:`run_excitation` (RunResults or (log, meta) pairs)."""
    p = _params(plant)
    parts = []
    for r in results:
        log, meta = (r.log, r.meta) if isinstance(r, hil.RunResult) else r
        parts.append(samples(log, meta, p))
    ds = datasheet(p)
    return fit(Samples.concat(parts), ds["ff_tau"] if ff_tau is None else ff_tau,
               ds["ff_c_vel"] if ff_c_vel is None else ff_c_vel, band_vel=band_vel)
