"""MJCF of the six-DOF arm, generated from the D-H table and the plant parameter file.

Geometry — one body per D-H link, so MuJoCo's forward kinematics IS the D-H product.
Standard D-H (paper eq. 15): ⁱ⁻¹A_i = Rot_z(θ_i)·Trans_z(d_i)·Trans_x(a_i)·Rot_x(α_i) with
θ_i = q_i + offset_i.  Body ``link<i>`` (moving with joint i) is placed in its parent's
frame — D-H frame i−1 — by

    pos  = (a_{i−1}, 0, d_{i−1}),   quat = q(Rot_x(α_{i−1})) ⊗ q(Rot_z(offset_i))

(the constant part of the previous link's transform, then the joint offset; for i = 1
only Rot_z(offset_1)), and carries a hinge about its local +z at its origin.  Since
rotations about one axis commute, Rot_z(offset_i)·Rot_z(q_i) = Rot_z(θ_i): the body frame
is "frame i−1 turned by θ_i", and the end-effector site ``ee`` in ``link6`` at
pos (a_6, 0, d_6), quat q(Rot_x(α_6)) is D-H frame 6.  The MuJoCo hinge angle equals the
D-H joint variable q_i exactly (no offsets in qpos).  Lengths: D-H in mm, MuJoCo in m.

Mass model (estimates for a desktop arm, parameters in ``sim/data/plant.toml``): each
link's inertia is composed (parallel-axis theorem) from a solid-cylinder housing on its
joint axis at the proximal end, a thick-walled aluminium tube along the link
(frame i−1 → frame i), a solid-sphere lump at the distal end (the next motor+gearhead),
and for link 6 the payload, a sphere at the tool point.  Geoms are visual only
(contype 0: self-collision is not modelled).

Actuators — paper eqs. 33–36 with MuJoCo's native ``<dcmotor>``: terminal resistance
R_a, ``motorconst="K_t K_e"``, winding inductance, current limit (→ torque clamp
K·I_max at the motor shaft), ``gear`` = reduction (q_M = gear·q, the paper's r = 1/gear),
rotor inertia J_M as the actuator's ``armature`` and motor viscous friction B_M as its
``damping`` (MuJoCo reflects both through gear², giving the paper's J_M + R²M(q) and
B = B_M + K_M K_b/R_a terms), control = terminal voltage limited to ±V_bus.  Coulomb
friction (motor F_M reflected: gear·F_M, plus the gearhead's) is the joint's
``frictionloss``; gearhead viscous loss the joint's ``damping``.

Dry friction's constraint: MuJoCo's ``frictionloss`` is a soft constraint whose force may
lie anywhere in [−F, F]; it is the value that drives q̇ towards 0 with the reference
dynamics of ``solreffriction`` (time constant τ).  With MuJoCo's default τ = 20 ms, a drive
that decelerates a sliding joint faster than that reference (a loop whose derivative turns
each encoder count into a duty kick) gets a friction force *along* the motion — 38 % of the
ticks of a joint-5 sweep at 0.05–0.2 rad/s, mean friction 0.25 F, with a tuned PID
(docs/identification.md, "Why the excitation's loop matters"): not dry friction, and a
tuner can exploit it.  ``FRICTION_SOLREF`` = 1 ms (2 timesteps, the stiffest MuJoCo advises
for stability) makes the reference stiff enough that a sliding joint sees −F·sign(q̇) as a
real gearhead does; 2 ms was not, under a PID tuned with Kd up to 5.8 (12 % of joint 5's
sweep ticks along the motion, mean 0.76 F; tests/rig/test_identify.py holds < 1 %).

Locks — each joint has an (inactive) equality constraint ``lock<i>`` holding it at
``eq_data[0]``; tests and single-axis experiments switch them on via ``data.eq_active``
(``Plant.lock``).  solref 2 ms (4 timesteps; MuJoCo advises ≥ 2 for stability): stiff enough
that a locked joint settles in ~10 ms, soft enough to stay stable.

Limits: joint ranges are ``beearm.arm.kinematics.JOINT_LIMITS`` (rad).
"""

from __future__ import annotations

import argparse
import math
from xml.sax.saxutils import quoteattr

import numpy as np

from beearm.arm.dh import DH_TABLE, L0, L1, L2, L3, N_JOINTS
from beearm.arm.kinematics import JOINT_LIMITS
from beearm.sim.params import PlantParams, load

JOINT_NAMES = tuple(f"j{i + 1}" for i in range(N_JOINTS))
ACTUATOR_NAMES = tuple(f"m{i + 1}" for i in range(N_JOINTS))
LOCK_NAMES = tuple(f"lock{i + 1}" for i in range(N_JOINTS))
BODY_NAMES = tuple(f"link{i + 1}" for i in range(N_JOINTS))
EE_SITE = "ee"
FRICTION_SOLREF = (0.001, 1.0)  # frictionloss reference: time constant 1 ms, damping ratio 1 (docstring)


