"""Feedforward study harness (issue #13): the firmware's own control tick (libbeearm.so via
beearm.ctrl_native.NativeCtrl, table parsed by bk_table_parse) closed around the Python
MuJoCo plant (beearm.sim.plant.Plant) tick by tick, with the board's integer conversions
(armio counts -> Q16.16, duty -> PWM counts -> Q1.15 -> volts, as beearm.tuning._episode)
and a duty offset u_ff (Q16.16) added OUTSIDE the firmware after bk_ctrl_step.

References are the firmware's own set-point streams, taken from a fw-host SIL run
(`beearm hil --experiment circle|square --kinds fopid`, committed tuned table): the log's
q_target per tick.  Metrics: beearm.metrics on a log with the same fields.
"""
from __future__ import annotations

import ctypes as C
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from beearm import armconfig, hil, metrics
from beearm import tables as T
from beearm.ctrl import config_from_table
from beearm.ctrl_native import NativeCtrl, sizeof
from beearm.hw import regmap
from beearm.sim.plant import Plant
from beearm.sim.params import load as load_plant

HERE = Path(__file__).resolve().parent
ARM_TICK = 2
TERMS = ("bemf", "visc", "grav", "coul", "inert", "cor", "dref")


def load_ref(kind: str):
    """(q_target (n, 6) rad, meta, hil log) of the baseline fw-host run."""
    p = HERE / f"base_hil_{kind}" / f"{kind}-fopid.npz"
    log, meta = hil.load(p)
    return np.asarray(log["q_target"], float), meta, log


# ----------------------------------------------------------------------------- tables

def table_params(d_on_measurement=None, gain_scale=None, ki_scale=None, kp_scale=None, kd_scale=None,
                 path=None) -> dict:
    """The committed tuned FOPID parameter dict with optional changes."""
    p = T.load_params(path or T.TUNED_FILES["fopid"])
    if d_on_measurement is not None:
        p["defaults"]["d_on_measurement"] = bool(d_on_measurement)
    for j in p["joint"]:
        for key, s in (("kp", kp_scale), ("ki", ki_scale), ("kd", kd_scale)):
            s = s if s is not None else gain_scale
            if s is not None:
                j[key] = float(j[key]) * (s[int(j["name"][1]) - 1] if hasattr(s, "__len__") else s)
    return p


def make_ctrl(p: dict) -> NativeCtrl:
    t = T.from_params(p)
    img = T.encode(t)
    return NativeCtrl.from_image(img)   # the firmware's parser accepts it


# ----------------------------------------------------------------------------- model FF

@dataclass
class FFModel:
    """Nominal model of the arm + drives (plant.toml, payload 1, friction 1), from which
    the feedforward duty is computed.  ``scale`` multiplies each term (parameter error)."""
    params: object = None

    def __post_init__(self):
        import mujoco
        self.mj = mujoco
        self.p = self.params or load_plant()
        self.plant = Plant(self.p)
        self.m, self.d = self.plant.model, self.plant.data
        p = self.p
        self.G = np.array([j.gear for j in p.joints])
        mot = [p.motor(i) for i in range(6)]
        self.Kt = np.array([m.kt for m in mot])
        self.Ke = np.array([m.ke for m in mot])
        self.R = np.array([m.resistance for m in mot])
        self.L = np.array([m.inductance for m in mot])
        self.Vb = p.v_bus
        self.c_tau = self.R / (self.Kt * self.G * self.Vb)          # duty per N·m at the joint
        self.ke_v = self.Ke * self.G / self.Vb                      # duty per rad/s (back-EMF)
        self.b_v = np.array([m.viscous for m in mot]) * self.G ** 2 + np.array([j.gear_viscous for j in p.joints])
        self.f_c = np.array([m.coulomb for m in mot]) * self.G + np.array([j.gear_coulomb for j in p.joints])

    def grav(self, q):
        out = np.empty_like(q)
        d = self.d
        for k in range(len(q)):
            d.qpos[:] = q[k]; d.qvel[:] = 0; d.qacc[:] = 0
            self.mj.mj_forward(self.m, d)  # positions + bias
            out[k] = d.qfrc_bias
        return out

    def dyn(self, q, qd, qdd):
        """(gravity, M·qdd incl. armature, Coriolis/centrifugal) in N·m."""
        g = np.empty_like(q); Mq = np.empty_like(q); c = np.empty_like(q)
        d, m, mj = self.d, self.m, self.mj
        tmp = np.zeros(6)
        for k in range(len(q)):
            d.qpos[:] = q[k]; d.qvel[:] = 0
            mj.mj_forward(m, d)
            g[k] = d.qfrc_bias
            mj.mj_mulM(m, d, tmp, np.ascontiguousarray(qdd[k]))
            Mq[k] = tmp
            d.qvel[:] = qd[k]
            mj.mj_forward(m, d)
            c[k] = d.qfrc_bias - g[k]
        return g, Mq, c

    def terms(self, qr, qdr, qddr, coul_eps=0.02):
        """Every FF term as a duty (n, 6)."""
        g, Mq, c = self.dyn(qr, qdr, qddr)
        ct = self.c_tau
        # constant diagonal inertia (armature + link inertia at the home pose): the cheap variant
        self.d.qpos[:] = (0.0, -0.4, 0.0, -0.9, 0.0, 0.0); self.mj.mj_forward(self.m, self.d)
        self.J_diag = np.zeros(6); _r = np.zeros(6)
        for _i in range(6):
            _e = np.zeros(6); _e[_i] = 1.0; self.mj.mj_mulM(self.m, self.d, _r, _e); self.J_diag[_i] = _r[_i]
        return {"inert_diag": ct * self.J_diag * qddr,"bemf": self.ke_v * qdr, "visc": ct * self.b_v * qdr, "grav": ct * g,
                "coul": ct * self.f_c * np.tanh(qdr / coul_eps), "inert": ct * Mq, "cor": ct * c,
                "_tau_g": g, "_tau_m": Mq}


