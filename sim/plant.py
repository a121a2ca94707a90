"""The plant: MuJoCo arm + H-bridges + encoders behind a per-tick step API.

One control tick (default Ts = 1 ms, ``[simulation] ts`` in plant.toml):

    v_j   = V_bus · clip(duty_j, −1, 1) · enable_j      (terminal voltage, V)
    for s in 1..substeps:  mj_step                      (timestep Ts/substeps, v held)
    tick += 1;  counts = encoders.sample(q)             (state at t = tick·Ts)

i.e. the H-bridge delivers the PWM's average voltage (the PWM period, tens of µs, is far
below the mechanical time constants and comparable to the 0.1 ms electrical one, so the
averaged model is the right one at this tick rate), zero-order held over the tick like
the FPGA's double-buffered duty registers.  Substeps: the default 2 (0.5 ms) with
MuJoCo's ``implicitfast`` integrator; the winding current (inductance) is integrated by
MuJoCo's exact first-order update, so it stays stable at any step.  Accuracy: first
order in the step, ≈ 1 mrad over 0.3 s of open-loop drive at the default (docs/plant.md,
tested); raise ``substeps`` for accuracy studies.

Safe state: enable 0 (or :meth:`safe`) puts 0 V on the motor — the bridge's low side
shorts the winding (dynamic braking): no drive torque; a moving motor is braked by its
own back-EMF (−K²ω/R), it is never driven.  This is the state the server falls back to.

Sim time is exact: ``sim_time = tick · Ts`` (``sim_time_ns`` = tick · Ts in integer ns),
never an accumulated float sum.  Determinism: same construction arguments and the same
sequence of reset/step inputs give bit-identical outputs (MuJoCo is single-threaded and
deterministic; the encoder noise has its own seeded generator).

Robustness knobs (construction time): ``payload_scale`` (× nominal payload mass) and
``friction_scale`` (× every friction term) for the ±50 % runs; ``encoder`` for noise,
missed counts and latency (see ``beearm.sim.sensors``); ``gravity=False`` for tests.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from beearm.arm.dh import N_JOINTS
from beearm.sim import model as arm_model
from beearm.sim.params import PlantParams, load
from beearm.sim.sensors import EncoderConfig, Encoders


class Sense(NamedTuple):
    tick: int
    sim_time: float  # s
    counts: np.ndarray  # int32 (N,): the wrapped 32-bit counter registers


class PlantInputError(ValueError):
    """A duty/enable/q0 vector the plant refuses (the plant is left unpowered)."""


_MASKS = np.array([[(m >> j) & 1 for j in range(N_JOINTS)] for m in range(1 << N_JOINTS)], dtype=float)


def _enable_mask(enables) -> np.ndarray:
    if isinstance(enables, (int, np.integer)) and not isinstance(enables, bool):
        if not 0 <= int(enables) < (1 << N_JOINTS):
            raise PlantInputError(f"enable bitmask {enables!r} outside 0..{(1 << N_JOINTS) - 1}")
        return _MASKS[int(enables)]
    e = np.asarray(enables)
    if e.shape != (N_JOINTS,):
        raise PlantInputError(f"enables must be a bitmask or {N_JOINTS} booleans, got shape {e.shape}")
    if e.dtype != bool and not np.all((e == 0) | (e == 1)):
        raise PlantInputError(f"enables must be 0/1, got {e!r}")
    return e.astype(float)


class Plant:
    def __init__(
        self,
        params: PlantParams | None = None,
        *,
        ts: float | None = None,
        substeps: int | None = None,
        payload_scale: float = 1.0,
        friction_scale: float = 1.0,
        encoder: EncoderConfig | None = None,
        gravity: bool = True,
    ):
        import mujoco

        self._mj = mujoco
        p = params or load()
        if ts is not None or substeps is not None:
            p = p.with_overrides(ts=p.ts if ts is None else float(ts), substeps=p.substeps if substeps is None else int(substeps))
        if not (p.ts > 0 and math.isfinite(p.ts)) or p.substeps < 1:
            raise ValueError(f"need ts > 0 and substeps ≥ 1, got {p.ts!r}, {p.substeps!r}")
        self.ts_ns = round(p.ts * 1e9)
        if abs(self.ts_ns - p.ts * 1e9) > 1e-6 or self.ts_ns <= 0:
            raise ValueError(f"ts must be a whole number of nanoseconds, got {p.ts!r}")
        self.params = p
        self.payload_scale = payload_scale
        self.friction_scale = friction_scale
        self.xml = arm_model.build_xml(p, payload_scale=payload_scale, friction_scale=friction_scale)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        if not gravity:
            self.model.opt.gravity[:] = 0.0
        self.data = mujoco.MjData(self.model)
        self.limits = np.array(self.model.jnt_range, dtype=float)
        self.v_bus = p.v_bus
        self.counts_per_rad = np.array([p.counts_per_rad(i) for i in range(N_JOINTS)])
        self._kt = np.array([p.motor(i).kt for i in range(N_JOINTS)])
        self.encoders = Encoders(self.counts_per_rad, encoder)
        self._ee = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, arm_model.EE_SITE)
        self.reset()

    # ------------------------------------------------------------------ state access
    @property
    def ts(self) -> float:
        return self.params.ts

    @property
    def q(self) -> np.ndarray:
        return self.data.qpos.copy()

    @property
    def qd(self) -> np.ndarray:
        return self.data.qvel.copy()

    @property
    def voltages(self) -> np.ndarray:
        return self.data.ctrl.copy()

    @property
    def motor_torque(self) -> np.ndarray:
        """Motor-shaft torque (N·m) of each dcmotor in the last step."""
        return self.data.actuator_force.copy()

    @property
    def current(self) -> np.ndarray:
        """Motor current (A) as the driver delivers it: torque / K_t.  (MuJoCo's winding-
        current state is not itself clamped by the current limit — only the torque is —
        so the state can read above I_max while the delivered torque is limited.)"""
        return self.data.actuator_force / self._kt

    @property
    def sim_time(self) -> float:
        return self.tick * self.params.ts

    @property
    def sim_time_ns(self) -> int:
        return self.tick * self.ts_ns

    def ee_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """End-effector position (mm) and rotation matrix (world frame) at the current q."""
        return self.data.site_xpos[self._ee] * 1000.0, self.data.site_xmat[self._ee].reshape(3, 3).copy()

    # ------------------------------------------------------------------ control
    def safe(self) -> None:
        """Unpower every drive (0 V on every motor); the next step runs unpowered."""
        self.data.ctrl[:] = 0.0

    def reset(self, q0=None) -> Sense:
        """Restart at rest at joint angles ``q0`` (rad, default zeros), tick 0, unpowered."""
        q = np.zeros(N_JOINTS) if q0 is None else np.asarray(q0, dtype=float)
        if q.shape != (N_JOINTS,) or not np.all(np.isfinite(q)):
            raise PlantInputError(f"q0 must be {N_JOINTS} finite angles (rad), got {q0!r}")
        if np.any(q < self.limits[:, 0]) or np.any(q > self.limits[:, 1]):
            raise PlantInputError(f"q0 {q} outside the joint limits {self.limits.tolist()}")
        self._mj.mj_resetData(self.model, self.data)
        self.data.qpos[:] = q
        self.data.eq_active[:] = 0
        self._mj.mj_forward(self.model, self.data)
        self.tick = 0
        self.counts = self.encoders.reset(q)
        return Sense(0, 0.0, self.counts.copy())

    def voltages_for(self, duties, enables) -> np.ndarray:
        """Terminal voltages for duties in [−1, 1] (clipped) and enables; PlantInputError
        (and the plant made safe) for a wrong shape or a non-finite duty."""
        d = np.asarray(duties, dtype=float)
        if d.shape != (N_JOINTS,) or not np.isfinite(d).all():
            self.safe()
            raise PlantInputError(f"duties must be {N_JOINTS} finite numbers, got {duties!r}")
        try:
            e = _enable_mask(enables)
        except PlantInputError:
            self.safe()
            raise
        return self.v_bus * np.minimum(np.maximum(d, -1.0), 1.0) * e

    def step(self, duties, enables) -> Sense:
        """Apply duties/enables for one tick; returns the sensed state at the new tick."""
        self.advance(self.voltages_for(duties, enables))
        return Sense(self.tick, self.sim_time, self.counts.copy())

    def advance(self, volts: np.ndarray) -> None:
        """One tick at terminal voltages ``volts`` already in [−V_bus, V_bus] (the
        plant server's path: its Q1.15 duties cannot be out of range or non-finite)."""
        self.data.ctrl[:] = volts
        self._mj.mj_step(self.model, self.data, self.params.substeps)
        self.tick += 1
        self.counts = self.encoders.sample(self.data.qpos)

    def lock(self, mask: int) -> None:
        """Hold the joints in bitmask ``mask`` at their current angles (equality
        constraints ``lock<i>``); 0 releases all.  For single-axis tests and stall checks."""
        for j in range(N_JOINTS):
            on = (mask >> j) & 1
            self.model.eq_data[j, 0] = self.data.qpos[j]
            self.data.eq_active[j] = on
