"""The simulated arm's feedforward parameters, as a user with the datasheet would type them
(issue 13): the links' gravity parameters θ_g from the compiled MuJoCo model, and the motor
and gearhead constants of ``sim/data/plant.toml`` turned into the table's duty-per-unit
feedforward gains.

* :func:`true_theta` — per link i = 1..6 [m_i, h_i] with h_i = m_i·c_i in D-H frame i
  (metres), read from the compiled ``MjModel`` (``body_mass``, and ``xipos`` at a pose
  mapped into the D-H frames of :func:`beearm.arm.gravity.frames` at the same pose).
  With it, :func:`beearm.arm.gravity.gravity` equals MuJoCo's own gravity torque
  (:func:`mujoco_gravity`: ``qfrc_bias`` at q̇ = 0, which holds gravity and Coriolis only —
  the passive damping/friction are in ``qfrc_passive``, the reflected rotor inertia
  (``actuator_armature``) only in the mass matrix), tested at random poses.
* :func:`datasheet_ff` — per joint, with the gear ratio G, the motor's R, Kt, Ke, rotor
  inertia J_M, viscous B_M and Coulomb F_M and the gearhead's viscous b_g and Coulomb τ_g,
  V = V_bus:
      ff_tau = R/(Kt·G·V)                                   duty per N·m at the joint
      ff_v   = (Ke·G + R·b/(Kt·G))/V,   b = B_M·G² + b_g     duty·s/rad (back-EMF + viscous)
      ff_c   = ff_tau·(G·F_M + τ_g)                          duty (Coulomb)
      ff_a   = ff_tau·M_jj(q_nom)                            duty·s²/rad; M_jj from mj_fullM,
               which includes the reflected rotor J_M·G² (the diagonal inertia at q_nom)
      ff_c_vel = 0.01 rad/s (MuJoCo's frictionloss is a smooth constraint force)
  The MuJoCo ``dcmotor`` gives τ = G·Kt·(u·V − Ke·G·q̇)/R (inductance ≈ 0.1 ms ≪ Ts is
  neglected), so u = ff_tau·τ + Ke·G/V·q̇: these are the exact inverse of the plant's
  steady-state motor model.
* :func:`feedforward_section` — the ``[feedforward]`` parameter-file section of both.

Units SI, angles rad.  Layer: ``beearm.sim`` (imports ``beearm.arm`` only).
"""

from __future__ import annotations

import numpy as np

from beearm.arm import gravity as gmodel
from beearm.arm.dh import N_JOINTS
from beearm.sim import model as sim_model
from beearm.sim.params import PlantParams, load

C_VEL = 0.01  # rad/s, the Coulomb ramp of the datasheet set


def _mj():
    import mujoco

    return mujoco


def _model(model=None):
    return sim_model.build() if model is None else model


def true_theta(model=None, q=None) -> np.ndarray:
    """θ_g (24: [m, hx, hy, hz] per link, kg and kg·m in D-H frame i, metres) of the
    compiled model; ``q`` is the pose used to read the COMs (any pose gives the same θ)."""
    mujoco = _mj()
    m = _model(model)
    d = mujoco.MjData(m)
    q = np.zeros(N_JOINTS) if q is None else np.asarray(q, dtype=float)
    d.qpos[:N_JOINTS] = q
    mujoco.mj_kinematics(m, d)
    o, R = gmodel.frames(q)
    theta = np.zeros(4 * N_JOINTS)
    for i, name in enumerate(sim_model.BODY_NAMES):
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        mass = float(m.body_mass[b])
        Ri = np.asarray(R[i + 1]).T  # columns x, y, z → matrix (base ← frame i)
        c = Ri.T @ (np.asarray(d.xipos[b]) - o[i + 1])
        theta[4 * i: 4 * i + 4] = [mass, *(mass * c)]
    return theta


def mujoco_gravity(model, q) -> np.ndarray:
    """MuJoCo's gravity torque at q (N·m per joint): ``qfrc_bias`` with q̇ = 0."""
    mujoco = _mj()
    d = mujoco.MjData(model)
    d.qpos[:N_JOINTS] = np.asarray(q, dtype=float)
    d.qvel[:] = 0.0
    mujoco.mj_forward(model, d)
    return np.array(d.qfrc_bias[:N_JOINTS])


