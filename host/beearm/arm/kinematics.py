"""Kinematics of the six-DOF arm: forward (D-H) and closed-form inverse — the reference.

Units: joint angles q in rad (the joint *variable*; the D-H angle is θ_i = q_i +
offset_i), lengths in mm.  Poses are 4×4 homogeneous transforms T = [[R, p], [0, 1]].
The geometry is ``beearm.arm.dh`` (paper Table 1); the C twin is ``fw/src/kinematics.c``
(same formulas in the same order; tests hold them to ≤ 1e-12).  Derivation:
``docs/kinematics.md``.

FK (paper eq. 15/19): T = A1 ··· A6, A_i = Rot_z(θ_i) Trans_z(d_i) Trans_x(a_i) Rot_x(α_i).

IK (equivalent to the paper's reverse coordinates, eqs. 20–31, but in a form that stays
exact at the singular poses where the paper's fails).  With Rx(±90°) conjugations the
chain collapses to
    R03 = Rz(θ1) Ry(θ2) Rz(θ3) Rx(−90°),   R36 = Rz(θ4) Ry(−θ5) Rz(θ6),
the shoulder axes 1–3 meet at S = (0, 0, L0), the elbow (axis 4) sits L1 from S, the
wrist point W = p − L3·x6 (axes 5, 6 meet there) L2 from the elbow.  In the tool frame
    u = Rᵀ(W − S) = L2·a(θ6) + L1·d,   a(φ) = (sin φ, cos φ, 0),   |d| = 1,
    Rz(θ6)·d = (cos θ5 sin θ4, cos θ4, −sin θ5 sin θ4).
1. θ6 from u·a(θ6) = κ = (|u|² + L2² − L1²)/(2 L2): ρ cos(θ6 − ψ) = κ with
   ρ = |u_xy|, ψ = atan2(u_x, u_y) → two roots, one when ρ = |κ|, none when ρ < |κ|.
2. d = (u − L2·a)/L1 → θ4 = ±atan2(√(d'_x² + d'_z²), d'_y), θ5 = atan2(∓d'_z, ±d'_x)
   (d' = Rz(θ6)·d): the elbow angle comes out of an atan2, well conditioned at θ4 = 0.
3. M = R·R36ᵀ·Rx(90°) = Rz(θ1) Ry(θ2) Rz(θ3): Z-Y-Z Euler, two branches ±θ2; θ3 from
   the well-conditioned θ1 ± θ3 (atan2 of R21 ∓ R12, R11 ± R22) so that θ1, θ3 stay
   consistent as sin θ2 → 0.
At most 2 × 2 × 2 = 8 solutions; those within the joint limits are returned, nearest
to the seed (Euclidean in joint space; no seed = zero configuration) first.

Singular families (D-H θ).  Near a singular set the pose fixes some joints only weakly;
every choice below stays within a tolerance band that moves the tool by a few
SING_TOL_MM (1e-10 mm, far inside the 1e-9 mm target) and takes the member nearest the
seed, so a seeded solve returns the seed's configuration when it is a solution:
* elbow straight, θ4 = 0 (Table 3 pattern 9): θ5 is free (the shoulder rotates about
  the S–W line instead) — θ5 := seed's q5; nearly straight (θ4 <= ELBOW_TILT_MAX) only
  u_z resolves the tilt — the θ5 family member nearest the seed's q5 (with θ4 up to
  √2·ELBOW_TILT_MAX, so a seed on the boundary is kept);
* shoulder, θ2 = 0 or π (q2 = ±90°, axes 1 and 3 aligned): only θ1 ± θ3 is fixed —
  split nearest to the seed within the limits; nearly aligned: the same inside the band
  that θ1's weak determination allows;
* wrist, θ5 = ±90° (axis 6 in the arm plane): the two θ6 roots merge — θ6 in the merged
  band nearest the seed's q6 (near the merge, with a seed, each root's band likewise);
* axis 6 through S (θ5 = ±90° and cos θ4 = −L2/L1): θ6 is free — θ6 := seed's q6.
If the seeded member of such a continuum violates a joint limit, the free joint is
scanned (FREE_GRID points) for in-limit members.  No seed = the zero configuration.
Known limitation (docs/kinematics.md): with two singularities stacked and no seed the
solver may report OutsideLimits although an in-limit member exists.

Limits: joint ranges ``beearm.arm.dh.JOINT_LIMITS_DEG`` (+ LIMIT_TOL_RAD).  A pose must be
finite, R orthonormal with det +1 to ORTHO_TOL, bottom row 0 0 0 1, else BadArgument.
"""

from __future__ import annotations

import math

import numpy as np

from beearm.arm import dh

# ---------------------------------------------------------------------------------------
# Constants shared with C (generated into fw/include/beearm/gen/*.h)

