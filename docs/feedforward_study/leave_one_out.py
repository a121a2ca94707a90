"""Leave-one-out from the full law (D on error + kv·q̇ + gravity + Coulomb(ε = 0.005) + inertia)."""
import json, harness as H, square_tune as SQ
from gated import TC, qc, mc
FULL = ["bemf", "visc", "grav", "coul", "inert"]
out = {}
def go(p, names):
    log, _ = H.run(H.make_ctrl(p), qc, mc, ff=sum(TC[n] for n in names)); m = H.measure(log, mc)
    return round(m["cart_rms_mm"], 4), round(m["cart_max_mm"], 4)
out["full"] = go(SQ.tp(dmeas=False), FULL)
out["without D on error (D on measurement)"] = go(SQ.tp(dmeas=True), FULL)
for drop, names in (("without back-EMF+viscous", ["grav", "coul", "inert"]), ("without gravity", ["bemf", "visc", "coul", "inert"]),
                    ("without Coulomb", ["bemf", "visc", "grav", "inert"]), ("without inertia", ["bemf", "visc", "grav", "coul"])):
    out[drop] = go(SQ.tp(dmeas=False), names)
for k, v in out.items(): print(f"| {k} | {v[0]:.3f} / {v[1]:.3f} |")
json.dump(out, open("results_leave_one_out.json", "w"), indent=1)
