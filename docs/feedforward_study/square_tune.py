"""Square wave (Fig. 10, raw target_joint steps) with gravity FF at q_ref: does the
committed table settle, and which table changes (λ, gains, D mode) meet the targets?
Prints per-joint overshoot %, settling s, final error mrad.  Writes results_square.json."""
import itertools, json, sys, numpy as np, harness as H
model = H.FFModel()
qt, meta, _ = H.load_ref("square")
qr, qdr, qddr = H.ref_derivs(qt, False)
G = model.terms(qr, qdr, qddr)["grav"]

def tp(lam=None, mu=None, dmeas=True, gains=None):
    p = H.table_params(d_on_measurement=dmeas)
    if lam is not None: p["defaults"]["lambda"] = lam
    if mu is not None: p["defaults"]["mu"] = mu
    if gains:
        for j in p["joint"]:
            grp = "s" if int(j["name"][1]) <= 3 else "w"
            for k, v in gains.get(grp, {}).items(): j[k] = v
    return p

def sq(p, ff=True, circle=False):
    log, _ = H.run(H.make_ctrl(p), qt, meta, ff=G if ff else None)
    m = H.measure(log, meta)
    pj = m["per_joint"]
    return {"os": [round(pj[str(j)]["overshoot_pct"], 2) for j in range(6)],
            "ts": [round(pj[str(j)]["settling_s"], 3) for j in range(6)],
            "fe": [round(1e3 * pj[str(j)]["final_err_rad"], 2) for j in range(6)],
            "effort": round(m["effort_rms"], 3), "sat": round(m["saturation_pct"], 2)}

if __name__ == "__main__":
    res = []
    def show(label, p, ff=True):
        r = sq(p, ff); r["label"] = label; res.append(r)
        print(f"{label:60s} OS {r['os']} ts {r['ts']} fe {r['fe']} eff {r['effort']}", flush=True)
    show("committed, no FF", tp(), ff=False)
    show("committed + grav FF", tp())
    show("committed + grav FF, D on error", tp(dmeas=False))
    for lam in (0.652597, 1.0):
        for ki in (20.0, 5.0, 2.0, 0.5):
            for kp in (8.484932, 15.0):
                show(f"shoulder lam {lam} kp {kp} ki {ki}", tp(lam=lam, gains={"s": {"kp": kp, "ki": ki}}))
    json.dump(res, open(sys.argv[1] if len(sys.argv) > 1 else "results_square.json", "w"), indent=1)