def ref_derivs(q_target, smooth: bool, lead: float = 0.0, ts=1e-3):
    """(q, q̇, q̈) of the reference at t = (k + lead)·Ts.  Raw steps (smooth=False) carry
    no planned velocity (target_joint): q̇ = q̈ = 0."""
    q = q_target.copy()
    first = np.nonzero(np.all(np.isfinite(q), axis=1))[0][0]
    q[:first] = q[first]
    if not smooth:
        return q, np.zeros_like(q), np.zeros_like(q)
    from refgen import circle_ref
    q, qd, qdd, _, _ = circle_ref(q_target)   # the stream's double-precision q, q̇, q̈
    if lead:
        k = np.arange(len(q), dtype=float)
        sh = lambda a: np.stack([np.interp(k + lead, k, a[:, j]) for j in range(6)], axis=1)  # noqa: E731
        q, qd, qdd = sh(q), sh(qd), sh(qdd)
    return q, qd, qdd


# ----------------------------------------------------------------------------- the loop

def run(ctrl: NativeCtrl, q_target, meta, ff=None, dref=None, payload=1.0, friction=1.0):
    """Closed loop, tick by tick.  ``ff`` (n, 6) duty added after bk_ctrl_step (or None);
    ``dref`` (n, 6) rad/s: adds Kd_sched(k)·dref(k) (the derivative term's reference part,
    i.e. D on (q̇_ref − q̇) with D on measurement in the table).  Returns (log, meta)."""
    n = len(q_target)
    plant = Plant(payload_scale=payload, friction_scale=friction)
    q0 = np.asarray(meta["run"]["q0"] if "run" in meta else (0.0, -0.4, 0.0, -0.9, 0.0, 0.0), float)
    plant.reset(q0)
    K = np.array(armconfig.derive()["count_to_q16"], dtype=np.int64)
    shift = armconfig.K_SHIFT
    period = int(regmap.MAP.by_name["PWM0_PERIOD"].reset)
    gains_off = 6 * sizeof("fopid_state") + 6 * 4
    tgt16 = np.zeros((n, 6), np.int64)
    ok = np.all(np.isfinite(q_target), axis=1)
    tgt16[ok] = np.floor(q_target[ok] * 65536 + 0.5).astype(np.int64)
    ff16 = None if ff is None else np.floor(ff * 65536 + 0.5).astype(np.int64)
    Q = np.zeros((n, 6)); U = np.zeros((n, 6)); I = np.zeros((n, 6)); ST = np.zeros(n)
    for k in range(n):
        c = plant.counts.astype(np.int64)
        v = c * K
        meas = (v >> shift) + ((v >> (shift - 1)) & 1)
        Q[k] = plant.data.qpos
        if k >= ARM_TICK:
            if k == ARM_TICK:
                ctrl.reset()
            u = ctrl.step(tgt16[k], meas)
            if ff16 is not None:
                u = u + ff16[k]
            if dref is not None:
                kd = np.frombuffer(ctrl.state, dtype=np.int32, count=18, offset=gains_off).reshape(6, 3)[:, 2]
                u = u + np.floor(kd.astype(float) * dref[k] + 0.5).astype(np.int64)
            u = np.clip(u, -65536, 65536)
            d = np.clip((u * period >> 16) + ((u * period >> 15) & 1), -period, period)
            raw = np.sign(d) * (np.abs(d) * 32767 // period)
            duty = raw / 32768.0
            ST[k] = 1
        else:
            duty = np.zeros(6)
        U[k] = duty
        plant.advance(duty * plant.v_bus)
        I[k] = plant.current
    log = {"tick": np.arange(n), "time_s": np.arange(n) * 1e-3, "q": Q, "q_target": q_target,
           "duty_applied": U, "current": I, "state": ST}
    return log, meta


def measure(log, meta) -> dict:
    return metrics.metrics(log, meta)
