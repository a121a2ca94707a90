"""The MuJoCo arm model: its kinematics is the D-H model, its masses and limits are sane,
and it carries exactly the parameter file's numbers."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import tomllib

from beearm.arm.dh import DH_TABLE, N_JOINTS
from beearm.sim import model as arm_model
from beearm.sim import params as plant_params


@pytest.fixture(scope="module")
def arm():
    m = arm_model.build()
    return m, mujoco.MjData(m)


def _random_q(rng, lim, n):
    """n joint vectors: uniform inside the limits, plus every limit corner's neighbours
    (each joint at lower/upper/zero in random combination)."""
    q = rng.uniform(lim[:, 0], lim[:, 1], size=(n, N_JOINTS))
    k = n // 4
    choice = rng.integers(0, 3, size=(k, N_JOINTS))
    edges = np.where(choice == 0, lim[:, 0], np.where(choice == 1, lim[:, 1], 0.0))
    q[:k] = edges
    return q


def _mujoco_poses(m, d, qs):
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, arm_model.EE_SITE)
    pos = np.empty((len(qs), 3))
    rot = np.empty((len(qs), 3, 3))
    for n, q in enumerate(qs):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        pos[n] = d.site_xpos[site] * 1000.0  # m → mm
        rot[n] = d.site_xmat[site].reshape(3, 3)
    return pos, rot


def _rotation_angle(ra, rb):
    """Angle (rad) of the relative rotation ra^T rb, robust near 0."""
    rel = np.einsum("nji,njk->nik", ra, rb)
    # |R - I|_F = 2√2 sin(φ/2): accurate for small φ, unlike acos of the trace.
    s = np.linalg.norm(rel - np.eye(3), axis=(1, 2)) / (2 * math.sqrt(2))
    return 2 * np.arcsin(np.clip(s, 0, 1))


def test_mujoco_fk_equals_dh_fk(arm):
    """≥ 1000 random joint vectors including limits: MuJoCo site pose = beearm.arm.kinematics.fk
    to ≤ 1e-9 mm and ≤ 1e-9 rad."""
    from beearm.arm.kinematics import fk

    m, d = arm
    lim = arm_model.joint_limits()
    qs = _random_q(np.random.default_rng(20261213), lim, 1500)
    pos, rot = _mujoco_poses(m, d, qs)
    T = np.asarray(fk(qs))
    assert T.shape == (len(qs), 4, 4)
    perr = np.abs(pos - T[:, :3, 3]).max()
    rerr = _rotation_angle(rot, T[:, :3, :3]).max()
    assert perr <= 1e-9, f"max position error {perr} mm"
    assert rerr <= 1e-9, f"max orientation error {rerr} rad"


def test_mujoco_fk_equals_local_dh_product(arm):
    """Independent of the kinematics module: the D-H product written out here."""
    m, d = arm
    lim = arm_model.joint_limits()
    qs = _random_q(np.random.default_rng(7), lim, 1000)
    pos, rot = _mujoco_poses(m, d, qs)
    for n, q in enumerate(qs):
        T = np.eye(4)
        for qi, r in zip(q, DH_TABLE):
            th = qi + r.offset
            ct, st, ca, sa = math.cos(th), math.sin(th), math.cos(r.alpha), math.sin(r.alpha)
            T = T @ np.array([[ct, -st * ca, st * sa, r.a * ct], [st, ct * ca, -ct * sa, r.a * st],
                              [0, sa, ca, r.d], [0, 0, 0, 1]])
        assert np.abs(pos[n] - T[:3, 3]).max() <= 1e-9
        assert _rotation_angle(rot[n:n + 1], T[None, :3, :3]).max() <= 1e-9


def test_joint_ranges_are_the_kinematics_limits(arm):
    m, _ = arm
    assert np.array_equal(m.jnt_range, arm_model.joint_limits())
    assert np.all(m.jnt_limited == 1)


def test_masses_and_inertias_plausible(arm):
    """A desktop arm of L0+L1+L2+L3 = 680 mm reach: 2–5 kg moving, every link's inertia
    physical, CoM on the link's segment hull, static shoulder torque at full stretch
    within what the joint-2 drive can hold."""
    m, d = arm
    p = plant_params.load()
    moving = m.body_mass[1:].sum()
    assert 2.0 <= moving <= 5.0, moving
    for i in range(N_JOINTS):
        mass, com, inertia = arm_model.link_inertial(p, i)
        ev = np.linalg.eigvalsh(inertia)
        assert np.all(ev > 0)
        assert ev[2] <= ev[0] + ev[1] + 1e-12  # triangle inequality of principal moments
        span = arm_model.link_vector(i)
        t = com @ span / (span @ span) if span @ span > 0 else 0.0
        assert -1e-12 <= t <= 1 + 1e-12
        assert np.linalg.norm(com - t * span) < 1e-12
    # gravity torque on the shoulder, worst case over joint 2's range (others at 0:
    # elbow straight, so this includes the arm stretched horizontally)
    d.qpos[:] = 0
    d.qvel[:] = 0
    best = 0.0
    for q2 in np.linspace(*arm_model.joint_limits()[1], 41):
        d.qpos[1] = q2
        mujoco.mj_forward(m, d)
        best = max(best, abs(d.qfrc_bias[1]))
    j2 = p.joints[1]
    peak = p.motor(1).stall_torque(p.v_bus) * j2.gear
    assert 2.0 < best < 0.6 * peak, (best, peak)


def test_model_carries_the_parameter_file(arm):
    m, _ = arm
    p = plant_params.load()
    for i in range(N_JOINTS):
        jp, mot = p.joints[i], p.motor(i)
        assert m.actuator_gear[i, 0] == jp.gear
        assert m.actuator_armature[i] == mot.rotor_inertia
        assert m.dof_frictionloss[i] == pytest.approx(jp.gear * mot.coulomb + jp.gear_coulomb, rel=1e-15)
        assert m.dof_damping[i] == jp.gear_viscous
        assert tuple(m.actuator_ctrlrange[i]) == (-p.v_bus, p.v_bus)
        assert m.actuator_forcerange[i, 1] == pytest.approx(mot.kt * mot.current_limit, rel=1e-12)
    assert m.opt.timestep == p.ts / p.substeps
    assert tuple(m.opt.gravity) == (0.0, 0.0, -p.gravity)


@pytest.mark.parametrize("scale", [0.5, 1.5])
def test_robustness_knobs(scale):
    p = plant_params.load()
    base = arm_model.build(p)
    m = arm_model.build(p, payload_scale=scale, friction_scale=scale)
    assert np.allclose(m.dof_frictionloss, scale * base.dof_frictionloss, rtol=1e-14)
    assert np.allclose(m.dof_damping, scale * base.dof_damping, rtol=1e-14)
    assert m.body_mass[-1] - base.body_mass[-1] == pytest.approx((scale - 1) * p.payload_mass, rel=1e-12)
    assert np.array_equal(m.body_mass[:-1], base.body_mass[:-1])
    with pytest.raises(ValueError, match="payload_scale"):
        arm_model.build_xml(p, payload_scale=-1)
    with pytest.raises(ValueError, match="friction_scale"):
        arm_model.build_xml(p, friction_scale=float("nan"))


def _doc():
    return tomllib.loads(plant_params.DEFAULT_PATH.read_text())


@pytest.mark.parametrize(
    "mutate, match",
    [
        (lambda d: d["motor"]["large"].pop("kt"), "motor.large: missing key 'kt'"),
        (lambda d: d["motor"]["small"].__setitem__("resistance", -1.0), "resistance: must be > 0"),
        (lambda d: d["joint"].pop(), "entries, the D-H table has 6"),
        (lambda d: d["joint"][0].__setitem__("motor", "huge"), "unknown motor class"),
        (lambda d: d["supply"].__setitem__("v_bus", "24"), "expected a number"),
        (lambda d: d["simulation"].__setitem__("substeps", 1.5), "expected an integer"),
        (lambda d: d["joint"][2].__setitem__("tube_wall_mm", 20.0), "tube wall"),
        (lambda d: d.pop("payload"), r"missing section \[payload\]"),
    ],
)
def test_bad_parameter_files_are_named(mutate, match):
    doc = _doc()
    mutate(doc)
    with pytest.raises(plant_params.PlantParamsError, match=match):
        plant_params.parse(doc, N_JOINTS)


def test_default_file_parses():
    p = plant_params.parse(_doc(), N_JOINTS)
    assert p == plant_params.load()
