"""Wrist gains with λ = 1 and the shoulder at kp 8.48, ki 0.5..1 (square wave, gravity FF)."""
import json, sys
from square_tune import tp, sq
res = []
for kis in (0.5, 1.0):
    for kp in (6.0, 10.0, 16.0):
        for kd in (0.034, 0.08, 0.15):
            for ki in (0.87, 0.3):
                p = tp(lam=1.0, gains={"s": {"kp": 8.484932, "ki": kis}, "w": {"kp": kp, "ki": ki, "kd": kd}})
                r = sq(p); r["label"] = f"lam 1, shoulder ki {kis}; wrist kp {kp} kd {kd} ki {ki}"; res.append(r)
                print(f"{r['label']:55s} OS {r['os']} ts {r['ts']} fe {r['fe']}", flush=True)
json.dump(res, open("results_square2.json", "w"), indent=1)
