"""Linear-in-parameters gravity model of the beearm D-H geometry: g(q) = Y_g(q)·θ_g.

Potential energy with body i = D-H frame i−1 turned by θ_i (how sim/model.py places the
MuJoCo bodies; COM c_i and mass m_i in that frame):
    P/g0 = Σ_i m_i·o_{i−1,z}(q) + Σ_i r_i(q)·(m_i c_i),   r_i = z-row of R_{0,i−1}·Rz(θ_i)
The o_z terms are d3·(z2)_z and d5·(z4)_z, which are columns of r_3 and r_5, so they merge
into first moments.  We derive the base parameters (identifiable combinations), print the
regressor symbolically, compute θ_g from the MuJoCo model and check g(q) against
qfrc_bias at random q.  Usage: ../.venv/bin/python gravity_regressor.py"""
import numpy as np, sympy as sp
from beearm.dh import DH_TABLE

q = sp.symbols("q1:7")
def Rz(t): return sp.Matrix([[sp.cos(t), -sp.sin(t), 0], [sp.sin(t), sp.cos(t), 0], [0, 0, 1]])
def Rx(a):
    c, s = int(round(np.cos(a))), int(round(np.sin(a)))  # ±90°, 0 exactly
    return sp.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])
R = sp.eye(3); o = sp.zeros(3, 1)
rows, oz = [], []
for i, row in enumerate(DH_TABLE):
    th = q[i] + sp.nsimplify(row.offset / np.pi) * sp.pi
    B = R * Rz(th)
    rows.append(sp.simplify(B[2, :]))      # z-row of body i+1's rotation
    oz.append(o[2])
    # D-H: next frame = B · Tz(d) · Tx(a) · Rx(α)
    o = o + B * sp.Matrix([row.a, 0, 0]) / 1000 + R * sp.Matrix([0, 0, row.d]) / 1000
    R = B * Rx(row.alpha)
# P/g0 = Σ_i [m_i·oz_i + rows_i · (mc_i)]
m = sp.symbols("m1:7"); mc = [sp.symbols(f"mc{i+1}x mc{i+1}y mc{i+1}z") for i in range(6)]
P = sum(m[i] * oz[i] + sum(rows[i][k] * mc[i][k] for k in range(3)) for i in range(6))
P = sp.expand(sp.expand_trig(P))
theta = list(m) + [x for t in mc for x in t]
# functions of q multiplying each parameter
lin = sp.Poly(P, *theta)
funcs = {}
for mon, coef in zip(lin.monoms(), lin.coeffs()):
    par = [theta[k] for k, e in enumerate(mon) if e][0]
    funcs.setdefault(par, 0); funcs[par] += coef
# P = Σ_par par·f_par(q); expand every f_par into products of sin/cos of single q_i: the
# distinct non-constant products φ_k are the regressor functions, θ_k = Σ coef·par.
cs = {sp.cos(x): sp.Symbol(f"c{i+1}") for i, x in enumerate(q)}
cs.update({sp.sin(x): sp.Symbol(f"s{i+1}") for i, x in enumerate(q)})
csyms = list(cs.values())
basis = {}
for par, f in funcs.items():
    fp = sp.Poly(sp.expand(sp.expand_trig(f)).subs(cs), *csyms)
    for mon, c in zip(fp.monoms(), fp.coeffs()):
        if not any(mon): continue
        key = sp.Mul(*[v ** e for v, e in zip(csyms, mon)])
        basis.setdefault(key, 0); basis[key] += c * par
basis_items = sorted(basis.items(), key=lambda kv: (len(str(kv[0])), str(kv[0])))
print("distinct q-functions (products of c_i = cos q_i, s_i = sin q_i):", len(basis_items))
for k, (f, c) in enumerate(basis_items):
    print(f"  phi_{k+1} = {f}    theta_{k+1} = g0·({sp.nsimplify(c)})")
inv = {v: k for k, v in cs.items()}
basis_items = [(f.subs(inv), c) for f, c in basis_items]
# gravity regressor: tau_g = dP/dq * g0 (the torque the motors must supply = +dV/dq)
Y = sp.Matrix([[sp.diff(f, qi) for f, _ in basis_items] for qi in q])
print("\nY_g(q) = d phi / dq, nonzero entries (row = joint):")
for r in range(6):
    ent = [f"[{r+1},{k+1}] {sp.simplify(Y[r, k])}" for k in range(Y.shape[1]) if Y[r, k] != 0]
    print(f"  joint {r+1}: " + ("; ".join(ent) if ent else "0"))

# numeric theta from the MuJoCo model; check against qfrc_bias
import mujoco
from beearm.sim.plant import Plant
pl = Plant(); M, D = pl.model, pl.data
bid = [mujoco.mj_name2id(M, mujoco.mjtObj.mjOBJ_BODY, f"link{i+1}") for i in range(6)]
subs = {}
for i, b in enumerate(bid):
    subs[m[i]] = M.body_mass[b]
    for k in range(3): subs[mc[i][k]] = M.body_mass[b] * M.body_ipos[b][k]
# body frames in MuJoCo include the offset quat? body_ipos is in the body frame, which (docs) is frame i−1 turned by θ_i
g0 = float(-M.opt.gravity[2])
th_num = np.array([float(c.subs(subs)) * g0 for _, c in basis_items])
Yf = sp.lambdify(q, Y, "numpy")
err = 0
qs = np.random.default_rng(1).uniform(-2, 2, (20, 6))
for qq in qs:
    D.qpos[:] = qq; D.qvel[:] = 0; mujoco.mj_forward(M, D)
    err = max(err, np.abs(np.array(Yf(*qq), float) @ th_num - D.qfrc_bias).max())
print("\ntheta_g (N·m, = g0 × first moments):", np.round(th_num, 5).tolist())
print("max |Y_g(q)·theta_g − MuJoCo qfrc_bias| over 20 random q (N·m):", err)
np.save("theta_g.npy", th_num)
# the 10 base parameters (distinct θ expressions up to sign) and their values
base = {}
for f, c in zip([b[0] for b in basis_items], [b[1] for b in basis_items]):
    c = sp.nsimplify(c)
    key = c if sp.Poly(c, *theta).coeffs()[0] > 0 else -c
    base.setdefault(key, []).append((f, 1 if key == c else -1))
print("\nbase parameters:", len(base))
for k, (c, fl) in enumerate(base.items()):
    val = float(c.subs(subs)) * g0
    psi = " + ".join(("" if s > 0 else "-") + str(f).replace("cos(q", "c").replace("sin(q", "s").replace(")", "") for f, s in fl)
    print(f"  pi_{k+1} = g0·({c}) = {val:.5f} N·m   psi_{k+1} = {psi}")
# which matter at the demo pose / along the circle: |Y_k π_k| max over random poses
Ynum = np.array([np.array(Yf(*qq), float) for qq in qs])       # (20, 6, 24)
print("max |contribution| per base parameter over random poses (N·m):")
for k, (c, fl) in enumerate(base.items()):
    idx = [i for i, (f, _) in enumerate(basis_items) if any(f == g for g, _ in fl)]
    contrib = np.abs((Ynum[:, :, idx] * th_num[idx]).sum(2)).max()
    print(f"  pi_{k+1}: {contrib:.4f}")
