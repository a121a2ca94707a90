"""The arm's geometry: standard Denavit–Hartenberg model of the paper's Table 1.

This is the one place the geometry is written down.  Everything else derives from it:
``beearm.arm.kinematics`` (FK/IK), the generated C header ``fw/include/beearm/gen/dh.h``,
and the MuJoCo model in ``beearm.sim``.

Convention (standard D-H, paper eq. 15): A_i = Rot_z(θ_i) · Trans_z(d_i) · Trans_x(a_i) ·
Rot_x(α_i), with θ_i = q_i + offset_i.  Lengths in mm, angles in rad.

Paper Table 1 (θ column = joint offset, degrees; lengths mm):
  1: α −90, d 110 (L0)     2: offset −90, α 90     3: α −90, d −265 (−L1)
  4: α 90                  5: α −90, d −235 (−L2)  6: offset 90, a 70 (L3)
The paper's printed ⁴A₅ has a typo (θ1 for θ5); the table is authoritative.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import radians


@dataclass(frozen=True)
class DHRow:
    offset: float  # rad, added to the joint variable q_i
    d: float  # mm
    a: float  # mm
    alpha: float  # rad


L0, L1, L2, L3 = 110.0, 265.0, 235.0, 70.0  # mm: base height, upper arm, forearm, tool

DH_TABLE: tuple[DHRow, ...] = (
    DHRow(offset=0.0, d=L0, a=0.0, alpha=radians(-90)),
    DHRow(offset=radians(-90), d=0.0, a=0.0, alpha=radians(90)),
    DHRow(offset=0.0, d=-L1, a=0.0, alpha=radians(-90)),
    DHRow(offset=0.0, d=0.0, a=0.0, alpha=radians(90)),
    DHRow(offset=0.0, d=-L2, a=0.0, alpha=radians(-90)),
    DHRow(offset=radians(90), d=0.0, a=L3, alpha=0.0),
)

N_JOINTS = len(DH_TABLE)

# Joint limits (degrees, [min, max] per joint, applied to the joint variable q_i, not to
# θ_i = q_i + offset_i).  The paper gives none; these are beearm's decision:
#  * they contain every Table 3 pattern with >= 45° margin;
#  * they keep every singular family of this arm INSIDE the workspace, so the solver is
#    exercised on them: shoulder q2 = ±90° (axes 1 and 3 aligned), wrist q5 = ±90° (axis
#    6 in the arm plane), elbow q4 = 0 (straight), and q4 = ±152.46° with q5 = ±90°
#    (axis 6 through the shoulder centre, cos q4 = -L2/L1);
#  * every range is strictly inside (-180°, 180°), so a joint value has exactly one
#    representation (no 2π aliases) and distances in joint space need no wrapping.
JOINT_LIMITS_DEG: tuple[tuple[float, float], ...] = (
    (-170.0, 170.0),
    (-125.0, 125.0),
    (-170.0, 170.0),
    (-155.0, 155.0),
    (-125.0, 125.0),
    (-175.0, 175.0),
)
JOINT_LIMITS_RAD: tuple[tuple[float, float], ...] = tuple(
    (radians(lo), radians(hi)) for lo, hi in JOINT_LIMITS_DEG
)
LIMIT_TOL_RAD = 1e-9  # a solution this far outside a limit (rounding) still counts as inside