L0, L1, L2, L3 = dh.L0, dh.L1, dh.L2, dh.L3
N_JOINTS = dh.N_JOINTS
JOINT_LIMITS = np.array(dh.JOINT_LIMITS_RAD, dtype=float)  # rad, shape (6, 2)
JOINT_LIMITS.setflags(write=False)
LIMIT_TOL_RAD = dh.LIMIT_TOL_RAD
SING_TOL_MM = 1e-10  # distance (mm) from a singular set within which a pose counts as singular
ORTHO_TOL = 1e-6  # max |RᵀR − I| and |bottom row − (0 0 0 1)| accepted for a pose
DEDUP_TOL_RAD = 1e-10  # candidate solutions closer than this (max |Δq|) are one solution
MAX_SOLUTIONS = 8
FREE_GRID = 72  # scan points over a free joint's range when the seeded member is out of limits
BAND_MIN_RAD = 1e-10  # rad: narrower tolerance bands are not used (regular poses stay exact)
# Elbow tilt below which |u| cannot resolve θ4: |v(θ4)| = L1 + L2 − K θ4² + O(θ4⁴) with
# K = L1 L2 / (2 (L1 + L2)), so θ4 <= √(SING_TOL_MM / K) changes the reach by <= SING_TOL_MM.
ELBOW_TILT_MAX = math.sqrt(SING_TOL_MM / (L1 * L2 / (2.0 * (L1 + L2))))
# The θ4 a nearly-straight solve may return: √2 · ELBOW_TILT_MAX (the reach then differs
# by <= 2 SING_TOL_MM).  Not ELBOW_TILT_MAX itself: whether a pose counts as nearly
# straight is decided on |u| to its rounding (≈ 1e-13 mm), so a seed whose θ4 sits at the
# boundary — an exact solution — could otherwise be rejected by a hair and θ5 moved by
# up to 1e-3 rad along the family (found by the property test, seed 76376).
ELBOW_TILT_BAND = math.sqrt(2.0) * ELBOW_TILT_MAX

_PI = math.pi
_HALF_PI = 0.5 * math.pi
_TWO_PI = 2.0 * math.pi


# ---------------------------------------------------------------------------------------
# Errors (codes = the C firmware's BK_E_* values)

class KinematicsError(ValueError):
    """Base of the kinematics errors; ``code`` is the C status (BK_E_*)."""

    code = -99
    c_name = "BK_E_INTERNAL"


class Unreachable(KinematicsError):
    """The pose cannot be reached by the arm (wrist point or orientation out of reach)."""

    code = -1
    c_name = "BK_E_UNREACHABLE"


class OutsideLimits(Unreachable):
    """The pose is reachable by the geometry, but only with joints outside their limits."""

    code = -2
    c_name = "BK_E_LIMITS"


class BadArgument(KinematicsError):
    """Malformed input: wrong shape, non-finite values, or T not a rigid transform."""

    code = -3
    c_name = "BK_E_BADARG"


ERRORS: tuple[type[KinematicsError], ...] = (Unreachable, OutsideLimits, BadArgument)


def error_for_code(code: int) -> type[KinematicsError]:
    for cls in ERRORS:
        if cls.code == code:
            return cls
    return KinematicsError


# ---------------------------------------------------------------------------------------
# D-H structure this closed form relies on (checked at import: dh.py is the one source)

def _exact_cs(angle: float) -> tuple[float, float]:
    """cos, sin of a D-H twist, exact (0, ±1) for multiples of 90° so FK has no 6e-17 noise."""
    quarter = angle / _HALF_PI
    k = round(quarter)
    if abs(quarter - k) < 1e-12:
        return ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[k % 4]
    return math.cos(angle), math.sin(angle)


_DH_D = tuple(r.d for r in dh.DH_TABLE)
_DH_A = tuple(r.a for r in dh.DH_TABLE)
_DH_OFF = tuple(r.offset for r in dh.DH_TABLE)
_DH_CA = tuple(_exact_cs(r.alpha)[0] for r in dh.DH_TABLE)
_DH_SA = tuple(_exact_cs(r.alpha)[1] for r in dh.DH_TABLE)