def joint_limits() -> np.ndarray:
    """(N, 2) array of [lower, upper] joint limits in rad, from the kinematics module."""

    lim = np.asarray(JOINT_LIMITS, dtype=float).reshape(N_JOINTS, 2)
    if not np.all(lim[:, 0] < lim[:, 1]):
        raise ValueError(f"JOINT_LIMITS must have lower < upper per joint, got {lim}")
    return lim


def _f(x: float) -> str:
    # repr round-trips doubles exactly: the MJCF carries the D-H numbers bit for bit.
    return repr(float(x))


def _v(xs) -> str:
    return " ".join(_f(x) for x in xs)


def _qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def _qx(angle: float):
    return (math.cos(angle / 2), math.sin(angle / 2), 0.0, 0.0)


def _qz(angle: float):
    return (math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2))


def link_vector(i: int) -> np.ndarray:
    """Link i's span in its own body frame, m: origin of frame i−1 → origin of frame i."""
    row = DH_TABLE[i]
    return np.array([row.a, 0.0, row.d]) / 1000.0


def _tube_inertia(m, ro, ri, length, u):
    ia = 0.5 * m * (ro * ro + ri * ri)
    ip = m * (3.0 * (ro * ro + ri * ri) + length * length) / 12.0
    uu = np.outer(u, u)
    return ip * (np.eye(3) - uu) + ia * uu


def link_inertial(params: PlantParams, i: int, payload_scale: float = 1.0):
    """(mass kg, centre of mass m (3,), inertia about the CoM kg·m² (3,3)) of link i."""
    jp = params.joints[i]
    parts = []  # (mass, centre, inertia about own centre)
    r, h, m = jp.housing_radius, jp.housing_length, jp.housing_mass
    parts.append((m, np.zeros(3), np.diag([m * (3 * r * r + h * h) / 12] * 2 + [m * r * r / 2])))
    span = link_vector(i)
    length = float(np.linalg.norm(span))
    if jp.tube_outer_d_mm > 0 and length > 0:
        ro = jp.tube_outer_d_mm / 2000.0
        ri = ro - jp.tube_wall_mm / 1000.0
        mt = params.tube_density * math.pi * (ro * ro - ri * ri) * length
        parts.append((mt, span / 2, _tube_inertia(mt, ro, ri, length, span / length)))
    if jp.distal_mass > 0:
        md, rd = jp.distal_mass, jp.distal_radius
        parts.append((md, span.copy(), np.eye(3) * 0.4 * md * rd * rd))
    if i == N_JOINTS - 1 and params.payload_mass * payload_scale > 0:
        mp, rp = params.payload_mass * payload_scale, params.payload_radius
        parts.append((mp, span.copy(), np.eye(3) * 0.4 * mp * rp * rp))
    mass = sum(p[0] for p in parts)
    com = sum(p[0] * p[1] for p in parts) / mass
    inertia = np.zeros((3, 3))
    for mk, ck, ik in parts:
        dv = ck - com
        inertia += ik + mk * (dv @ dv * np.eye(3) - np.outer(dv, dv))
    return mass, com, inertia


