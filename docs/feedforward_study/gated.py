"""Integral gated by the fuzzy scheduler (table change only): the rule consequents' Ki
factor set per error level (AZ / S / M / L) so the integrator works only near the set-point
(no windup on steps), with a high base Ki so FF mismatch on the circle is still rejected.
Evaluates square (gravity FF) and circle (full FF) nominal and at the worst corners."""
import json, sys, numpy as np, harness as H, square_tune as SQ
from beearm import tables as T

LEVEL = {"AZ": "AZ", "NS": "S", "PS": "S", "NM": "M", "PM": "M", "NL": "L", "PL": "L"}
NAMES = ["NL", "NM", "NS", "AZ", "PS", "PM", "PL"]

def gated(p, kif, full=True):
    rules = p["defaults"]["fuzzy"]["rules"]
    have = {(r[0], r[1]) for r in rules}
    if full:  # the 4 missing corner cells would fall back to the base gains (full Ki)
        for e in NAMES:
            for de in NAMES:
                if (e, de) not in have:
                    rules.append([e, de, 1.37, 0.4, 1.0])
    for r in rules:
        r[3] = kif[LEVEL[r[0]]]
    return p

model = H.FFModel()
qc, mc, _ = H.load_ref("circle")
qr, qdr, qddr = H.ref_derivs(qc, True, 0.5)
TC = model.terms(qr, qdr, qddr, coul_eps=0.005)
FF = sum(TC[n] for n in ("bemf", "visc", "grav", "coul", "inert"))

def circle(p, scale=1.0, payload=1.0, friction=1.0):
    log, _ = H.run(H.make_ctrl(p), qc, mc, ff=FF * scale, payload=payload, friction=friction)
    m = H.measure(log, mc); return round(m["cart_rms_mm"], 4), round(m["cart_max_mm"], 4)

CORNERS = [("nominal", 1.0, 1, 1), ("FFx0.8 pay1.5 fr1.5", 0.8, 1.5, 1.5), ("FFx1.2 pay0.5 fr0.5", 1.2, 0.5, 0.5),
           ("FFx0.8 nominal plant", 0.8, 1, 1), ("FFx1.2 nominal plant", 1.2, 1, 1), ("FFx0.8 pay1.5", 0.8, 1.5, 1), ("FFx1.2 pay0.5", 1.2, 0.5, 1)]

def evaluate(label, p):
    s = SQ.sq(p)
    c = {n: circle(p, sc, pa, fr) for n, sc, pa, fr in CORNERS}
    print(f"{label}\n   square OS {s['os']} ts {s['ts']} fe {s['fe']} eff {s['effort']}\n   circle {c}", flush=True)
    return {"label": label, "square": s, "circle": c}

if __name__ == "__main__":
    V = []
    G1 = {"AZ": 1.2, "S": 0.5, "M": 0.0, "L": 0.0}
    G2 = {"AZ": 1.2, "S": 0.2, "M": 0.0, "L": 0.0}
    W = {"kp": 16.0, "kd": 0.15, "ki": 0.87}
    S15 = {"kp": 15.0, "kd": 0.4, "ki": 20.0}
    V.append(evaluate("committed table, D on error", SQ.tp(dmeas=False)))
    V.append(evaluate("committed gains, D on error, Ki gated G1", gated(SQ.tp(dmeas=False), G1)))
    V.append(evaluate("lam 0.65, S 15/20/0.4, W 16/0.87/0.15, D err, gated G1", gated(SQ.tp(dmeas=False, gains={"s": S15, "w": W}), G1)))
    V.append(evaluate("lam 1, S 15/20/0.4, W 16/0.87/0.15, D err, gated G1", gated(SQ.tp(lam=1.0, dmeas=False, gains={"s": S15, "w": W}), G1)))
    V.append(evaluate("lam 1, S 15/20/0.4, W 16/0.87/0.15, D err, gated G2", gated(SQ.tp(lam=1.0, dmeas=False, gains={"s": S15, "w": W}), G2)))
    V.append(evaluate("lam 0.65, S 15/20/0.4, W 16/0.87/0.15, D err, gated G2", gated(SQ.tp(dmeas=False, gains={"s": S15, "w": W}), G2)))
    json.dump(V, open("results_gated.json", "w"), indent=1)