def _check_structure() -> None:
    want_sa = (-1.0, 1.0, -1.0, 1.0, -1.0, 0.0)
    want_ca = (0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    want_d = (L0, 0.0, -L1, 0.0, -L2, 0.0)
    want_a = (0.0, 0.0, 0.0, 0.0, 0.0, L3)
    if _DH_SA != want_sa or _DH_CA != want_ca or _DH_D != want_d or _DH_A != want_a:
        raise RuntimeError(
            "beearm.arm.dh no longer has the structure the closed-form IK assumes "
            "(spherical shoulder, elbow, 2-axis wrist, tool offset along x6): "
            "re-derive docs/kinematics.md before changing the D-H table"
        )
    if not (L1 > L2 > 0 and L3 > 0):
        raise RuntimeError("closed-form IK assumes L1 > L2 > 0 and L3 > 0")


_check_structure()


# ---------------------------------------------------------------------------------------
# Forward kinematics (vectorised)

def fk(q) -> np.ndarray:
    """Pose of the tool for joint vector(s) q (rad): shape (6,) → (4, 4), (N, 6) → (N, 4, 4).

    Joint limits are not enforced (FK is defined everywhere); non-finite q → BadArgument.
    """
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (N_JOINTS,) or q.ndim not in (1, 2):
        raise BadArgument(f"q must have shape (6,) or (N, 6), got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise BadArgument("q must be finite")
    qb = q.reshape(-1, N_JOINTS)
    n = qb.shape[0]
    T = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
    for i in range(N_JOINTS):
        th = qb[:, i] + _DH_OFF[i]
        ct, st = np.cos(th), np.sin(th)
        ca, sa, a, d = _DH_CA[i], _DH_SA[i], _DH_A[i], _DH_D[i]
        A = np.zeros((n, 4, 4))
        A[:, 0, 0], A[:, 0, 1], A[:, 0, 2], A[:, 0, 3] = ct, -st * ca, st * sa, a * ct
        A[:, 1, 0], A[:, 1, 1], A[:, 1, 2], A[:, 1, 3] = st, ct * ca, -ct * sa, a * st
        A[:, 2, 1], A[:, 2, 2], A[:, 2, 3] = sa, ca, d
        A[:, 3, 3] = 1.0
        T = T @ A
    return T[0] if q.ndim == 1 else T


def within_limits(q, tol: float = LIMIT_TOL_RAD) -> bool | np.ndarray:
    """True where every joint of q ((6,) or (N, 6), rad) is finite and inside its limits."""
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (N_JOINTS,):
        raise BadArgument(f"q must have shape (6,) or (N, 6), got {q.shape}")
    ok = np.all((q >= JOINT_LIMITS[:, 0] - tol) & (q <= JOINT_LIMITS[:, 1] + tol), axis=-1)
    return bool(ok) if q.ndim == 1 else ok


def pose_error(T_a, T_b) -> tuple[float, float]:
    """(position error in mm, orientation error in rad) between two poses."""
    T_a, T_b = np.asarray(T_a, dtype=float), np.asarray(T_b, dtype=float)
    dp = float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]))
    Rd = T_a[:3, :3].T @ T_b[:3, :3]
    # angle of the relative rotation from its skew part (accurate for small angles)
    s = 0.5 * math.sqrt((Rd[2, 1] - Rd[1, 2]) ** 2 + (Rd[0, 2] - Rd[2, 0]) ** 2 + (Rd[1, 0] - Rd[0, 1]) ** 2)
    c = 0.5 * (Rd[0, 0] + Rd[1, 1] + Rd[2, 2] - 1.0)
    return dp, math.atan2(s, c)


# ---------------------------------------------------------------------------------------
# Inverse kinematics (scalar math on purpose: the C twin performs the same operations)

def _wrap(x: float) -> float:
    """x mod 2π into [−π, π] (IEEE remainder: exact, same in C)."""
    return math.remainder(x, _TWO_PI)


def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


def _matmul_t(A, B):
    """A · Bᵀ for 3×3 row tuples."""
    return tuple(
        tuple(A[i][0] * B[j][0] + A[i][1] * B[j][1] + A[i][2] * B[j][2] for j in range(3))
        for i in range(3)
    )


def _r36(t4: float, t5: float, t6: float):
    """Rz(t4) Ry(−t5) Rz(t6) (D-H angles), rows."""
    c4, s4, c5, s5, c6, s6 = math.cos(t4), math.sin(t4), math.cos(t5), math.sin(t5), math.cos(t6), math.sin(t6)
    # Ry(−t5) = [[c5, 0, −s5], [0, 1, 0], [s5, 0, c5]]
    m00, m02, m20, m22 = c4 * c5, -c4 * s5, s5, c5
    m10, m12 = s4 * c5, -s4 * s5
    # [Rz(t4) Ry(−t5)] = [[m00, −s4, m02], [m10, c4, m12], [m20, 0, m22]]; times Rz(t6)
    return (
        (m00 * c6 - s4 * s6, -m00 * s6 - s4 * c6, m02),
        (m10 * c6 + c4 * s6, -m10 * s6 + c4 * c6, m12),
        (m20 * c6, -m20 * s6, m22),
    )


