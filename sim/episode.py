"""One closed-loop tuning episode in C (sim/cplant/episode.c): plant + the board's control
path + sums.

:func:`sums` steps the Python :class:`beearm.sim.plant.Plant`'s own MuJoCo model and data
(through the bindings' ``_address`` pointers) under the firmware's control path for
``len(target)`` ticks: the table the firmware's parser accepted and its fixed-point tick
(:class:`beearm.native.ctrl.NativeCtrl`'s C-owned buffers, ``NativeCtrl.from_image``),
sensing and actuation through the firmware's armio over the SIL bank model (the objects
fw-host links; ``make -C fw sil-io``).  It returns, with e_j(k) = q*_j(k) − c_j(k)/cpr_j
and t_k = (k + 1)·Ts (s),
  se  = Σ_k Σ_j e_j(k)²          in rad²  — the eq. 13 numerator of :mod:`beearm.tuning.problem`;
  ita = Σ_k t_k · Σ_j |e_j(k)|   in rad·s — times Ts, the ITAE integral (criterion "itae").
:func:`run` returns se alone; :func:`record` the per-tick duties and readings as well (the
test against fw-host's SIL log).  ``beearm.tuning.problem._episode`` (pure Python stepping, the
conversions written out as a reference) stays the reference;
``tests/tuning/test_tuning_episode.py`` holds the two to bit-identical sums.

The library is built on first use (gcc against the ``mujoco`` wheel's headers and
library, the firmware's ``libbeearm.so`` dynamically linked, and fw-host's armio and SIL
bank objects linked in), under a file lock, and rebuilt when episode.c, those objects,
the mujoco wheel or the headers it uses are newer than it.  Only the noise-free encoder
(the tuning plant's) is modelled.
"""

from __future__ import annotations

import ctypes as C
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from beearm.arm.dh import N_JOINTS
from beearm.native import build as fw_build
from beearm.native.ctrl import lib as ctrl_lib
from beearm.paths import BUILD, ROOT
from beearm.sim import cbuild

SOURCE = ROOT / "sim" / "cplant" / "episode.c"
LIB = BUILD / "sim" / "libepisode.so"
ABI = 4  # 2: ts argument and the ITAE accumulator; 3: the board's path (armio + SIL bank), records;
#         4: the set-point's velocity/acceleration and the table's feedforward (issue 13)
FW = ROOT / "fw"
HEADERS = [FW / "include" / "beearm" / "ctrl.h", FW / "include" / "beearm" / "feedforward.h",
           FW / "include" / "beearm" / "tables.h", FW / "runtime" / "armio.h", FW / "runtime" / "hal_sil.h"]


def build() -> Path:
    """Compile libepisode.so if it is missing or older than its sources (sim/cbuild.py);
    libbeearm.so is linked dynamically, only its prototypes are used; armio.o and
    hal_sil.o are fw-host's own objects."""

    fw = fw_build("host", "all", "sil-io")
    objs = [fw / "obj" / "posix" / "runtime" / f"{n}.o" for n in ("armio", "hal_sil")]
    for f in [fw / "libbeearm.so", *objs]:
        if not f.exists():
            raise RuntimeError(f"{f} was not built")
    mj, so = cbuild.mujoco_sdk("the episode")
    cflags, ldflags = cbuild.compile_flags(mj, so)
    return cbuild.build_if_stale(LIB, [SOURCE, *HEADERS, *objs], [
        "gcc", "-O2", "-std=c11", "-fPIC", "-shared", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror",
        "-Wconversion", *cflags, f"-I{FW / 'include'}", f"-I{FW / 'runtime'}", str(SOURCE), *map(str, objs),
        f"-L{fw}", "-l:libbeearm.so", f"-Wl,-rpath,{fw}", *ldflags, "-lm"])


@lru_cache(maxsize=None)
def lib() -> C.CDLL:

    ctrl_lib()  # libbeearm.so loaded first
    L = C.CDLL(str(build()))
    L.bk_episode_abi.restype = C.c_int
    if L.bk_episode_abi() != ABI:
        raise RuntimeError(f"{LIB} has ABI {L.bk_episode_abi()}, expected {ABI}: delete it to rebuild")
    P = C.POINTER
    L.bk_episode.argtypes = [C.c_void_p, C.c_void_p, C.c_int, C.c_double, P(C.c_double), C.c_void_p,
                             C.c_void_p, C.c_size_t, C.c_size_t, P(C.c_double), P(C.c_double), P(C.c_double),
                             P(C.c_double), P(C.c_int32),
                             C.c_uint32, C.c_double, P(C.c_double), P(C.c_double), P(C.c_int32),
                             P(C.c_int16), P(C.c_int32)]
    L.bk_episode.restype = C.c_int
    return L


