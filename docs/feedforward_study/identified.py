"""R2 table with the gravity FF from IDENTIFIED parameters (model at the plant's payload,
then ×U[0.95, 1.05] per joint) and every other FF term ±20 % (U[0.8, 1.2] per term and
joint, seeds 0..4).  Writes results_identified.json."""
import json, numpy as np, harness as H, square_tune as SQ
from beearm.sim.params import load
from beearm.sim.plant import Plant
R2 = {"s": {"kp": 35.0, "kd": 1.0, "ki": 2.0}, "w": {"kp": 16.0, "kd": 0.3, "ki": 0.3}}
p = SQ.tp(lam=1.0, dmeas=False, gains=R2)
qc, mc, _ = H.load_ref("circle")
qr, qdr, qddr = H.ref_derivs(qc, True, 0.5)
nom = H.FFModel(); TN = nom.terms(qr, qdr, qddr, coul_eps=0.005)
out = []
for pay, fr in ((1, 1), (0.5, 1), (1.5, 1), (1, 0.5), (1, 1.5), (1.5, 1.5), (0.5, 0.5)):
    mdl = H.FFModel(); mdl.plant = Plant(payload_scale=pay); mdl.m, mdl.d = mdl.plant.model, mdl.plant.data
    g_id = mdl.terms(qr, qdr, qddr)["grav"]
    rms = []
    for s in range(5):
        rng = np.random.default_rng(100 + s)
        ff = g_id * rng.uniform(0.95, 1.05, 6) + sum(TN[n] * rng.uniform(0.8, 1.2, 6) for n in ("bemf", "visc", "coul", "inert"))
        log, _ = H.run(H.make_ctrl(p), qc, mc, ff=ff, payload=pay, friction=fr)
        m = H.measure(log, mc); rms.append((m["cart_rms_mm"], m["cart_max_mm"]))
    a = np.array(rms)
    out.append({"payload": pay, "friction": fr, "rms": a[:, 0].tolist(), "max": a[:, 1].tolist()})
    print(f"payload {pay} friction {fr}: RMS {a[:,0].mean():.3f} ± {a[:,0].std():.3f} (worst {a[:,0].max():.3f}), worst max {a[:,1].max():.3f}", flush=True)
json.dump(out, open("results_identified.json", "w"), indent=1)