def _validate_pose(T) -> tuple[tuple, tuple]:
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4):
        raise BadArgument(f"T must be a 4x4 homogeneous transform, got shape {T.shape}")
    if not np.all(np.isfinite(T)):
        raise BadArgument("T must be finite")
    if np.max(np.abs(T[3] - (0.0, 0.0, 0.0, 1.0))) > ORTHO_TOL:
        raise BadArgument("T's bottom row must be 0 0 0 1")
    R = T[:3, :3]
    if np.max(np.abs(R.T @ R - np.eye(3))) > ORTHO_TOL or np.linalg.det(R) <= 0.0:
        raise BadArgument(f"T's rotation must be orthonormal with det +1 (to {ORTHO_TOL:g})")
    Rt = tuple(tuple(float(x) for x in row) for row in R)
    pt = (float(T[0, 3]), float(T[1, 3]), float(T[2, 3]))
    return Rt, pt


def _validate_seed(seed) -> tuple[float, ...] | None:
    if seed is None:
        return None
    s = np.asarray(seed, dtype=float)
    if s.shape != (N_JOINTS,):
        raise BadArgument(f"seed must have shape (6,), got {s.shape}")
    if not np.all(np.isfinite(s)):
        raise BadArgument("seed must be finite")
    return tuple(float(x) for x in s)


def _seed_t5(seed) -> float:
    """D-H θ5 for a free wrist roll: the seed's q5, clamped to the limits."""
    q5 = seed[4]
    return _clamp(q5, float(JOINT_LIMITS[4, 0]), float(JOINT_LIMITS[4, 1])) + _DH_OFF[4]


def _seed_t6(seed) -> float:
    """D-H θ6 for a free θ6: the seed's q6, clamped to the limits."""
    q6 = seed[5]
    return _clamp(q6, float(JOINT_LIMITS[5, 0]), float(JOINT_LIMITS[5, 1])) + _DH_OFF[5]


def _nearest_sin_at_least(t: float, smin: float) -> float:
    """The angle nearest t whose |sin| >= smin (0 < smin <= 1)."""
    if math.fabs(math.sin(t)) >= smin:
        return t
    a = math.asin(smin)
    best = t
    best_d = 10.0
    for c in (a, _PI - a, -a, a - _PI):
        dc = _wrap(c - t)
        if math.fabs(dc) < best_d:
            best_d = math.fabs(dc)
            best = t + dc
    return best


def _wrist_solutions(u, seed, seeded: bool = True):
    """(θ4, θ5, θ6) D-H triples placing S at u (tool frame), and the index of the joint
    taken from the seed because the pose leaves it free (4, 5, or −1); raises Unreachable."""
    free = -1
    ux, uy, uz = u
    r = math.sqrt(ux * ux + uy * uy + uz * uz)
    reach = L1 + L2
    if r > reach + SING_TOL_MM:
        raise Unreachable(f"wrist point {r:.6g} mm from the shoulder, reach is {reach:g} mm")
    if r < L1 - L2 - SING_TOL_MM:
        raise Unreachable(f"wrist point {r:.6g} mm from the shoulder, inner reach is {L1 - L2:g} mm")
    out = []
    if r >= reach - SING_TOL_MM and math.fabs(uz) <= SING_TOL_MM:
        # Elbow straight: d = a, θ4 = 0, θ6 = ψ; θ5 free (the shoulder compensates).
        out.append((0.0, _seed_t5(seed), math.atan2(ux, uy)))
        return out, 4
    if r >= reach - SING_TOL_MM and math.fabs(uz) <= L1 * ELBOW_TILT_MAX:
        # Nearly straight (θ4 <= ELBOW_TILT_MAX): |u| no longer resolves the tilt, only
        # u_z = −L1 sin θ4 sin θ5 does, so the poses within 2 SING_TOL_MM form a family
        # in θ5; take the member nearest the seed's θ5 with |sin θ5| large enough.
        t5 = _nearest_sin_at_least(_seed_t5(seed), math.fabs(uz) / (L1 * ELBOW_TILT_BAND))
        s4 = -uz / (L1 * math.sin(t5))
        t4 = math.asin(s4)
        vx, vy = math.cos(t5) * L1 * s4, L2 + L1 * math.cos(t4)
        out.append((t4, t5, math.atan2(ux, uy) - math.atan2(vx, vy)))
        return out, 4
    rho = math.sqrt(ux * ux + uy * uy)
    kappa = (r * r + L2 * L2 - L1 * L1) / (2.0 * L2)
    # |u·a(θ6) − κ| <= eps moves the tool by <= SING_TOL_MM (|d| error × L1 = (L2/L1)·eps)
    eps = SING_TOL_MM * L1 / L2
    if rho < math.fabs(kappa) - eps:
        raise Unreachable("orientation unreachable: no wrist angle places the elbow (ρ < |κ|)")
    if rho <= SING_TOL_MM:
        # Axis 6 through the shoulder centre (then |κ| <= SING_TOL_MM + eps): θ6 free.
        phis = [_seed_t6(seed)]
        free = 5
    else:
        psi = math.atan2(ux, uy)
        c_hi, c_lo = (kappa + eps) / rho, (kappa - eps) / rho
        if c_hi >= 1.0 or c_lo <= -1.0:
            # The two roots merge (wrist singular, θ5 = ±90°): every θ6 with
            # |θ6 − ψ − centre| <= half keeps the pose; take the one nearest the seed.
            if c_hi >= 1.0 and c_lo <= -1.0:
                centre, half = 0.0, _PI
            elif c_hi >= 1.0:
                centre, half = 0.0, math.acos(c_lo)
            else:
                centre, half = _PI, _PI - math.acos(c_hi)
            free = 5  # within the band θ6 is (nearly) free: a limit retry may scan it
            x = _wrap(_seed_t6(seed) - psi - centre)
            phis = [psi + centre + _clamp(x, -half, half)]
        else:
            gap = rho - math.fabs(kappa)  # > eps here; ρ² − κ² = gap·(ρ + |κ|)
            delta = math.atan2(math.sqrt(gap * (rho + math.fabs(kappa))), kappa)
            phis = [psi + delta, psi - delta]
            # Near the merge each root has a tolerance band θ6 − ψ ∈ ±[a_in, a_out]; when it
            # is wide enough to matter, take the point of the band nearest the seed.
            a_in, a_out = math.acos(c_hi), math.acos(c_lo)
            if seeded and 0.5 * (a_out - a_in) > BAND_MIN_RAD:
                x = _wrap(_seed_t6(seed) - psi)
                phis = [psi + _clamp(x, a_in, a_out), psi + _clamp(x, -a_out, -a_in)]
    for phi in phis:
        cp, sp = math.cos(phi), math.sin(phi)
        dx, dy, dz = (ux - L2 * sp) / L1, (uy - L2 * cp) / L1, uz / L1
        nd = math.sqrt(dx * dx + dy * dy + dz * dz)
        dx, dy, dz = dx / nd, dy / nd, dz / nd
        ex = cp * dx - sp * dy  # Rz(φ)·d
        ey = sp * dx + cp * dy
        h = math.sqrt(ex * ex + dz * dz)
        t4 = math.atan2(h, ey)
        t5 = math.atan2(-dz, ex)
        out.append((t4, t5, phi))
        out.append((-t4, t5 + _PI, phi))
    return out, free


