"""Plant parameters: load and validate ``sim/data/plant.toml`` (the one documented file).

Everything physical about the simulated arm except its geometry lives in that file:
motor constants (paper eqs. 33–36: J_M, B_M, K_M, K_b, R_a, gear ratio), gearhead
friction, encoder resolution, link masses, payload, bus voltage and the step settings.
The geometry is ``beearm.arm.dh.DH_TABLE``; joint limits belong to ``beearm.arm.kinematics``.

Conventions (see the file's header): SI units; motor quantities at the motor shaft,
gearhead quantities at the joint; ``gear`` = motor revolutions per joint revolution
(= 1/r of the paper's eq. 35, q = r·q_M).

Derived motor figures (pure DC-motor algebra, no MuJoCo involved), used by the model,
the tests and docs/plant.md:

* no-load speed at V (motor side, viscous but no Coulomb friction):
  ω_nl = K_t·V / (K_t·K_e + R·B_M)     → ω_nl ≈ V/K_b when B_M is negligible
* stall torque at V (motor side):  τ_st = min(K_t·V/R, K_t·I_max)
* mechanical time constant at no load: τ_m = J_M·R / (K_t·K_e)
* counts per joint revolution: 4 · CPR · gear

Bad files raise :class:`PlantParamsError` naming the key; nothing is silently defaulted.
"""

from __future__ import annotations

import math

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]
from dataclasses import dataclass, fields, replace
from pathlib import Path

from beearm.arm.dh import N_JOINTS

DEFAULT_PATH = Path(__file__).resolve().parent / "data" / "plant.toml"


class PlantParamsError(ValueError):
    """The plant parameter file is missing a key or holds an impossible value."""


@dataclass(frozen=True)
class Motor:
    kt: float  # N·m/A
    ke: float  # V·s/rad
    resistance: float  # Ω
    inductance: float  # H (0: algebraic current)
    rotor_inertia: float  # kg·m²
    viscous: float  # N·m·s/rad, motor side
    coulomb: float  # N·m, motor side
    current_limit: float  # A
    encoder_cpr: int  # lines per motor revolution

    def no_load_speed(self, volts: float) -> float:
        """Steady motor speed (rad/s) at terminal voltage ``volts``, viscous loss only."""
        return self.kt * volts / (self.kt * self.ke + self.resistance * self.viscous)

    def stall_torque(self, volts: float) -> float:
        """Motor-shaft torque (N·m) at zero speed, clamped by the driver current limit."""
        tau = self.kt * volts / self.resistance
        lim = self.kt * self.current_limit
        return max(-lim, min(lim, tau))

    def mech_time_constant(self) -> float:
        return self.rotor_inertia * self.resistance / (self.kt * self.ke)


@dataclass(frozen=True)
class Joint:
    motor: str
    gear: float
    gear_coulomb: float  # N·m at the joint
    gear_viscous: float  # N·m·s/rad at the joint
    housing_mass: float
    housing_radius: float
    housing_length: float
    tube_outer_d_mm: float
    tube_wall_mm: float
    distal_mass: float
    distal_radius: float


@dataclass(frozen=True)
class PlantParams:
    ts: float
    substeps: int
    integrator: str
    gravity: float
    v_bus: float
    motors: dict[str, Motor]
    joints: tuple[Joint, ...]
    payload_mass: float
    payload_radius: float
    tube_density: float

    def motor(self, i: int) -> Motor:
        """Motor of joint ``i`` (0-based)."""
        return self.motors[self.joints[i].motor]

    def counts_per_joint_rev(self, i: int) -> float:
        """Encoder counts per joint revolution: 4·CPR·gear (not an integer for a
        gearhead whose ratio is a fraction)."""
        return 4.0 * self.motor(i).encoder_cpr * self.joints[i].gear

    def counts_per_rad(self, i: int) -> float:
        """Encoder counts per radian of joint ``i``: 4·CPR·gear / 2π."""
        return 4.0 * self.motor(i).encoder_cpr * self.joints[i].gear / (2.0 * math.pi)

    def with_overrides(self, **kw) -> "PlantParams":
        return replace(self, **kw)


