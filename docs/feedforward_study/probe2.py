import numpy as np, harness as H
from beearm import metrics
model = H.FFModel()
qt, meta, _ = H.load_ref("circle")
for lead in (0.0, 0.5, 1.0):
    qr, qdr, qddr = H.ref_derivs(qt, True, lead)
    T = model.terms(qr, qdr, qddr)
    ff = T["bemf"] + T["visc"] + T["grav"] + T["coul"] + T["inert"]
    for dm in ("ref", "err"):
        ctrl = H.make_ctrl(H.table_params(d_on_measurement=(dm == "ref")))
        log, _ = H.run(ctrl, qt, meta, ff=ff, dref=qdr if dm == "ref" else None)
        t, p, e = metrics.cartesian_error(log, meta)
        n = np.linalg.norm(e, axis=1); k = np.argmax(n)
        print(lead, dm, "max at t", t[k], round(n[k],4), "rms", round(np.sqrt(np.mean(n**2)),4), "rms t>0.5", round(np.sqrt(np.mean(n[t > 0.5]**2)),4),
              "joint rms mrad", (1e3*np.sqrt(np.mean((log['q_target'][400:]-log['q'][400:])**2,0))).round(3))