def mass_diagonal(model, q) -> np.ndarray:
    """Diagonal of the joint-space inertia at q (kg·m², reflected rotor inertia included)."""
    mujoco = _mj()
    d = mujoco.MjData(model)
    d.qpos[:N_JOINTS] = np.asarray(q, dtype=float)
    mujoco.mj_forward(model, d)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, d, M)
    return np.diag(M)[:N_JOINTS].copy()


def datasheet_ff(params: PlantParams | None = None, q_nom=None, model=None) -> dict[str, list[float]]:
    """The per-joint feedforward gains of the motor/gearhead data (module docstring):
    ``{"ff_tau": [6], "ff_v": [6], "ff_c": [6], "ff_c_vel": [6], "ff_a": [6]}``."""
    p = params or load()
    m = _model(model)
    q_nom = np.zeros(N_JOINTS) if q_nom is None else np.asarray(q_nom, dtype=float)
    Mjj = mass_diagonal(m, q_nom)
    out = {k: [] for k in ("ff_tau", "ff_v", "ff_c", "ff_c_vel", "ff_a")}
    V = p.v_bus
    for j in range(N_JOINTS):
        jp, mot = p.joints[j], p.motor(j)
        G = jp.gear
        tau = mot.resistance / (mot.kt * G * V)
        b = mot.viscous * G * G + jp.gear_viscous
        out["ff_tau"].append(tau)
        out["ff_v"].append((mot.ke * G + mot.resistance * b / (mot.kt * G)) / V)
        out["ff_c"].append(tau * (G * mot.coulomb + jp.gear_coulomb))
        out["ff_c_vel"].append(C_VEL)
        out["ff_a"].append(tau * float(Mjj[j]))
    return out


def feedforward_section(params: PlantParams | None = None, q_nom=None, model=None,
                        terms=("gravity", "ff_tau", "ff_v", "ff_c", "ff_c_vel", "ff_a")) -> dict:
    """The parameter file's ``[feedforward]`` section of the datasheet set and the model's
    θ_g (``terms`` selects which keys to write: leave one out to switch that term off)."""
    m = _model(model)
    sec = dict(datasheet_ff(params, q_nom, m))
    th = true_theta(m)
    sec["gravity"] = [[float(v) for v in th[4 * i: 4 * i + 4]] for i in range(N_JOINTS)]
    return {k: v for k, v in sec.items() if k in terms}


def toml_section(sec: dict | None = None) -> str:
    """The ``[feedforward]`` section as TOML text (append it to a parameter file and
    ``beearm export`` it: the datasheet feedforward of the simulated arm)."""
    sec = feedforward_section() if sec is None else sec
    fmt = lambda v: repr(float(v))  # noqa: E731  shortest round-trip text
    lines = ["[feedforward]  # beearm.sim.inertial: the MuJoCo links' θ_g and the motor/gearhead data"]
    for k, v in sec.items():
        if k == "gravity":
            lines.append("gravity = [" + ", ".join("[" + ", ".join(fmt(x) for x in row) + "]" for row in v) + "]")
        else:
            lines.append(f"{k} = [" + ", ".join(fmt(x) for x in v) + "]")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m beearm.sim.inertial", description=(
        "Print the simulated arm's datasheet [feedforward] section (the MuJoCo links' θ_g and "
        "the motor/gearhead gains) as TOML: append it to a parameter file and `beearm export` it."))
    ap.add_argument("--terms", default="gravity,ff_tau,ff_v,ff_c,ff_c_vel,ff_a",
                    help="comma list of the keys to write (leave one out to switch that term off)")
    args = ap.parse_args(argv)
    print(toml_section(feedforward_section(terms=tuple(args.terms.split(",")))), end="")
    return 0


if __name__ == "__main__":  # python -m beearm.sim.inertial >> params.toml
    raise SystemExit(main())
