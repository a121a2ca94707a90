"""Higher-stiffness feedback (λ = 1, D on error) once FF is on: square wave (gravity FF)
and circle robustness corners (full FF, parameters 20 % off, payload/friction ±50 %)."""
import json, sys, harness as H, square_tune as SQ
from gated import circle
CORN = [("nominal", 1.0, 1, 1), ("FFx0.8", 0.8, 1, 1), ("FFx1.2", 1.2, 1, 1),
        ("FFx0.8 pay1.5 fr1.5", 0.8, 1.5, 1.5), ("FFx1.2 pay0.5 fr0.5", 1.2, 0.5, 0.5)]
res = []
grid = [(kp, kd, ki) for kp in (15.0, 25.0, 35.0) for kd in (0.4, 0.7, 1.0) for ki in (0.5, 2.0)]
W = {"kp": 16.0, "kd": 0.15, "ki": 0.3}
if len(sys.argv) > 1 and sys.argv[1] == "wrist":
    grid = [(kp, kd, ki) for kp in (16.0, 30.0) for kd in (0.15, 0.3) for ki in (0.3, 2.0, 5.0)]
for kp, kd, ki in grid:
    if len(sys.argv) > 1 and sys.argv[1] == "wrist":
        g = {"s": {"kp": 35.0, "kd": 1.0, "ki": 2.0}, "w": {"kp": kp, "kd": kd, "ki": ki}}
    else:
        g = {"s": {"kp": kp, "kd": kd, "ki": ki}, "w": W}
    p = SQ.tp(lam=1.0, dmeas=False, gains=g)
    s = SQ.sq(p)
    c = {n: circle(p, sc, pa, fr) for n, sc, pa, fr in CORN}
    r = {"gains": g, "square": s, "circle": c}; res.append(r)
    print(f"{json.dumps(g)}\n   OS {s['os']} ts {s['ts']} fe {s['fe']} eff {s['effort']}\n   {c}", flush=True)
json.dump(res, open(f"results_stiff_{sys.argv[1] if len(sys.argv) > 1 else 'shoulder'}.json", "w"), indent=1)
