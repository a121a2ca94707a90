"""Rigid-body dynamics of the arm with pinocchio, built from the D-H table.

The field's library does the rigid-body side (RNEA, the joint-torque regressor); this
module only builds its model from ``beearm.arm.dh`` and maps its parameters to the
feedforward gravity block of issue #13 (docs/control.md "Feedforward", docs/identification.md).

**The model.**  Joint i (1..6) is revolute about z of D-H frame i−1.  Pinocchio's joint
frame i is D-H frame i−1 turned by θ_i = q_i + offset_i about that z (the MuJoCo body
frame of ``beearm.sim.model``: the two models share their frames one for one), placed in
its parent's joint frame by the constant part of the previous D-H transform

    M_i = Trans_z(d_{i−1})·Trans_x(a_{i−1})·Rot_x(α_{i−1})·Rot_z(offset_i)   (M_1 = Rot_z(offset_1))

and the D-H frame i of the link that moves with joint i sits in its joint frame at
C_i = Trans_z(d_i)·Trans_x(a_i)·Rot_x(α_i) (a pinocchio operational frame ``dh<i>``;
``T_i = A_1 … A_i``).  Lengths in METRES (the D-H table's mm / 1000), angles rad,
gravity (0, 0, −g) in the base frame (MuJoCo's world −z).

**Link parameters** are given per link in its D-H frame i: mass m [kg], centre of mass
c [m] and inertia about the centre of mass I_c [kg·m²], both in D-H frame i
(:class:`LinkInertia`).  Pinocchio's dynamic parameters are 10 per link in its JOINT
frame, π_i = (m, m·c_J, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz) with the inertia about the
joint-frame origin; the joint-torque regressor is τ = Y(q, q̇, q̈)·π.

**Gravity parameters of the feedforward model** (docs/control.md): θ_g,i = (m_i, h_i), h_i = m_i·c_i
in D-H frame i [kg, kg·m], 24 numbers.  They are linear in π (and back):

    m·c_J = m·p_C + R_C·h     ⇔    h = R_Cᵀ·(m·c_J − m·p_C)      (C_i = (R_C, p_C))

so Y_g(q) = Y(q, 0, 0)[:, (m, m·c_J) columns]·L with L the block map θ_g → (m, m·c_J):
g(q) = Y_g(q)·θ_g, the torque the motors must supply to hold the arm (RNEA at rest).
pinocchio is imported inside the functions (heavy optional library, docs/architecture.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from beearm.arm.dh import DH_TABLE, JOINT_LIMITS_RAD, N_JOINTS

GRAVITY = 9.81  # m/s², the plant's default (sim/data/plant.toml [simulation] gravity)
N_PIN = 10  # pinocchio's dynamic parameters per link
N_GRAV = 4  # (m, hx, hy, hz) per link


@dataclass(frozen=True)
class LinkInertia:
    """One link's inertial parameters in its D-H frame i (SI: kg, m, kg·m²)."""

    mass: float
    com: tuple  # (3,) m, D-H frame i
    inertia: tuple  # (3, 3) kg·m² about the centre of mass, D-H frame i axes

    def gravity_params(self) -> np.ndarray:
        """(m, h) with h = m·c [kg, kg·m], D-H frame i: this link's block of θ_g."""
        return np.concatenate([[self.mass], self.mass * np.asarray(self.com, float)])


def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def dh_frame_in_joint(i: int) -> tuple[np.ndarray, np.ndarray]:
    """(R_C, p_C [m]) of D-H frame i in joint frame i (``i`` 0-based link index)."""
    row = DH_TABLE[i]
    return _rx(row.alpha), np.array([row.a, 0.0, row.d]) / 1000.0


def joint_placement(i: int) -> tuple[np.ndarray, np.ndarray]:
    """(R, p [m]) of joint frame i in its parent joint frame at q = 0 (0-based ``i``)."""
    row = DH_TABLE[i]
    if i == 0:
        return _rz(row.offset), np.zeros(3)
    R, p = dh_frame_in_joint(i - 1)
    return R @ _rz(row.offset), p


def build_model(links: list[LinkInertia] | None = None, gravity: float = GRAVITY):
    """The arm as a ``pinocchio.Model`` (6 revolute-z joints, frames ``dh1..dh6``).

    ``links``: six :class:`LinkInertia` in D-H frames (None: unit-free zero-mass links,
    enough for the regressor, which does not depend on them)."""
    import pinocchio as pin

    model = pin.Model()
    model.name = "beearm"
    parent = 0
    for i in range(N_JOINTS):
        R, p = joint_placement(i)
        lo, hi = JOINT_LIMITS_RAD[i]
        jid = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(R, p), f"j{i + 1}",
                             np.array([np.inf]), np.array([np.inf]), np.array([lo]), np.array([hi]))
        if links is not None:
            model.appendBodyToJoint(jid, link_inertia_joint_frame(i, links[i]), pin.SE3.Identity())
        else:
            model.appendBodyToJoint(jid, pin.Inertia.Zero(), pin.SE3.Identity())
        Rc, pc = dh_frame_in_joint(i)
        model.addFrame(pin.Frame(f"dh{i + 1}", jid, pin.SE3(Rc, pc), pin.FrameType.OP_FRAME))
        parent = jid
    model.gravity = pin.Motion(np.array([0.0, 0.0, -gravity]), np.zeros(3))
    return model