def _split_sum(total: float, sign: float, s1: float, s3: float, lim1, lim3, band=None):
    """q1, q3 with q1 + sign·q3 ≡ total (mod 2π), nearest to (s1, s3), within the limits.

    Minimises (q1 − s1)² + (q3 − s3)² along the line q3 = sign·(total_k − q1) for the
    2π-aliases total_k of total, optionally with q1 inside band = (centre, half) (mod 2π);
    returns None if nothing meets the limits.
    """
    best = None
    for k in (-1, 0, 1):
        tk = total + k * _TWO_PI
        if sign > 0:  # q3 = tk − q1
            t = 0.5 * (s1 + tk - s3)
            lo, hi = max(lim1[0], tk - lim3[1]), min(lim1[1], tk - lim3[0])
        else:  # q3 = q1 − tk
            t = 0.5 * (s1 + s3 + tk)
            lo, hi = max(lim1[0], tk + lim3[0]), min(lim1[1], tk + lim3[1])
        for m in (0,) if band is None else (-1, 0, 1):
            blo, bhi = lo, hi
            if band is not None:
                blo = max(lo, band[0] - band[1] + m * _TWO_PI)
                bhi = min(hi, band[0] + band[1] + m * _TWO_PI)
            if blo > bhi:
                continue
            q1 = _clamp(t, blo, bhi)
            q3 = sign * (tk - q1)
            cost = (q1 - s1) * (q1 - s1) + (q3 - s3) * (q3 - s3)
            if best is None or cost < best[0]:
                best = (cost, q1, q3)
    return None if best is None else (best[1], best[2])


_LIM_TOL = tuple((float(lo) - LIMIT_TOL_RAD, float(hi) + LIMIT_TOL_RAD) for lo, hi in JOINT_LIMITS)
_LIM1 = (float(JOINT_LIMITS[0, 0]), float(JOINT_LIMITS[0, 1]))
_LIM3 = (float(JOINT_LIMITS[2, 0]), float(JOINT_LIMITS[2, 1]))


