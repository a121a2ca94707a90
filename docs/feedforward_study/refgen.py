"""Double-precision reference (q, q̇, q̈) of the demo circle, as the firmware's stream
computes it (bk_path_ik_next returns q̇/q̈ too): beearm.trajectory's Python twin of the
circle + seeded IK, aligned tick-for-tick to the fw-host log's Q16.16 q_target."""
import numpy as np
from beearm import armconfig, kinematics, experiments as E
from beearm import trajectory as tr

def circle_ref(q_target_log, radius=40.0, period=4.0, ts=1e-3):
    q0 = np.array(E.HOME_Q)
    T = kinematics.fk(q0)
    g = E.circle_geometry(radius, q0)
    ramp = min(period / 4, 0.5)
    v = tr.TWO_PI * radius / period
    path = tr.Circle(np.array(g["centre_mm"]), radius, T[:3, :3], axes=([1.0, 0, 0], [0, 1.0, 0]),
                     period=period, accel=v / ramp, ts=ts)
    lim = armconfig.derive()
    s = tr.path_to_joints(path, q0, lim["vmax"], lim["amax"])
    n = len(q_target_log)
    qt = np.where(np.isfinite(q_target_log), q_target_log, 0.0)
    q16 = np.floor(s.q * 65536 + 0.5) / 65536
    best = None
    for k0 in range(380, 460):  # where the stream starts in the log
        if k0 + len(q16) > n: break
        err = np.abs(qt[k0:k0 + len(q16)] - q16).max()
        if best is None or err < best[1]: best = (k0, err)
    k0, err = best
    q = np.repeat(qt[:1], n, axis=0).astype(float); q[:] = qt
    qd = np.zeros((n, 6)); qdd = np.zeros((n, 6))
    q[k0:k0 + len(s.q)] = s.q; qd[k0:k0 + len(s.q)] = s.qd; qdd[k0:k0 + len(s.q)] = s.qdd
    q[k0 + len(s.q):] = s.q[-1]
    q[:k0] = qt[:k0]
    return q, qd, qdd, k0, err

if __name__ == "__main__":
    import harness as H
    qt, meta, _ = H.load_ref("circle")
    q, qd, qdd, k0, err = circle_ref(qt)
    print("stream starts at tick", k0, "max |Q16(q) - log| rad", err, "n", len(q))
    print("before k0: max |qt - qt[k0]|", np.abs(qt[2:k0] - qt[k0]).max())
    print("qd max", np.abs(qd).max(0).round(4), "qdd max", np.abs(qdd).max(0).round(3))
