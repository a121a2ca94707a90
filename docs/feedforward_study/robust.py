"""Robustness of the recommended law (D on error + kv·q̇ + gravity + Coulomb + inertia):
plant payload/friction ×0.5/×1.5 (beearm.sim.plant knobs) × FF parameters nominal, all
×0.8, all ×1.2, and random per-(term, joint) factors U[0.8, 1.2] (seeds 0..N-1).
Writes results_robust.json."""
import argparse, json, numpy as np, harness as H
ap = argparse.ArgumentParser(); ap.add_argument("--eps", type=float, default=0.005)
ap.add_argument("--seeds", type=int, default=8); ap.add_argument("--out", default="results_robust.json")
ap.add_argument("--dmode", default="err")
ap.add_argument("--table", default="{}", help="JSON: {lam, s: {kp, ki, kd}, w: {...}} changes to the tuned table")
ap.add_argument("--quick", action="store_true", help="corners only: nominal, x0.8, x1.2 and 4 random seeds")
a = ap.parse_args()
import square_tune as SQ
TBL = json.loads(a.table)
def table():
    return SQ.tp(lam=TBL.get("lam"), dmeas=(a.dmode != "err"), gains={k: v for k, v in TBL.items() if k in ("s", "w")})
model = H.FFModel()
qt, meta, _ = H.load_ref("circle")
qr, qdr, qddr = H.ref_derivs(qt, True, 0.5)
T = model.terms(qr, qdr, qddr, coul_eps=a.eps)
TERMS = ["bemf", "visc", "grav", "coul", "inert"]
def ff(scale):  # scale: dict term -> (6,) factors
    return sum(T[n] * scale[n] for n in TERMS)
plants = [("nominal", 1, 1), ("payload x0.5", 0.5, 1), ("payload x1.5", 1.5, 1), ("friction x0.5", 1, 0.5),
          ("friction x1.5", 1, 1.5), ("payload x1.5 friction x1.5", 1.5, 1.5), ("payload x0.5 friction x0.5", 0.5, 0.5)]
scales = [("FF nominal", {n: np.ones(6) for n in TERMS}), ("FF all x0.8", {n: 0.8 * np.ones(6) for n in TERMS}),
          ("FF all x1.2", {n: 1.2 * np.ones(6) for n in TERMS})]
rng = np.random.default_rng(0)
for s in range(a.seeds):
    scales.append((f"FF random U[0.8,1.2] seed {s}", {n: rng.uniform(0.8, 1.2, 6) for n in TERMS}))
out = []
for pl, pay, fr in plants:
    for sl, sc in scales:
        ctrl = H.make_ctrl(table())
        log, _ = H.run(ctrl, qt, meta, ff=ff(sc), dref=qdr if a.dmode == "ref" else None, payload=pay, friction=fr)
        m = H.measure(log, meta)
        out.append({"plant": pl, "ff": sl, "rms": m["cart_rms_mm"], "max": m["cart_max_mm"], "effort": m["effort_rms"]})
        print(f"{pl:28s} {sl:32s} {m['cart_rms_mm']:.4f} {m['cart_max_mm']:.4f}", flush=True)
json.dump(out, open(a.out, "w"), indent=1)
