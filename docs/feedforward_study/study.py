"""One factor at a time and combined (issue #13 attribution).  Writes results_factors.json.
Usage: ../.venv/bin/python study.py [--lead 0.5]"""
import argparse, json, numpy as np, harness as H

ap = argparse.ArgumentParser(); ap.add_argument("--lead", type=float, default=0.5)
ap.add_argument("--out", default="results_factors.json"); ap.add_argument("--eps", type=float, default=0.005)
a = ap.parse_args()

model = H.FFModel()
REF = {}
for kind in ("circle", "square"):
    qt, meta, _ = H.load_ref(kind)
    qr, qdr, qddr = H.ref_derivs(qt, smooth=(kind == "circle"), lead=a.lead)
    REF[kind] = (qt, meta, qdr, model.terms(qr, qdr, qddr, coul_eps=a.eps))

def ff_of(terms, names, scale=None):
    out = 0.0
    for n in names:
        if n == "dref": continue
        out = out + terms[n] * (1.0 if scale is None else scale.get(n, 1.0))
    return None if isinstance(out, float) else out

def one(kind, dmode, names, payload=1.0, friction=1.0, scale=None, tp=None):
    qt, meta, qdr, terms = REF[kind]
    ctrl = H.make_ctrl(tp or H.table_params(d_on_measurement=(dmode != "err")))
    dref = qdr * (1.0 if scale is None else scale.get("dref", 1.0)) if dmode == "ref" else None
    log, _ = H.run(ctrl, qt, meta, ff=ff_of(terms, names, scale), dref=dref, payload=payload, friction=friction)
    m = H.measure(log, meta)
    keep = ["cart_rms_mm", "cart_max_mm"] if kind == "circle" else ["overshoot_pct", "settling_s", "final_err_rad"]
    r = {k: m[k] for k in keep}
    r["effort_rms"] = m["effort_rms"]; r["saturation_pct"] = m["saturation_pct"]
    if kind == "square": r["per_joint"] = m["per_joint"]
    if kind == "circle": r["joint_rms_rad"] = m["joint_rms_rad"]
    return r

VARIANTS = [  # (label, d-mode, FF terms)
    ("baseline (D on measurement)", "meas", []),
    ("(a1) D on error", "err", []),
    ("(a2) D on (qd_ref - qd): D on meas + Kd*qd_ref", "ref", []),
    ("(b) back-EMF + viscous", "meas", ["bemf", "visc"]),
    ("(b1) back-EMF only", "meas", ["bemf"]),
    ("(c) gravity", "meas", ["grav"]),
    ("(d) Coulomb", "meas", ["coul"]),
    ("(e) inertia M(q)qdd", "meas", ["inert"]),
    ("a2+b", "ref", ["bemf", "visc"]),
    ("a2+b+c", "ref", ["bemf", "visc", "grav"]),
    ("a1+b+c", "err", ["bemf", "visc", "grav"]),
    ("a2+b+c+d", "ref", ["bemf", "visc", "grav", "coul"]),
    ("a2+b+c+d+e", "ref", ["bemf", "visc", "grav", "coul", "inert"]),
    ("a2+b+c+d+e+Coriolis", "ref", ["bemf", "visc", "grav", "coul", "inert", "cor"]),
    ("b+c+d+e (D on meas, no a)", "meas", ["bemf", "visc", "grav", "coul", "inert"]),
    ("a1+b+c+d+e", "err", ["bemf", "visc", "grav", "coul", "inert"]),
    ("a1+b+c+d", "err", ["bemf", "visc", "grav", "coul"]),
    ("a1+b1+c+d+e (viscous dropped)", "err", ["bemf", "grav", "coul", "inert"]),
    ("a1+b+c+d+e_diag (constant diagonal inertia)", "err", ["bemf", "visc", "grav", "coul", "inert_diag"]),
    ("a1+b+c+d+e+Coriolis", "err", ["bemf", "visc", "grav", "coul", "inert", "cor"]),
]
if __name__ == "__main__":
    res = []
    for label, dm, names in VARIANTS:
        r = {"label": label, "dmode": dm, "terms": names, "lead": a.lead,
             "circle": one("circle", dm, names), "square": one("square", dm, names)}
        c, s = r["circle"], r["square"]
        print(f"{label:50s} circle {c['cart_rms_mm']:.4f}/{c['cart_max_mm']:.4f} mm eff {c['effort_rms']:.3f} | "
              f"sq OS {s['overshoot_pct']:.1f}% ts {s['settling_s']:.3f} fe {1e3*s['final_err_rad']:.2f} mrad", flush=True)
        res.append(r)
    json.dump(res, open(a.out, "w"), indent=1, default=float)
