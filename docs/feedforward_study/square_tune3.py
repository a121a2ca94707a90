"""Shoulder gains with λ = 1 and the wrist at kp 16, kd 0.15, ki 0.3 (square wave, gravity FF)."""
import json
from square_tune import tp, sq
W = {"kp": 16.0, "kd": 0.15, "ki": 0.3}
res = []
for kp in (8.484932, 12.0, 15.0):
    for kd in (0.240925, 0.4, 0.6):
        for ki in (0.5, 1.0, 2.0):
            r = sq(tp(lam=1.0, gains={"s": {"kp": kp, "ki": ki, "kd": kd}, "w": W}))
            r["label"] = f"lam 1, wrist 16/0.3/0.15; shoulder kp {kp} kd {kd} ki {ki}"; res.append(r)
            print(f"{r['label']:60s} OS {r['os'][:3]} ts {r['ts'][:3]} fe {r['fe'][:3]} eff {r['effort']}", flush=True)
json.dump(res, open("results_square3.json", "w"), indent=1)