def _shoulder_solutions(R, t456, seed):
    """(θ1, θ2, θ3) D-H triples with Rz(θ1)Ry(θ2)Rz(θ3) = R·R36ᵀ·Rx(90°)."""
    R36 = _r36(*t456)
    R03 = _matmul_t(R, R36)  # R · R36ᵀ
    # M = R03 · Rx(90°): columns (r1, r3, −r2) of R03
    M = tuple((row[0], row[2], -row[1]) for row in R03)
    cb = M[2][2]
    sb = math.sqrt(M[0][2] * M[0][2] + M[1][2] * M[1][2])
    o1, o3 = _DH_OFF[0], _DH_OFF[2]
    out = []
    if sb <= SING_TOL_MM / (L1 + L2 + L3):
        # Axes 1 and 3 aligned: only θ1 + θ3 (θ2 = 0) or θ1 − θ3 (θ2 = π) is fixed.
        if cb > 0.0:
            total = math.atan2(M[1][0] - M[0][1], M[0][0] + M[1][1])  # θ1 + θ3
            sign, b = 1.0, 0.0
            total_q = total - o1 - o3
        else:
            total = math.atan2(-(M[1][0] + M[0][1]), -(M[0][0] - M[1][1]))  # θ1 − θ3
            sign, b = -1.0, _PI
            total_q = total - o1 + o3
        split = _split_sum(_wrap(total_q), sign, seed[0], seed[2], _LIM1, _LIM3)
        if split is not None:
            out.append((split[0] + o1, b, split[1] + o3))
        return out
    sum13 = math.atan2(M[1][0] - M[0][1], M[0][0] + M[1][1])
    dif13 = math.atan2(-(M[1][0] + M[0][1]), -(M[0][0] - M[1][1]))
    # Near alignment θ1 is weakly determined: moving it by Δ (θ3 following) turns the tool
    # by <= sin θ2·|Δ|, so θ1 may move by half: take the split nearest the seed there.
    half = SING_TOL_MM / ((L1 + L2 + L3) * sb)
    if cb >= 0.0:
        sign, total_q = 1.0, sum13 - o1 - o3
    else:
        sign, total_q = -1.0, dif13 - o1 + o3
    for sg in (1.0, -1.0):
        t1 = math.atan2(sg * M[1][2], sg * M[0][2])
        t2 = math.atan2(sg * sb, cb)
        t3 = sum13 - t1 if cb >= 0.0 else t1 - dif13
        if half > BAND_MIN_RAD:
            split = _split_sum(_wrap(total_q), sign, seed[0], seed[2], _LIM1, _LIM3,
                               band=(_wrap(t1 - o1), half))
            if split is not None:
                t1, t3 = split[0] + o1, split[1] + o3
        out.append((t1, t2, t3))
    return out


def _solve(Rt, pt, seed) -> list[tuple[float, ...]]:
    """All in-limit solutions (q tuples, sorted by distance from seed); raises on failure."""
    x6 = (Rt[0][0], Rt[1][0], Rt[2][0])
    wx, wy, wz = pt[0] - L3 * x6[0], pt[1] - L3 * x6[1], pt[2] - L3 * x6[2] - L0
    u = (
        Rt[0][0] * wx + Rt[1][0] * wy + Rt[2][0] * wz,
        Rt[0][1] * wx + Rt[1][1] * wy + Rt[2][1] * wz,
        Rt[0][2] * wx + Rt[1][2] * wy + Rt[2][2] * wz,
    )
    # No seed = the zero configuration, for the ordering and for every free angle; only
    # the θ6 root bands (a refinement towards a real seed) are skipped without one.
    seeded = seed is not None
    seed = (0.0,) * N_JOINTS if seed is None else seed
    s = seed
    cands: list[tuple[float, ...]] = []
    dists: list[float] = []
    wrist, free = _wrist_solutions(u, seed, seeded)
    n_geom = _collect(Rt, wrist, seed, s, cands, dists)
    if not cands and free >= 0:
        # A continuum whose seeded member violates a limit: scan the free joint's range
        # (FREE_GRID points) and keep the in-limit members nearest the seed.
        lo, hi = float(JOINT_LIMITS[free, 0]), float(JOINT_LIMITS[free, 1])
        for k in range(FREE_GRID):
            trial = list(s)
            trial[free] = lo + (hi - lo) * (k + 0.5) / FREE_GRID
            wrist, _ = _wrist_solutions(u, tuple(trial), seeded)
            n_geom += _collect(Rt, wrist, tuple(trial), s, cands, dists)
    if not cands:
        if n_geom == 0:
            raise OutsideLimits("singular pose: no split of the aligned shoulder angles meets the limits")
        raise OutsideLimits(f"all {n_geom} solutions of the pose violate the joint limits")
    return cands