def _f64(a, shape, what) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise ValueError(f"{what} must be finite with shape {shape}, got {a.shape}")
    return a


@dataclass
class Record:
    """Per tick k (rows) and joint: the controller's command ``duty`` (Q16.16, ±1.0 =
    full), the Q1.15 duty ``raw`` the bank drove over [k, k+1) (what fw-host sends the
    plant; 0 while disarmed), the angle ``measured`` the firmware read (Q16.16 rad)."""

    se: float
    ita: float
    duty: np.ndarray
    raw: np.ndarray
    measured: np.ndarray


def run(plant, ctrl, target, torque=None, target_vel=None, target_acc=None) -> float:
    """Σ squared error (rad²) of ``len(target)`` ticks (see :func:`sums`)."""
    return sums(plant, ctrl, target, torque, target_vel, target_acc)[0]


def sums(plant, ctrl, target, torque=None, target_vel=None, target_acc=None) -> tuple[float, float]:
    """(Σ squared error in rad², Σ_k t_k·Σ_j|e_j| in rad·s) of ``len(target)`` ticks from the
    plant's and ctrl's current state (the caller resets both); ``target`` (n, 6) rad,
    ``torque`` (n, 6) N·m or None; t_k = (k + 1)·plant Ts.  Armed from tick 0.
    The plant's MuJoCo state advances; its Python-side tick/counts do not (reset it next).
    ``target_vel``/``target_acc`` (n, 6) rad/s, rad/s² (None = 0): the profile's q̇, q̈,
    quantised like the target (rint·2^16) into the tick's d_source VELOCITY input and, with
    the target, the table's feedforward (bk_ff_step, as the runtime)."""
    r = _call(plant, ctrl, target, torque, 0, False, target_vel, target_acc)
    return r.se, r.ita


def record(plant, ctrl, target, torque=None, arm_at: int = 0, target_vel=None, target_acc=None) -> Record:
    """:func:`sums` with the per-tick records; drives off and no controller tick before
    ``arm_at`` (a disarmed runtime), the controller reset at ``arm_at`` (arming)."""
    return _call(plant, ctrl, target, torque, arm_at, True, target_vel, target_acc)


def _call(plant, ctrl, target, torque, arm_at: int, keep: bool, target_vel=None, target_acc=None) -> Record:
    if plant.encoders.config.noise_counts or plant.encoders.config.miss_prob or plant.encoders.config.latency_ticks:
        raise ValueError("the C episode models the ideal encoder only")
    tgt = np.ascontiguousarray(target, dtype=np.float64)
    n = tgt.shape[0] if tgt.ndim == 2 else -1
    tgt = _f64(tgt, (n, N_JOINTS), "target")
    trq = None if torque is None else _f64(torque, (n, N_JOINTS), "torque")
    vel = None if target_vel is None else _f64(target_vel, (n, N_JOINTS), "target_vel")
    acc = None if target_acc is None else _f64(target_acc, (n, N_JOINTS), "target_acc")
    if not 0 <= arm_at <= n:
        raise ValueError(f"arm_at must be in 0..{n}, got {arm_at}")
    cpr = _f64(plant.counts_per_rad, (N_JOINTS,), "counts_per_rad")
    c0 = np.ascontiguousarray(plant.counts, dtype=np.int32)
    se, ita = C.c_double(), C.c_double()
    P = C.POINTER
    duty = np.zeros((n, N_JOINTS), np.int32) if keep else None
    raw = np.zeros((n, N_JOINTS), np.int16) if keep else None
    meas = np.zeros((n, N_JOINTS), np.int32) if keep else None
    out = lambda a, t: None if a is None else a.ctypes.data_as(P(t))  # noqa: E731
    rc = lib().bk_episode(plant.model._address, plant.data._address, int(plant.params.substeps),
                          float(plant.v_bus), cpr.ctypes.data_as(P(C.c_double)), C.addressof(ctrl.state),
                          C.addressof(ctrl.table), n, int(arm_at), tgt.ctypes.data_as(P(C.c_double)),
                          None if vel is None else vel.ctypes.data_as(P(C.c_double)),
                          None if acc is None else acc.ctypes.data_as(P(C.c_double)),
                          None if trq is None else trq.ctypes.data_as(P(C.c_double)),
                          c0.ctypes.data_as(P(C.c_int32)), int(plant.ts_ns), float(plant.params.ts), C.byref(se),
                          C.byref(ita), out(duty, C.c_int32), out(raw, C.c_int16), out(meas, C.c_int32))
    if rc != 0:
        raise ValueError(f"bk_episode refused its arguments ({rc})")
    return Record(se.value, ita.value, duty, raw, meas)
