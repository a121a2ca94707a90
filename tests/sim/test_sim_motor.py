"""The gearmotors in the arm model obey the parameter file's DC-motor equations
(paper eqs. 33–36): no-load speed, stall torque, and no drive torque at duty 0.

Steady states are measured on the full arm model with gravity off and every other joint
held by its lock constraint, so the powered joint turns about a fixed axis.  Expected
values come from beearm.sim.params (pure motor algebra), e.g. at terminal voltage V and
friction scale s, joint speed

    ω = (g·K_t·V/R − sgn(V)·s·(g·F_M + F_g)) / (g²·(K_t·K_e/R + s·B_M) + s·B_g)

which for s = 0 is the motor's ω_nl = K_t·V/(K_t·K_e + R·B_M) divided by the gear g.
Tolerance 0.2 % (the lock constraints are soft and leave a small coupling ripple).
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from beearm.arm.dh import N_JOINTS
from beearm.sim.plant import Plant

ALL = (1 << N_JOINTS) - 1


@pytest.fixture(scope="module", params=[0.0, 1.0], ids=["frictionless", "friction"])
def plant(request):
    p = Plant(gravity=False, friction_scale=request.param)
    p.model.jnt_range[:] = [-1e3, 1e3]  # let the joint spin through its range
    return p


def _expected_speed(plant, j, volts):
    par, s = plant.params, plant.friction_scale
    mot, jp = par.motor(j), par.joints[j]
    g, k, r = jp.gear, mot.kt, mot.resistance
    num = g * k * volts / r - np.sign(volts) * s * (g * mot.coulomb + jp.gear_coulomb)
    den = g * g * (k * mot.ke / r + s * mot.viscous) + s * jp.gear_viscous
    return num / den


@pytest.mark.parametrize("j", range(N_JOINTS))
@pytest.mark.parametrize("duty", [1.0, -0.5])
def test_no_load_speed(plant, j, duty):
    plant.reset()
    plant.lock(ALL & ~(1 << j))
    duties = np.zeros(N_JOINTS)
    duties[j] = duty
    # run 12 mechanical time constants: τ = M_jj / b_eff (M_jj includes the armature)
    mj = plant.model
    full = np.zeros((mj.nv, mj.nv))
    mujoco.mj_fullM(mj, plant.data, full)
    par, mot, jp = plant.params, plant.params.motor(j), plant.params.joints[j]
    s = plant.friction_scale
    b_eff = jp.gear**2 * (mot.kt * mot.ke / mot.resistance + s * mot.viscous) + s * jp.gear_viscous
    for _ in range(int(12 * full[j, j] / b_eff / par.ts) + 1):
        plant.step(duties, ALL)
    w = plant.qd[j]
    want = _expected_speed(plant, j, duty * plant.v_bus)
    assert w == pytest.approx(want, rel=2e-3)
    if plant.friction_scale == 0:  # no B_M either: the ideal motor, ω_nl = V/K_b
        ideal = dataclasses.replace(mot, viscous=0.0).no_load_speed(duty * plant.v_bus)
        assert ideal == pytest.approx(duty * plant.v_bus / mot.ke, rel=1e-12)
        assert w * plant.params.joints[j].gear == pytest.approx(ideal, rel=2e-3)
    else:  # the motor's own losses alone cost < 2 % of the ideal no-load speed
        assert mot.no_load_speed(plant.v_bus) == pytest.approx(plant.v_bus / mot.ke, rel=0.02)


@pytest.mark.parametrize("j", range(N_JOINTS))
@pytest.mark.parametrize("duty", [0.15, 1.0, -1.0])
def test_stall_torque(plant, j, duty):
    """Joint held: motor torque → K_t·V/R, clamped by the driver at K_t·I_max."""
    plant.reset()
    plant.lock(ALL)
    duties = np.zeros(N_JOINTS)
    duties[j] = duty
    for _ in range(60):  # current (L/R ≈ 0.1 ms) and the soft lock (~10 ms) settle
        plant.step(duties, ALL)
    mot = plant.params.motor(j)
    want = mot.stall_torque(duty * plant.v_bus)
    assert plant.motor_torque[j] == pytest.approx(want, rel=2e-3)
    assert plant.data.qfrc_actuator[j] == pytest.approx(want * plant.params.joints[j].gear, rel=2e-3)
    # the other drives get 0 V: at most back-EMF braking of the locks' tiny residual motion
    assert np.all(np.delete(plant.voltages, j) == 0.0)
    assert np.all(np.abs(np.delete(plant.motor_torque, j)) < 1e-4 * abs(want))


def test_duty_zero_gives_no_drive_torque(plant):
    plant.reset()
    plant.step(np.zeros(N_JOINTS), ALL)
    assert np.all(plant.motor_torque == 0.0)
    assert np.all(plant.qd == 0.0)
    # spin a joint up (others held), then duty 0: its motor only brakes — torque opposes
    # the motion and the speed decays monotonically (no drive, overdamped L-R-J circuit)
    for j in range(N_JOINTS):
        plant.reset()
        plant.lock(ALL & ~(1 << j))
        duties = np.zeros(N_JOINTS)
        duties[j] = 0.8
        for _ in range(50):
            plant.step(duties, ALL)
        speed = abs(plant.qd[j])
        assert speed > 0.5
        for _ in range(30):
            plant.step(np.zeros(N_JOINTS), ALL)
            assert plant.voltages[j] == 0.0
            assert plant.motor_torque[j] * plant.qd[j] <= 0.0
            assert abs(plant.qd[j]) <= speed
            speed = abs(plant.qd[j])
    # disabled drives: 0 V whatever the duty
    plant.step(np.full(N_JOINTS, 1.0), 0)
    assert np.all(plant.voltages == 0.0)


def test_current_is_the_delivered_torque_over_kt(plant):
    """Plant.current reads the driver-limited current: K_t·i = delivered torque, and at a
    clamped stall |i| = I_max exactly."""
    plant.reset()
    plant.lock(ALL)
    for _ in range(60):
        plant.step(np.ones(N_JOINTS), ALL)
    lim = np.array([plant.params.motor(j).current_limit for j in range(N_JOINTS)])
    assert np.allclose(plant.current, lim, rtol=1e-9)