def link_inertia_joint_frame(i: int, link: LinkInertia):
    """``pinocchio.Inertia`` of link i (0-based) in its joint frame, from D-H frame i."""
    import pinocchio as pin

    Rc, pc = dh_frame_in_joint(i)
    com = pc + Rc @ np.asarray(link.com, float)
    inertia = Rc @ np.asarray(link.inertia, float) @ Rc.T
    return pin.Inertia(float(link.mass), com, inertia)


def dynamic_params(links: list[LinkInertia]) -> np.ndarray:
    """Pinocchio's 60 dynamic parameters π (10 per link, joint frames) of ``links``."""
    return np.concatenate([link_inertia_joint_frame(i, lk).toDynamicParameters()
                           for i, lk in enumerate(links)])


def gravity_params(links: list[LinkInertia]) -> np.ndarray:
    """θ_g (6, 4): (m, hx, hy, hz) per link, kg and kg·m in D-H frame i (the table's gravity block)."""
    return np.stack([lk.gravity_params() for lk in links])


def pin_to_gravity_map() -> np.ndarray:
    """K (24, 60): θ_g = K·π, pinocchio's parameters → the feedforward gravity block."""
    K = np.zeros((N_JOINTS * N_GRAV, N_JOINTS * N_PIN))
    for i in range(N_JOINTS):
        Rc, pc = dh_frame_in_joint(i)
        r, c = N_GRAV * i, N_PIN * i
        K[r, c] = 1.0
        K[r + 1:r + 4, c] = -Rc.T @ pc
        K[r + 1:r + 4, c + 1:c + 4] = Rc.T
    return K


def gravity_to_pin_map() -> np.ndarray:
    """L (60, 24): the (m, m·c_J) entries of π from θ_g (inertia entries zero); K·L = I."""
    L = np.zeros((N_JOINTS * N_PIN, N_JOINTS * N_GRAV))
    for i in range(N_JOINTS):
        Rc, pc = dh_frame_in_joint(i)
        r, c = N_PIN * i, N_GRAV * i
        L[r, c] = 1.0
        L[r + 1:r + 4, c] = pc
        L[r + 1:r + 4, c + 1:c + 4] = Rc
    return L


class Dynamics:
    """RNEA and regressors of one pinocchio model of the arm (built once, reused)."""

    def __init__(self, links: list[LinkInertia] | None = None, gravity: float = GRAVITY):
        import pinocchio as pin

        self._pin = pin
        self.model = build_model(links, gravity)
        self.data = self.model.createData()
        self._L = gravity_to_pin_map()

    def _q(self, q) -> np.ndarray:
        q = np.asarray(q, float)
        if q.shape != (N_JOINTS,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q must be {N_JOINTS} finite angles (rad), got {q!r}")
        return q

    def rnea(self, q, qd=None, qdd=None) -> np.ndarray:
        """Joint torques (N·m) for q, q̇, q̈ (rad, rad/s, rad/s²; None = 0) with the
        model's link inertias (no rotor inertia, no friction)."""
        z = np.zeros(N_JOINTS)
        return np.array(self._pin.rnea(self.model, self.data, self._q(q),
                                       z if qd is None else np.asarray(qd, float),
                                       z if qdd is None else np.asarray(qdd, float)))

    def gravity(self, q) -> np.ndarray:
        """g(q) (N·m): the torque the motors supply to hold the arm at q."""
        return np.array(self._pin.computeGeneralizedGravity(self.model, self.data, self._q(q)))

    def regressor(self, q, qd=None, qdd=None) -> np.ndarray:
        """Y (6, 60): τ = Y·π (``pinocchio.computeJointTorqueRegressor``)."""
        z = np.zeros(N_JOINTS)
        return np.array(self._pin.computeJointTorqueRegressor(
            self.model, self.data, self._q(q), z if qd is None else np.asarray(qd, float),
            z if qdd is None else np.asarray(qdd, float)))

    def gravity_regressor(self, q) -> np.ndarray:
        """Y_g (6, 24): g(q) = Y_g(q)·θ_g with θ_g = (m, h) per link in D-H frames."""
        return self.regressor(q) @ self._L

    def dh_frames(self, q) -> list[np.ndarray]:
        """T_1 … T_6 (4×4, metres) of the D-H frames at q (pinocchio's forward kinematics)."""
        pin = self._pin
        pin.framesForwardKinematics(self.model, self.data, self._q(q))
        out = []
        for i in range(N_JOINTS):
            out.append(np.array(self.data.oMf[self.model.getFrameId(f"dh{i + 1}")].homogeneous))
        return out

    def mass_matrix(self, q) -> np.ndarray:
        """M(q) (6×6, kg·m²) of the link inertias (CRBA, no rotor inertia)."""
        M = np.array(self._pin.crba(self.model, self.data, self._q(q)))
        return np.triu(M) + np.triu(M, 1).T
