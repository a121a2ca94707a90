"""Shoulder integral vs square wave: λ and Ki_s with the stiff shoulder (Kp 35, Kd 1.0),
wrist 16/0.3/Ki_w.  Square (gravity FF) + circle corners (full FF)."""
import json, harness as H, square_tune as SQ
from gated import circle
CORN = [("nominal", 1.0, 1, 1), ("FFx0.8", 0.8, 1, 1), ("FFx0.8 pay1.5", 0.8, 1.5, 1), ("FFx1.2 pay0.5", 1.2, 0.5, 1)]
res = []
for lam in (1.0, 0.652597):
    for kis in (5.0, 10.0, 20.0):
        g = {"s": {"kp": 35.0, "kd": 1.0, "ki": kis}, "w": {"kp": 16.0, "kd": 0.3, "ki": 0.3}}
        p = SQ.tp(lam=lam, dmeas=False, gains=g); s = SQ.sq(p)
        c = {n: circle(p, sc, pa, fr) for n, sc, pa, fr in CORN}
        res.append({"lam": lam, "gains": g, "square": s, "circle": c})
        print(f"lam {lam} Ki_s {kis}: OS {s['os']} ts {s['ts']} fe {s['fe']}\n   {c}", flush=True)
json.dump(res, open("results_compromise.json", "w"), indent=1)
