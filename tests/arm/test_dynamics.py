"""beearm.arm.dynamics: the pinocchio model built from the D-H table is the MuJoCo arm.

* its D-H frames are beearm.arm.kinematics' FK (same geometry, metres);
* with the MuJoCo model's link parameters (beearm.sim.model.link_inertial re-expressed
  in D-H frames) its gravity torque is MuJoCo's qfrc_bias at rest and its RNEA MuJoCo's
  M(q)·q̈ + bias without the reflected rotor inertia (armature);
* the regressors are exact: Y(q, q̇, q̈)·π = RNEA, Y_g(q)·θ_g = g(q), and Y_g equals the
  feedforward spec's closed form (the sum over links of the first-moment torques);
* the parameter maps θ_g ↔ π are inverse on the gravity block.
"""

from __future__ import annotations

import numpy as np
import pytest

from beearm.arm import dynamics as D
from beearm.arm import kinematics
from beearm.rig import identify as I
from beearm.sim import model as M
from beearm.sim import params as P

pin = pytest.importorskip("pinocchio")
mujoco = pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def arm():
    links = I.true_links()
    return links, D.Dynamics(links), M.build()


def _poses(n, seed=0):
    rng = np.random.default_rng(seed)
    lim = np.array(kinematics.JOINT_LIMITS)
    return rng.uniform(lim[:, 0], lim[:, 1], size=(n, 6))


def test_dh_frames_are_the_fk(arm):
    _, dyn, _ = arm
    for q in _poses(20):
        T = dyn.dh_frames(q)[-1]
        F = kinematics.fk(q)
        assert np.allclose(T[:3, :3], F[:3, :3], atol=1e-12)
        assert np.allclose(T[:3, 3], F[:3, 3] / 1000.0, atol=1e-12)


def test_gravity_and_rnea_equal_mujoco(arm):
    links, dyn, m = arm
    d = mujoco.MjData(m)
    p = P.load()
    armature = np.array([p.motor(j).rotor_inertia * p.joints[j].gear ** 2 for j in range(6)])  # J_M·G²
    rng = np.random.default_rng(1)
    for q in _poses(20, 2):
        d.qpos[:] = q
        d.qvel[:] = 0
        mujoco.mj_forward(m, d)
        assert np.allclose(dyn.gravity(q), d.qfrc_bias, atol=1e-12)
        qd, qdd = rng.normal(size=6), rng.normal(size=6)
        d.qvel[:] = qd
        mujoco.mj_forward(m, d)
        Mfull = np.zeros((6, 6))
        mujoco.mj_fullM(m, d, Mfull)
        # MuJoCo's mass matrix holds the reflected rotor inertia (armature) too; its bias
        # force is Coriolis/centrifugal + gravity
        expect = (Mfull - np.diag(armature)) @ qdd + d.qfrc_bias
        assert np.allclose(dyn.rnea(q, qd, qdd), expect, atol=1e-9)


def test_regressors_are_exact(arm):
    links, dyn, _ = arm
    pi = D.dynamic_params(links)
    th = D.gravity_params(links).ravel()
    rng = np.random.default_rng(3)
    g0 = np.array([0.0, 0.0, -D.GRAVITY])
    for q in _poses(10, 4):
        qd, qdd = rng.normal(size=6), rng.normal(size=6)
        assert np.allclose(dyn.regressor(q, qd, qdd) @ pi, dyn.rnea(q, qd, qdd), atol=1e-12)
        Yg = dyn.gravity_regressor(q)
        assert np.allclose(Yg @ th, dyn.gravity(q), atol=1e-12)
        # the feedforward model (docs/control.md): g_j = −Σ_{i≥j} [m_i (z_{j−1} × (o_i − o_{j−1}))·g0 + (z_{j−1} × R_i h_i)·g0]
        T = [np.eye(4)] + dyn.dh_frames(q)
        for j in range(6):
            z, o = T[j][:3, 2], T[j][:3, 3]
            for i in range(6):
                col = Yg[j, 4 * i:4 * i + 4]
                if i < j:
                    assert np.allclose(col, 0, atol=1e-15)
                    continue
                e_m = -np.cross(z, T[i + 1][:3, 3] - o) @ g0
                e_h = -np.array([np.cross(z, T[i + 1][:3, :3][:, k]) @ g0 for k in range(3)])
                assert np.allclose(col, [e_m, *e_h], atol=1e-12)


def test_parameter_maps():
    K, L = D.pin_to_gravity_map(), D.gravity_to_pin_map()
    assert np.allclose(K @ L, np.eye(24), atol=1e-15)
    links = I.true_links()
    assert np.allclose(K @ D.dynamic_params(links), D.gravity_params(links).ravel(), atol=1e-12)


def test_bad_q_is_refused(arm):
    _, dyn, _ = arm
    with pytest.raises(ValueError, match="finite"):
        dyn.gravity([0, 0, np.nan, 0, 0, 0])
    with pytest.raises(ValueError):
        dyn.gravity([0, 0, 0])