def _take(table: dict, key: str, where: str, kind=float, positive=False, nonneg=False):
    if key not in table:
        raise PlantParamsError(f"{where}: missing key '{key}'")
    raw = table[key]
    if kind is int:
        if not isinstance(raw, int) or isinstance(raw, bool):
            raise PlantParamsError(f"{where}.{key}: expected an integer, got {raw!r}")
        val = raw
    elif kind is float:
        if not isinstance(raw, (int, float)) or isinstance(raw, bool):
            raise PlantParamsError(f"{where}.{key}: expected a number, got {raw!r}")
        val = float(raw)
        if not math.isfinite(val):
            raise PlantParamsError(f"{where}.{key}: not finite ({raw!r})")
    else:
        if not isinstance(raw, str):
            raise PlantParamsError(f"{where}.{key}: expected a string, got {raw!r}")
        val = raw
    if positive and not val > 0:
        raise PlantParamsError(f"{where}.{key}: must be > 0, got {val!r}")
    if nonneg and not val >= 0:
        raise PlantParamsError(f"{where}.{key}: must be ≥ 0, got {val!r}")
    return val


def parse(doc: dict, n_joints: int) -> PlantParams:
    """Validate a parsed TOML document; ``n_joints`` is the D-H table's length."""
    for sect in ("simulation", "supply", "motor", "joint", "payload", "material"):
        if sect not in doc:
            raise PlantParamsError(f"missing section [{sect}]")
    sim, sup = doc["simulation"], doc["supply"]
    motors: dict[str, Motor] = {}
    for name, tab in doc["motor"].items():
        w = f"motor.{name}"
        vals = {}
        for f in fields(Motor):
            kind = int if f.name == "encoder_cpr" else float
            nonneg = f.name in ("inductance", "viscous", "coulomb")
            vals[f.name] = _take(tab, f.name, w, kind, positive=not nonneg, nonneg=nonneg)
        motors[name] = Motor(**vals)
    rows = doc["joint"]
    if len(rows) != n_joints:
        raise PlantParamsError(f"[[joint]]: {len(rows)} entries, the D-H table has {n_joints}")
    joints = []
    for i, tab in enumerate(rows):
        w = f"joint[{i + 1}]"
        vals = {}
        for f in fields(Joint):
            if f.name == "motor":
                vals["motor"] = _take(tab, "motor", w, str)
                if vals["motor"] not in motors:
                    raise PlantParamsError(f"{w}.motor: unknown motor class {vals['motor']!r}")
                continue
            positive = f.name in ("gear", "housing_mass", "housing_radius", "housing_length")
            vals[f.name] = _take(tab, f.name, w, float, positive=positive, nonneg=not positive)
        if vals["tube_outer_d_mm"] > 0 and not 0 < 2 * vals["tube_wall_mm"] <= vals["tube_outer_d_mm"]:
            raise PlantParamsError(f"{w}: tube wall must be in (0, outer_d/2]")
        joints.append(Joint(**vals))
    integrator = _take(sim, "integrator", "simulation", str)
    if integrator not in ("Euler", "implicit", "implicitfast", "RK4"):
        raise PlantParamsError(f"simulation.integrator: unknown integrator {integrator!r}")
    return PlantParams(
        ts=_take(sim, "ts", "simulation", positive=True),
        substeps=_take(sim, "substeps", "simulation", int, positive=True),
        integrator=integrator,
        gravity=_take(sim, "gravity", "simulation", nonneg=True),
        v_bus=_take(sup, "v_bus", "supply", positive=True),
        motors=motors,
        joints=tuple(joints),
        payload_mass=_take(doc["payload"], "mass", "payload", nonneg=True),
        payload_radius=_take(doc["payload"], "radius", "payload", positive=True),
        tube_density=_take(doc["material"], "tube_density", "material", positive=True),
    )


def load(path: str | Path | None = None) -> PlantParams:
    """Read and validate the plant parameter file (default: ``sim/data/plant.toml``)."""

    p = Path(path) if path is not None else DEFAULT_PATH
    try:
        doc = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise PlantParamsError(f"{p}: not valid TOML: {exc}") from exc
    return parse(doc, N_JOINTS)
