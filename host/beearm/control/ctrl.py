"""The six-joint control tick: bit-exact integer reference of ``fw/src/ctrl.c``.

Per tick and joint j (Q16.16 unless stated; see fw/include/beearm/ctrl.h):

    PID        gains = the table's fixed (Kp, Ki, Kd), orders λ = μ = 1
    FUZZY_PID  gains = fuzzy_j(e, ė) (beearm.control.fuzzy, Takagi–Sugeno), orders 1
    FOPID      gains = fuzzy_j(e, ė), fractional λ, μ — the paper's ABC-fuzzy FOPID
    e = sat(target − measured);  ė = sat((e − e_prev)·rate), rate = round(10⁹/ts_ns) Hz,
    ė = 0 on the first tick;  duty_j = fopid.step(...)  (±1.0 = full duty)

``CtrlConfig`` is what a validated table carries (kind, Ts, six FopidParams, six fuzzy
schedulers); ``Ctrl`` keeps the state.  The C twin through ctypes is
``beearm.native.ctrl.NativeCtrl`` (same constructor, same ``step``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from beearm import fixedpoint as fx
from beearm.control import fopid, fracop
from beearm.control import fuzzy as fz

JOINTS = 6
KIND_PID, KIND_FUZZY_PID, KIND_FOPID = 1, 2, 3   # BK_TABLE_KIND_* (host/beearm/tables.py)
KIND_NAMES = {KIND_PID: "PID", KIND_FUZZY_PID: "fuzzy-PID", KIND_FOPID: "ABC-fuzzy FOPID"}
SCHEDULED = (KIND_FUZZY_PID, KIND_FOPID)


@dataclass
class CtrlConfig:
    kind: int
    ts_ns: int
    joints: list[fopid.FopidParams]
    fuzzy: list | None = None          # list of beearm.control.fuzzy.Fuzzy for scheduled kinds

    def __post_init__(self):
        if self.kind not in KIND_NAMES:
            raise ValueError(f"controller kind {self.kind} not one of {sorted(KIND_NAMES)}")
        if not (10_000 <= self.ts_ns <= 10_000_000):
            raise ValueError(f"ts_ns {self.ts_ns} outside [10 µs, 10 ms]")
        if len(self.joints) != JOINTS:
            raise ValueError(f"need {JOINTS} joint controllers, got {len(self.joints)}")
        for j, p in enumerate(self.joints):
            st = fopid.validate(p)
            if st != fopid.OK:
                raise ValueError(f"joint {j}: {fopid.STATUS_NAMES[st]}")
            if self.kind != KIND_FOPID and (p.integral.n_sections or p.derivative.n_sections):
                raise ValueError(f"joint {j}: {KIND_NAMES[self.kind]} needs integer orders")
        if self.kind in SCHEDULED and (self.fuzzy is None or len(self.fuzzy) != JOINTS):
            raise ValueError(f"{KIND_NAMES[self.kind]} needs {JOINTS} fuzzy schedulers")

    @property
    def rate_hz(self) -> int:
        return (10 ** 9 + self.ts_ns // 2) // self.ts_ns


def config_from_table(t) -> CtrlConfig:
    """A decoded table (``beearm.tables.parse``) as the controller configuration."""

    joints, fz = [], []
    for j, jd in enumerate(t.joints):
        c = jd["controller"]
        ops = [fracop.FracopCoef(**{k: c[f"{op}.{k}"] for k in ("kind", "order", "n_sections", "gain_m",
                                                               "gain_shift", "b0", "b1", "a1")})
               for op in ("integral", "derivative")]
        joints.append(fopid.FopidParams(*ops, c["kp"], c["ki"], c["kd"], c["d_alpha"],
                                        c["d_source"], c["u_min"], c["u_max"], i_band=c["i_band"]))
        if t.kind in SCHEDULED:
            fz.append(t.fuzzy(j))
    return CtrlConfig(t.kind, t.ts_ns, joints, fz or None)


class Ctrl:
    """Reference controller state; ``step(target, measured) -> duty`` (six ints each)."""

    def __init__(self, cfg: CtrlConfig):

        self.cfg = cfg
        self._fz = fz
        self.params = fopid.ParamArrays.of(cfg.joints)
        self.reset()

    def reset(self) -> None:
        self.state = fopid.FopidState.zeros(JOINTS)
        self.e_prev = np.zeros(JOINTS, np.int64)
        self.gains = np.zeros((JOINTS, 3), np.int64)
        self.origin = np.zeros(JOINTS, np.int64)
        self.primed = False
        self._shifted = np.array([p.d_source != fopid.D_SOURCE_ERROR for p in self.cfg.joints])  # D sees the measurement

    def step(self, target, measured, u_ff=None, dq_ref=None) -> np.ndarray:
        """One tick; ``u_ff`` (feedforward duty) and ``dq_ref`` (set-point velocity), six
        Q16.16 ints or None (zero): bk_ctrl_step's ff argument."""
        target = np.asarray(target, dtype=np.int64)
        measured = np.asarray(measured, dtype=np.int64)
        cfg = self.cfg
        if cfg.kind in SCHEDULED:
            e = fx.sub_sat32(target, measured)
            de = fx.sat32((e - self.e_prev) * cfg.rate_hz) if self.primed else np.zeros_like(e)
            self.e_prev = e
            for j in range(JOINTS):
                self.gains[j] = self._fz.schedule(cfg.fuzzy[j], e[j:j + 1], de[j:j + 1])[0]
        else:
            self.gains[:] = [[p.kp, p.ki, p.kd] for p in cfg.joints]
        target, measured = self._shift(target, measured)
        self.primed = True
        return fopid.step(self.state, self.params, target, measured, self.gains, dq_ref, u_ff)

    def _shift(self, target, measured):
        """d_source MEASUREMENT/VELOCITY joints: relative to the first measurement after reset
        (ctrl.h).  ``target``/``measured`` (6,) for one tick or (n, 6) for n ticks."""
        if not self._shifted.any():
            return target, measured
        if not self.primed:
            first = measured if measured.ndim == 1 else measured[0]
            self.origin = np.where(self._shifted, first, 0)
        return (np.where(self._shifted, fx.sub_sat32(target, self.origin), target),
                np.where(self._shifted, fx.sub_sat32(measured, self.origin), measured))

    def run(self, target, measured, u_ff=None, dq_ref=None) -> np.ndarray:
        """n ticks at once: target/measured (n, 6) → duty (n, 6), identical to n ``step``
        calls.  The scheduler is memoryless, so the gains of all ticks are computed in one
        vectorised call per joint before the (sequential) controller loop."""
        target = np.asarray(target, dtype=np.int64)
        measured = np.asarray(measured, dtype=np.int64)
        n = target.shape[0]
        cfg = self.cfg
        if cfg.kind in SCHEDULED:
            e = fx.sub_sat32(target, measured)
            prev = np.vstack([self.e_prev[None, :], e[:-1]])
            de = fx.sat32((e - prev) * cfg.rate_hz)
            if not self.primed:
                de[0] = 0
            gains = np.stack([self._fz.schedule(cfg.fuzzy[j], e[:, j], de[:, j]) for j in range(JOINTS)],
                             axis=1)
            self.e_prev = e[-1].copy()
        else:
            gains = np.broadcast_to(np.array([[p.kp, p.ki, p.kd] for p in cfg.joints]), (n, JOINTS, 3))
        target, measured = self._shift(target, measured)
        self.primed = True
        duty = np.empty((n, JOINTS), np.int64)
        for k in range(n):
            duty[k] = fopid.step(self.state, self.params, target[k], measured[k], gains[k],
                                 None if dq_ref is None else dq_ref[k], None if u_ff is None else u_ff[k])
        self.gains = np.array(gains[-1])
        return duty