def build_xml(
    params: PlantParams | None = None,
    *,
    payload_scale: float = 1.0,
    friction_scale: float = 1.0,
    limits: np.ndarray | None = None,
) -> str:
    """The arm's MJCF text.  ``payload_scale`` multiplies the payload mass and
    ``friction_scale`` every friction term (Coulomb and viscous, motor and gearhead;
    not the back-EMF, which is electromagnetic) — the ±50 % robustness knobs."""
    p = params or load()
    for name, val in (("payload_scale", payload_scale), ("friction_scale", friction_scale)):
        if not (math.isfinite(val) and val >= 0):
            raise ValueError(f"{name} must be a finite number ≥ 0, got {val!r}")
    lim = joint_limits() if limits is None else np.asarray(limits, float).reshape(N_JOINTS, 2)
    dt = p.ts / p.substeps
    floor_z = round((DH_TABLE[0].d - sum(abs(r.d) + abs(r.a) for r in DH_TABLE[1:])) / 1000.0 - 0.04, 3)
    out = [
        '<mujoco model="beearm">',
        '  <compiler angle="radian" inertiafromgeom="false"/>',
        f'  <option timestep={quoteattr(_f(dt))} integrator="{p.integrator}" '
        f'gravity="0 0 {_f(-p.gravity)}"/>',
        "  <default><geom contype=\"0\" conaffinity=\"0\" rgba=\"0.7 0.72 0.75 1\"/></default>",
        "  <worldbody>",
        '    <light pos="0 -1 1.5" dir="0 1 -1"/>',
        # the arm reaches L0 − (L1 + L2 + L3) below its base: it stands on a post whose
        # floor lies below that (visual only, no contacts)
        f'    <geom name="floor" type="plane" pos="0 0 {_f(floor_z)}" size="1.2 1.2 0.01" rgba="0.3 0.3 0.32 1"/>',
        f'    <geom name="post" type="cylinder" fromto="0 0 {_f(floor_z)} 0 0 -0.01" size="0.04"/>',
        '    <geom name="pedestal" type="cylinder" fromto="0 0 -0.03 0 0 0" size="0.07"/>',
    ]
    indent = "    "
    for i in range(N_JOINTS):
        row = DH_TABLE[i]
        if i == 0:
            pos = (0.0, 0.0, 0.0)
            quat = _qz(row.offset)
        else:
            prev = DH_TABLE[i - 1]
            pos = (prev.a / 1000.0, 0.0, prev.d / 1000.0)
            quat = _qmul(_qx(prev.alpha), _qz(row.offset))
        jp, mot = p.joints[i], p.motor(i)
        mass, com, inertia = link_inertial(p, i, payload_scale)
        full = (inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2])
        fric = friction_scale * (jp.gear * mot.coulomb + jp.gear_coulomb)
        out += [
            f'{indent}<body name="{BODY_NAMES[i]}" pos="{_v(pos)}" quat="{_v(quat)}">',
            f'{indent}  <inertial pos="{_v(com)}" mass="{_f(mass)}" fullinertia="{_v(full)}"/>',
            f'{indent}  <joint name="{JOINT_NAMES[i]}" type="hinge" axis="0 0 1" limited="true" '
            f'range="{_v(lim[i])}" damping="{_f(friction_scale * jp.gear_viscous)}" '
            f'frictionloss="{_f(fric)}" solreffriction="{_v(FRICTION_SOLREF)}"/>',
            f'{indent}  <geom type="cylinder" fromto="0 0 {_f(-jp.housing_length / 2)} 0 0 '
            f'{_f(jp.housing_length / 2)}" size="{_f(jp.housing_radius)}"/>',
        ]
        span = link_vector(i)
        if jp.tube_outer_d_mm > 0 and np.linalg.norm(span) > 0:
            out.append(
                f'{indent}  <geom type="capsule" fromto="0 0 0 {_v(span)}" '
                f'size="{_f(jp.tube_outer_d_mm / 2000.0)}"/>'
            )
        if jp.distal_mass > 0:
            out.append(f'{indent}  <geom type="sphere" pos="{_v(span)}" size="{_f(jp.distal_radius)}"/>')
        indent += "  "
    last = DH_TABLE[-1]
    out.append(
        f'{indent}<site name="{EE_SITE}" pos="{_v((last.a / 1000.0, 0.0, last.d / 1000.0))}" '
        f'quat="{_v(_qx(last.alpha))}" size="0.01" rgba="1 0.3 0.1 1"/>'
    )
    for i in reversed(range(N_JOINTS)):
        indent = indent[:-2]
        out.append(f"{indent}</body>")
    out.append("  </worldbody>")
    out.append("  <equality>")
    for i in range(N_JOINTS):
        out.append(f'    <joint name="{LOCK_NAMES[i]}" joint1="{JOINT_NAMES[i]}" polycoef="0 0 0 0 0" solref="0.002 1" active="false"/>')
    out.append("  </equality>")
    out.append("  <actuator>")
    for i in range(N_JOINTS):
        jp, mot = p.joints[i], p.motor(i)
        out.append(
            f'    <dcmotor name="{ACTUATOR_NAMES[i]}" joint="{JOINT_NAMES[i]}" gear="{_f(jp.gear)}" '
            f'resistance="{_f(mot.resistance)}" motorconst="{_f(mot.kt)} {_f(mot.ke)}" '
            f'inductance="{_f(mot.inductance)} 0" saturation="0 {_f(mot.current_limit)} 0" '
            f'armature="{_f(mot.rotor_inertia)}" damping="{_f(friction_scale * mot.viscous)}" '
            f'ctrllimited="true" ctrlrange="{_f(-p.v_bus)} {_f(p.v_bus)}"/>'
        )
    out.append("  </actuator>")
    out.append("</mujoco>")
    return "\n".join(out) + "\n"


def build(params: PlantParams | None = None, **kw):
    """Compiled ``mujoco.MjModel`` of the arm (see :func:`build_xml` for the knobs)."""
    import mujoco

    return mujoco.MjModel.from_xml_string(build_xml(params, **kw))


def _table(head, rows) -> list[str]:
    out = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out


