"""Per-term sensitivity: one FF term ×0.8 / ×1.2 at a time (nominal plant), committed table
(D on error) and retuned table R1.  Writes results_sens.json."""
import json, numpy as np, harness as H, square_tune as SQ
from gated import TC, qc, mc
TERMS = ["bemf", "visc", "grav", "coul", "inert"]
R1 = {"s": {"kp": 35.0, "kd": 1.0, "ki": 2.0}, "w": {"kp": 30.0, "kd": 0.3, "ki": 2.0}}
tables = {"committed (D on error)": SQ.tp(dmeas=False), "R1 (lam 1, S 35/2/1.0, W 30/2/0.3, D on error)": SQ.tp(lam=1.0, dmeas=False, gains=R1)}
out = []
for tl, p in tables.items():
    for n in TERMS:
        for s in (0.8, 1.2):
            ff = sum(TC[m] * (s if m == n else 1.0) for m in TERMS)
            log, _ = H.run(H.make_ctrl(p), qc, mc, ff=ff)
            m = H.measure(log, mc)
            out.append({"table": tl, "term": n, "scale": s, "rms": m["cart_rms_mm"], "max": m["cart_max_mm"],
                        "joint_rms_mrad": (1e3 * np.array(m["joint_rms_rad"])).round(3).tolist()})
            print(tl, n, s, round(m["cart_rms_mm"], 4), round(m["cart_max_mm"], 4), out[-1]["joint_rms_mrad"], flush=True)
json.dump(out, open("results_sens.json", "w"), indent=1)