def _collect(Rt, wrist, seed, s, cands, dists) -> int:
    """Add the in-limit solutions over the wrist triples to cands (kept sorted by squared
    distance from s, at most MAX_SOLUTIONS, near-duplicates dropped); returns how many
    geometric solutions there were.  Same bounded stable insertion as the C code."""
    lim = _LIM_TOL
    n_geom = 0
    for t456 in wrist:
        for t123 in _shoulder_solutions(Rt, t456, seed):
            n_geom += 1
            th = t123 + t456
            q = tuple(_wrap(th[i] - _DH_OFF[i]) for i in range(N_JOINTS))
            if not all(lim[i][0] <= q[i] <= lim[i][1] for i in range(N_JOINTS)):
                continue
            if any(max(math.fabs(q[i] - c[i]) for i in range(N_JOINTS)) <= DEDUP_TOL_RAD for c in cands):
                continue
            d = 0.0
            for i in range(N_JOINTS):
                e = q[i] - s[i]
                d += e * e
            if len(cands) == MAX_SOLUTIONS and not dists[-1] > d:
                continue
            pos = len(cands)
            while pos > 0 and dists[pos - 1] > d:
                pos -= 1
            cands.insert(pos, q)
            dists.insert(pos, d)
            del cands[MAX_SOLUTIONS:], dists[MAX_SOLUTIONS:]
    return n_geom


def ik(T, seed=None) -> list[np.ndarray]:
    """Every closed-form solution of pose T within the joint limits, nearest to seed first.

    T: 4×4 (mm).  seed: (6,) rad or None (= zero configuration).  Raises Unreachable,
    OutsideLimits (a subclass of Unreachable) or BadArgument.  At singular poses the free
    angle is taken from the seed (see the module docstring).
    """
    Rt, pt = _validate_pose(T)
    sols = _solve(Rt, pt, _validate_seed(seed))
    return [np.array(q) for q in sols]


def ik_nearest(T, seed) -> np.ndarray:
    """The solution of T nearest to seed (required; (6,) rad)."""
    if seed is None:
        raise BadArgument("ik_nearest needs a seed (the current joint vector)")
    return ik(T, seed)[0]


# ---------------------------------------------------------------------------------------
# The paper's Table 3 test patterns (degrees), used by tests, the CLI and the C tests

TABLE3_DEG: tuple[tuple[float, ...], ...] = (
    (-60.0, -60.0, -60.01, 40.0, 50.0, 60.0),
    (-70.0, -70.0, -70.0, 50.0, -60.0, -70.0),
    (-45.0, -25.0, -35.0, 85.0, -65.0, -35.0),
    (50.0, 60.0, 70.0, 70.0, 60.0, 5.0),
    (60.0, -50.0, 80.0, 60.0, 50.0, 20.0),
    (-20.0, -75.0, 40.0, 30.0, 10.0, -25.0),
    (15.0, 20.0, 25.0, 30.0, 35.0, 45.0),
    (25.0, 30.0, 35.0, 40.0, 45.0, 50.0),
    (10.0, 20.0, -30.0, 0.0, 5.0, -10.0),
    (-30.0, -15.0, 10.0, 20.0, 45.0, -20.0),
)


def table3_rad() -> np.ndarray:
    return np.radians(np.array(TABLE3_DEG))


# ---------------------------------------------------------------------------------------
# Generated C headers (registered in beearm.codegen)

def _c_double(x: float) -> str:
    """Shortest round-trip decimal (C parses it to the same double), parenthesised if < 0."""
    s = repr(float(x))
    s = s if ("." in s or "e" in s or "n" in s) else s + ".0"
    return f"({s})" if s.startswith("-") else s