def params_markdown(params: PlantParams | None = None) -> str:
    """docs/plant_params.md: every plant parameter with its unit, and the derived motor,
    joint and mass figures (generated, so the doc cannot drift from plant.toml)."""

    p = params or load()
    g = lambda x: f"{x:.4g}"  # noqa: E731
    out = [
        "<!-- GENERATED by `make generate` from sim/data/plant.toml (beearm.sim.model) -- do not edit -->",
        "# Plant parameters (generated)",
        "",
        "Source of every value: `sim/data/plant.toml` (its comments say where each comes from);",
        "the model and its meaning: [plant.md](plant.md).  Geometry: `host/beearm/arm/dh.py` "
        f"(L0 {L0:g}, L1 {L1:g}, L2 {L2:g}, L3 {L3:g} mm).",
        "",
        f"Control tick Ts = {g(p.ts * 1e3)} ms, {p.substeps} MuJoCo substeps ({p.integrator}), "
        f"gravity {g(p.gravity)} m/s², bus voltage V_bus = {g(p.v_bus)} V.",
        "",
        "## Motors (at the motor shaft)",
        "",
    ]
    head = ["class", "K_t N·m/A", "K_e V·s/rad", "R_a Ω", "L mH", "J_M g·cm²", "B_M µN·m·s/rad",
            "F_M mN·m", "I_max A", "CPR", "ω_nl(V_bus) rpm", "τ_stall(V_bus) mN·m", "τ_m ms"]
    rows = []
    for name, m in p.motors.items():
        rows.append([name, g(m.kt), g(m.ke), g(m.resistance), g(m.inductance * 1e3), g(m.rotor_inertia * 1e7),
                     g(m.viscous * 1e6), g(m.coulomb * 1e3), g(m.current_limit), str(m.encoder_cpr),
                     g(m.no_load_speed(p.v_bus) * 60 / (2 * math.pi)), g(m.stall_torque(p.v_bus) * 1e3),
                     g(m.mech_time_constant() * 1e3)])
    out += _table(head, rows)
    out += ["", "ω_nl = K_t·V/(K_t·K_e + R_a·B_M); τ_stall = min(K_t·V/R_a, K_t·I_max) (driver current "
            "limit); τ_m = J_M·R_a/(K_t·K_e) (unloaded rotor).", "", "## Joints (at the gearhead output)", ""]
    head = ["joint", "motor", "gear", "reflected J_M·gear² kg·m²", "Coulomb gear·F_M + F_g N·m",
            "viscous B_g N·m·s/rad", "no-load speed rad/s", "peak torque N·m", "counts/rad", "link mass kg",
            "CoM (link frame) mm"]
    rows = []
    for i, jp in enumerate(p.joints):
        m = p.motor(i)
        mass, com, _ = link_inertial(p, i)
        rows.append([str(i + 1), jp.motor, g(jp.gear), g(m.rotor_inertia * jp.gear**2),
                     g(jp.gear * m.coulomb + jp.gear_coulomb), g(jp.gear_viscous),
                     g(m.no_load_speed(p.v_bus) / jp.gear), g(m.stall_torque(p.v_bus) * jp.gear),
                     g(p.counts_per_rad(i)), g(mass), " ".join(f"{c * 1e3:.1f}" for c in com)])
    out += _table(head, rows)
    total = sum(link_inertial(p, i)[0] for i in range(N_JOINTS))
    out += ["", f"Moving mass {total:.3f} kg including the {g(p.payload_mass)} kg payload "
            f"(sphere r = {g(p.payload_radius * 1e3)} mm at the tool point); tube density "
            f"{g(p.tube_density)} kg/m³.", ""]
    return "\n".join(out)


def generated_files() -> dict[str, str]:
    xml = build_xml()
    head = ("<!-- GENERATED by `make generate` (beearm.sim.model) from host/beearm/arm/dh.py, sim/data/plant.toml and\n"
            "     beearm.arm.kinematics.JOINT_LIMITS -- do not edit.  For viewing only (e.g.\n"
            "     `python -m mujoco.viewer --mjcf=sim/data/beearm.xml`); the plant builds its model\n"
            "     from the same function at run time, with its robustness knobs. -->\n")
    return {"docs/plant_params.md": params_markdown(), "sim/data/beearm.xml": head + xml}


def main(argv: list[str] | None = None) -> int:

    ap = argparse.ArgumentParser(prog="python -m beearm.sim.model", description="print the arm's MJCF")
    ap.add_argument("--payload-scale", type=float, default=1.0)
    ap.add_argument("--friction-scale", type=float, default=1.0)
    a = ap.parse_args(argv)
    print(build_xml(payload_scale=a.payload_scale, friction_scale=a.friction_scale), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
