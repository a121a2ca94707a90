"""Residual analysis of the full FF (D on error): Coulomb smoothing width, FF from the
Q16.16 log derivatives vs the stream's double derivatives, per-term leave-one-out."""
import numpy as np, harness as H
from beearm import metrics
model = H.FFModel()
qt, meta, _ = H.load_ref("circle")
qr, qdr, qddr = H.ref_derivs(qt, True, 0.5)
def go(ff, dm="err", dref=None):
    ctrl = H.make_ctrl(H.table_params(d_on_measurement=(dm != "err")))
    log, _ = H.run(ctrl, qt, meta, ff=ff, dref=dref)
    m = H.measure(log, meta)
    return round(m["cart_rms_mm"], 4), round(m["cart_max_mm"], 4), (1e3*np.array(m["joint_rms_rad"])).round(3).tolist()
for eps in (0.002, 0.005, 0.01, 0.02, 0.05):
    T = model.terms(qr, qdr, qddr, coul_eps=eps)
    print("eps", eps, go(T["bemf"] + T["visc"] + T["grav"] + T["coul"] + T["inert"]))
T = model.terms(qr, qdr, qddr, coul_eps=0.01)
full = ["bemf", "visc", "grav", "coul", "inert"]
for drop in full:
    print("drop", drop, go(sum(T[n] for n in full if n != drop)))
# log-derivative variant
q = qt.copy(); f = np.nonzero(np.all(np.isfinite(q), 1))[0][0]; q[:f] = q[f]
qd = np.gradient(q, 1e-3, axis=0); qdd = np.gradient(qd, 1e-3, axis=0)
T2 = model.terms(q, qd, qdd, coul_eps=0.01)
print("FF from Q16 log gradients", go(sum(T2[n] for n in full)))
for n in full:
    mix = sum((T2[m] if m == n else T[m]) for m in full)
    print("  only", n, "from log gradients", go(mix))