def _dh_header() -> str:
    rows = dh.DH_TABLE
    lines = [
        "/* GENERATED by `make generate` from host/beearm/arm/dh.py (beearm.arm.kinematics:generated_files).",
        " * Do not edit.  D-H model of the arm (paper Table 1, standard D-H: A_i = Rot_z(theta_i)",
        " * Trans_z(d_i) Trans_x(a_i) Rot_x(alpha_i), theta_i = q_i + offset_i) and joint limits.",
        " * Lengths mm, angles rad; cos/sin of the twists are exact for multiples of 90 deg. */",
        "#ifndef BEEARM_GEN_DH_H",
        "#define BEEARM_GEN_DH_H",
        "",
        f"#define BK_N_JOINTS {N_JOINTS}",
        "",
        f"#define BK_DH_L0 {_c_double(L0)} /* mm, base height (d1) */",
        f"#define BK_DH_L1 {_c_double(L1)} /* mm, shoulder centre to elbow (-d3) */",
        f"#define BK_DH_L2 {_c_double(L2)} /* mm, elbow to wrist point (-d5) */",
        f"#define BK_DH_L3 {_c_double(L3)} /* mm, wrist point to tool along x6 (a6) */",
        "",
    ]
    def init(name, vals, unit):
        return f"#define {name} {{ {', '.join(_c_double(v) for v in vals)} }} /* {unit} */"
    lines += [
        init("BK_DH_OFFSET_INIT", [r.offset for r in rows], "rad"),
        init("BK_DH_D_INIT", [r.d for r in rows], "mm"),
        init("BK_DH_A_INIT", [r.a for r in rows], "mm"),
        init("BK_DH_ALPHA_INIT", [r.alpha for r in rows], "rad"),
        init("BK_DH_COS_ALPHA_INIT", _DH_CA, "exact"),
        init("BK_DH_SIN_ALPHA_INIT", _DH_SA, "exact"),
        "",
    ]
    for i, r in enumerate(rows):
        lines.append(f"#define BK_DH_OFFSET{i + 1} {_c_double(r.offset)}")
    lines.append("")
    lines.append("/* Joint limits (rad) on q_i; see host/beearm/arm/dh.py for why these. */")
    lines.append(init("BK_JOINT_MIN_INIT", [lo for lo, _ in dh.JOINT_LIMITS_RAD], "rad"))
    lines.append(init("BK_JOINT_MAX_INIT", [hi for _, hi in dh.JOINT_LIMITS_RAD], "rad"))
    for i, (lo, hi) in enumerate(dh.JOINT_LIMITS_RAD):
        d_lo, d_hi = dh.JOINT_LIMITS_DEG[i]
        lines.append(f"#define BK_JOINT{i + 1}_MIN {_c_double(lo)} /* {d_lo:g} deg */")
        lines.append(f"#define BK_JOINT{i + 1}_MAX {_c_double(hi)} /* {d_hi:g} deg */")
    lines.append(f"#define BK_LIMIT_TOL_RAD {_c_double(LIMIT_TOL_RAD)}")
    lines += ["", "#endif", ""]
    return "\n".join(lines)


def _consts_header() -> str:
    lines = [
        "/* GENERATED by `make generate` from host/beearm/arm/kinematics.py (beearm.arm.kinematics:generated_files).",
        " * Do not edit.  Status codes (one per Python exception class) and the solver's",
        " * tolerances, shared by the Python reference and the C firmware. */",
        "#ifndef BEEARM_GEN_KINEMATICS_CONSTS_H",
        "#define BEEARM_GEN_KINEMATICS_CONSTS_H",
        "",
        "enum bk_status {",
        "    BK_OK = 0,",
    ]
    for cls in ERRORS:
        doc = (cls.__doc__ or "").strip().split("\n")[0]
        lines.append(f"    {cls.c_name} = {cls.code}, /* beearm.arm.kinematics.{cls.__name__}: {doc} */")
    lines += [
        "};",
        "",
        f"#define BK_IK_SING_TOL_MM {_c_double(SING_TOL_MM)} /* mm: distance to a singular set treated as on it */",
        f"#define BK_IK_ORTHO_TOL {_c_double(ORTHO_TOL)} /* max |R^T R - I|, |bottom row - (0 0 0 1)| */",
        f"#define BK_IK_DEDUP_TOL_RAD {_c_double(DEDUP_TOL_RAD)} /* solutions closer than this are one */",
        f"#define BK_IK_ELBOW_TILT_MAX {_c_double(ELBOW_TILT_MAX)} /* rad: below, |u| does not resolve theta4 */",
        f"#define BK_IK_ELBOW_TILT_BAND {_c_double(ELBOW_TILT_BAND)} /* rad: largest theta4 a nearly-straight solve returns */",
        f"#define BK_IK_BAND_MIN_RAD {_c_double(BAND_MIN_RAD)} /* rad: narrower tolerance bands unused */",
        f"#define BK_IK_FREE_GRID {FREE_GRID} /* scan points over a free joint when the seeded member is out of limits */",
        f"#define BK_PI {_c_double(math.pi)}",
        "",
        "#endif",
        "",
    ]
    return "\n".join(lines)


def _table3_header() -> str:
    lines = [
        "/* GENERATED by `make generate` from host/beearm/arm/kinematics.py TABLE3_DEG (beearm.arm.kinematics:",
        " * generated_files).  Do not edit.  The paper's Table 3 test patterns, degrees. */",
        "#ifndef BEEARM_TESTS_KINEMATICS_TABLE3_H",
        "#define BEEARM_TESTS_KINEMATICS_TABLE3_H",
        "",
        f"#define BK_TABLE3_N {len(TABLE3_DEG)}",
        "static const double bk_table3_deg[BK_TABLE3_N][6] = {",
    ]
    for row in TABLE3_DEG:
        lines.append("    { " + ", ".join(f"{v:.3f}" for v in row) + " },")
    lines += ["};", "", "#endif", ""]
    return "\n".join(lines)


def generated_files() -> dict[str, str]:
    return {
        "fw/include/beearm/gen/dh.h": _dh_header(),
        "fw/include/beearm/gen/kinematics_consts.h": _consts_header(),
        "fw/tests/kinematics_table3.h": _table3_header(),
    }
