"""The arm's gravity model as the firmware evaluates it, linear in its parameters: g(q) = Y_g(q)·θ_g (issue 13).

Reference (numpy) twin of ``fw/src/feedforward.c`` (same formulas, same order; held to
≤ 1e-12 relative by tests/control/test_feedforward.py) and the model ``beearm identify``
fits.  Definitions (docs/control.md "Feedforward"):

* link i (1..6) is the body that moves with joint i; its frame is D-H frame i,
  T_i = A_1 ⋯ A_i of :mod:`beearm.arm.dh`, positions in METRES;
* θ_g = 24 numbers, per link [m_i, h_i,x, h_i,y, h_i,z]: mass (kg) and first moment
  h_i = m_i·c_i (kg·m) of its centre of mass c_i, expressed in frame i;
* g0 = (0, 0, −9.81) m/s² in the base frame;
* g_j(q) = −Σ_{i ≥ j} [m_i·(z_{j−1} × (o_i − o_{j−1}))·g0 + (z_{j−1} × (R_i h_i))·g0]:
  the torque (N·m, positive along +z_{j−1}) the motor must supply to hold the arm.

With g0 along −z the triple product is (z × r)·g0 = −G·(z_x r_y − z_y r_x), so only the
x, y components enter.  ``gravity`` accumulates S = Σ_{i≥j}(m_i o_i + R_i h_i) and M =
Σ_{i≥j} m_i from the tip (as the C does); ``regressor`` writes the same terms per parameter.
Non-identifiable combinations are harmless: any θ with the same Y_g·θ gives the same g.
"""

from __future__ import annotations

import math

import numpy as np

from beearm.arm.dh import DH_TABLE, N_JOINTS

G = 9.81  # m/s², |g0| (BK_FF_G)
N_THETA = 4 * N_JOINTS

# the generated C constants (beearm/gen/dh.h): cos/sin of the twists exact for multiples of 90°
_OFFSET = tuple(r.offset for r in DH_TABLE)
_D_M = tuple(r.d / 1000.0 for r in DH_TABLE)
_A_M = tuple(r.a / 1000.0 for r in DH_TABLE)


def _exact_cs(a: float) -> tuple[float, float]:
    k = a / (math.pi / 2)
    if abs(k - round(k)) < 1e-12:
        return ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[int(round(k)) % 4]
    return math.cos(a), math.sin(a)


_CA, _SA = zip(*(_exact_cs(r.alpha) for r in DH_TABLE))


_S = (-1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
      2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10)
_C = (4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
      -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11)


def sincos(x: float) -> tuple[float, float]:
    """(sin x, cos x) as fw/src/feedforward.c sincos_ff computes them: Cody–Waite reduction
    by π/2, fdlibm's kernel polynomials on |r| ≤ π/4 (|error| ≤ 2.3·10⁻¹⁶); libm beyond 2^20."""
    x = float(x)
    if not abs(x) < 1048576.0:
        return float(np.sin(x)), float(np.cos(x))
    kf = x * 6.36619772367581382433e-01
    k = int(kf + 0.5 if kf >= 0.0 else kf - 0.5)
    r = (x - k * 1.57079632673412561417e+00) - k * 6.07710050650619224932e-11
    z = r * r
    s = r + r * z * (_S[0] + z * (_S[1] + z * (_S[2] + z * (_S[3] + z * (_S[4] + z * _S[5])))))
    c = (1.0 - 0.5 * z) + z * z * (_C[0] + z * (_C[1] + z * (_C[2] + z * (_C[3] + z * (_C[4] + z * _C[5])))))
    return ((s, c), (c, -s), (-s, -c), (-c, s))[k & 3]


def frames(q) -> tuple[np.ndarray, np.ndarray]:
    """D-H frames 0..6 at q (rad): origins o (7, 3) in m and rotations R (7, 3, 3) stored
    as columns (R[i][c] is column c: x, y, z of frame i in base coordinates)."""
    q = [float(v) for v in np.asarray(q, dtype=float).reshape(N_JOINTS)]
    o = [[0.0, 0.0, 0.0]]
    R = [[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]]
    for i in range(N_JOINTS):
        th = q[i] + _OFFSET[i]
        s, c = sincos(th)
        ca, sa = _CA[i], _SA[i]
        d, a = _D_M[i], _A_M[i]
        x0, y0, z0 = R[i]
        x, y, z, oi = [0.0] * 3, [0.0] * 3, [0.0] * 3, [0.0] * 3
        for r in range(3):
            yp = c * y0[r] - s * x0[r]
            x[r] = c * x0[r] + s * y0[r]
            y[r] = ca * yp + sa * z0[r]
            z[r] = ca * z0[r] - sa * yp
            oi[r] = (o[i][r] + d * z0[r]) + a * x[r]
        R.append([x, y, z])
        o.append(oi)
    return np.array(o), np.array(R)


def regressor(q) -> np.ndarray:
    """Y_g(q), shape (6, 24): g(q) = Y_g(q) @ θ_g; column 4(i−1)+k is link i's m (k = 0) or
    h_x, h_y, h_z (k = 1..3)."""
    o, R = frames(q)
    Y = np.zeros((N_JOINTS, N_THETA))
    for j in range(N_JOINTS):
        zx, zy = R[j][2][0], R[j][2][1]
        oj = o[j]
        for i in range(j, N_JOINTS):
            oi = o[i + 1]
            Y[j, 4 * i] = G * (zx * (oi[1] - oj[1]) - zy * (oi[0] - oj[0]))
            for k in range(3):
                Y[j, 4 * i + 1 + k] = G * (zx * R[i + 1][k][1] - zy * R[i + 1][k][0])
    return Y


def gravity(q, theta) -> np.ndarray:
    """g(q) (N·m, 6) for θ_g (24 numbers, SI), accumulated from the tip as the firmware does."""
    o, R = frames(q)
    th = [float(v) for v in np.asarray(theta, dtype=float).reshape(N_THETA)]
    g = np.zeros(N_JOINTS)
    sx = sy = m = 0.0
    for j in range(N_JOINTS - 1, -1, -1):
        t = th[4 * j: 4 * j + 4]
        oi, Ri = o[j + 1], R[j + 1]
        sx += ((t[0] * oi[0] + t[1] * Ri[0][0]) + t[2] * Ri[1][0]) + t[3] * Ri[2][0]
        sy += ((t[0] * oi[1] + t[1] * Ri[0][1]) + t[2] * Ri[1][1]) + t[3] * Ri[2][1]
        m += t[0]
        zx, zy = R[j][2][0], R[j][2][1]
        oj = o[j]
        g[j] = G * (zx * (sy - m * oj[1]) - zy * (sx - m * oj[0]))
    return g
