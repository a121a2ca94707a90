"""Feedforward duty from the motion profile: the reference twin of ``fw/src/feedforward.c``
(bk_ff_duty, bk_ff_quantise, bk_ff_step).

Per joint j (duty; parameters from the table's feedforward and gravity blocks, Q8.24):

    u_ff,j = ((ff_tau_j·g_j(q) + ff_v_j·q̇_j) + ff_c_j·sat(q̇_j / ff_c_vel_j, ±1)) + ff_a_j·q̈_j

with g from :func:`beearm.arm.gravity.gravity` — in double precision, the same operations
in the same order as the C (which is held to it to ≤ 1e-12 relative), then quantised once
to Q16.16 duty: sign(u)·floor(min(|u|·2^16, 2^17) + 0.5) (round half away from zero,
|u_ff| ≤ 2.0; NaN → 0).  :func:`step` takes the set-point as the integer tick gets it
(Q16.16 q, q̇, q̈, converted exactly), so its duties equal the firmware's except where the
double lies within rounding noise of a tie (tests count those).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from beearm.arm import gravity as gmodel
from beearm.arm.dh import N_JOINTS

FF_FRAC = 24       # Q8.24 parameters (beearm.tables.FF_FRAC)
U_MAX = 1 << 17    # |u_ff| ≤ 2.0 duty in Q16.16 (BK_FF_U_MAX)
_Q24 = 1.0 / (1 << FF_FRAC)
_Q16 = 1.0 / (1 << 16)


@dataclass(frozen=True)
class FFParams:
    """A table's feedforward: per joint raw Q8.24 (tau, v, c, c_vel, a) and θ_g raw Q8.24."""

    tau: tuple[int, ...]
    v: tuple[int, ...]
    c: tuple[int, ...]
    c_vel: tuple[int, ...]
    a: tuple[int, ...]
    gravity: tuple[int, ...]

    @classmethod
    def of_table(cls, t) -> "FFParams":
        """From a decoded table (``beearm.tables.Table``)."""
        ff = [jt["feedforward"] for jt in t.joints]
        return cls(*(tuple(int(f[k]) for f in ff) for k in ("ff_tau", "ff_v", "ff_c", "ff_c_vel", "ff_a")),
                   tuple(int(v) for v in t.gravity))

    @property
    def on(self) -> bool:
        return any(self.tau) or any(self.v) or any(self.c) or any(self.a) or any(self.gravity)

    @property
    def theta(self) -> np.ndarray:
        return np.array([v * _Q24 for v in self.gravity])


def duty(p: FFParams, q, qd, qdd) -> np.ndarray:
    """u_ff (duty, double) at one set-point (rad, rad/s, rad/s²)."""
    g = gmodel.gravity(q, p.theta)
    qd = [float(v) for v in np.asarray(qd, dtype=float).reshape(N_JOINTS)]
    qdd = [float(v) for v in np.asarray(qdd, dtype=float).reshape(N_JOINTS)]
    u = np.zeros(N_JOINTS)
    for j in range(N_JOINTS):
        r = qd[j] / (p.c_vel[j] * _Q24) if p.c_vel[j] > 0 else 0.0
        r = 1.0 if r > 1.0 else -1.0 if r < -1.0 else r
        u[j] = (((p.tau[j] * _Q24) * float(g[j]) + (p.v[j] * _Q24) * qd[j]) + (p.c[j] * _Q24) * r
                + (p.a[j] * _Q24) * qdd[j])
    return u


def quantise(u) -> np.ndarray:
    """Q16.16 duty of u (bk_ff_quantise): round half away from zero after |u·2^16| ≤ 2^17."""
    out = []
    for x in np.asarray(u, dtype=float).reshape(-1).tolist():
        y = x * 65536.0
        if math.isnan(y):
            out.append(0)
            continue
        a = min(abs(y), float(U_MAX))
        r = int(math.floor(a + 0.5))
        out.append(-r if y < 0.0 else r)
    return np.array(out, dtype=np.int64)


def step(p: FFParams, q16, qd16, qdd16) -> np.ndarray:
    """The tick's feedforward (bk_ff_step): Q16.16 set-point → Q16.16 duties (6)."""
    to = lambda a: np.asarray(a, dtype=np.int64).astype(np.float64) * _Q16  # noqa: E731  exact
    return quantise(duty(p, to(q16), to(qd16), to(qdd16)))
