"""The recommended table R2 written as a parameter file (R2_fopid.toml, loads through
beearm.tables and the firmware parser) and its square/circle numbers with and without FF."""
import json, numpy as np, harness as H, square_tune as SQ
from beearm import tables as T
from beearm.tuning import to_toml
from gated import circle
R2 = {"s": {"kp": 35.0, "kd": 1.0, "ki": 2.0}, "w": {"kp": 16.0, "kd": 0.3, "ki": 0.3}}
p = SQ.tp(lam=1.0, dmeas=False, gains=R2)
open("R2_fopid.toml", "w").write(to_toml(p, "ff_study R2: committed tuned FOPID with lambda = 1, D on error,\nshoulder kp 35 ki 2 kd 1.0, wrist kp 16 ki 0.3 kd 0.3 (issue #13 study; to be used WITH feedforward)"))
H.make_ctrl(T.load_params("R2_fopid.toml"))  # parses in the firmware
out = {}
for label, ff in (("R2, no FF", False), ("R2 + gravity FF", True)):
    s = SQ.sq(p, ff=ff); out[label + " square"] = s
    print(label, "square OS", s["os"], "ts", s["ts"], "fe", s["fe"], "eff", s["effort"], "sat", s["sat"])
qc, mc, _ = H.load_ref("circle")
log, _ = H.run(H.make_ctrl(p), qc, mc); m = H.measure(log, mc)
print("R2, no FF circle", round(m["cart_rms_mm"], 4), round(m["cart_max_mm"], 4), "eff", round(m["effort_rms"], 3))
print("R2 + full FF circle", circle(p))
out["R2 no FF circle"] = (m["cart_rms_mm"], m["cart_max_mm"], m["effort_rms"])
json.dump(out, open("results_final.json", "w"), indent=1, default=float)
