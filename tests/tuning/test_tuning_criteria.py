"""The engineer criterion, per-joint gains, the widened boxes and early termination: a
bounded evaluation never reads below the true value, and an ABC run with early
termination is the run without it, to the bit."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from beearm import optim
from beearm import tables as T
from beearm.tuning import problem as tuning


def _agent(kind: str, u: float, gains: str = "group", structure: str = "paper") -> np.ndarray:
    lo, hi = tuning.bounds(kind, gains, structure)
    return lo + u * (hi - lo)


def test_engineer_engines_agree_and_terms_add_up():
    x = _agent("pid", 0.55)
    v = tuning.objective("pid", x, "engineer")
    assert v == tuning.objective("pid", x, "engineer", engine="python")
    p = tuning.params("pid", x)
    ctrl = tuning.NativeCtrl.from_image(T.encode(T.from_params(p)))
    r = tuning.engineer_terms(ctrl, params=p)
    assert r["value"] == v and not r["pruned"]
    assert v == pytest.approx(sum(r[k] for k in tuning.ENG_TERMS), rel=1e-12)
    assert all(r[k] >= 0 for k in tuning.ENG_TERMS)
    # the tracking term is the circle's Cartesian RMS in units of the 0.1 mm target
    assert r["tracking"] == pytest.approx(r["circle_rms_mm"] / tuning.ENG_CIRCLE_RMS_MM)


def test_circle_jacobian_error_matches_fk_difference():
    """The tracking term's Cartesian error is J(q*)·e: within 2 % of the FK difference at
    3 mrad per joint (measured 1.4 %; second order in e, so less at smaller errors)."""
    case = next(c for c in tuning.training_set() if c.name == "circle")
    J = tuning._circle_jacobian(case)
    rng = np.random.default_rng(2)
    k = rng.integers(0, case.ticks, 50)
    e = rng.normal(0, 3e-3, (50, 6))
    lin = np.einsum("kij,kj->ki", J[k], e)
    fk = tuning.kinematics.fk(case.target[k])[:, :3, 3] - tuning.kinematics.fk(case.target[k] - e)[:, :3, 3]
    assert np.linalg.norm(lin - fk, axis=1).max() < 0.02 * np.linalg.norm(fk, axis=1).mean()


@pytest.mark.parametrize("criterion", tuning.CRITERIA)
@pytest.mark.parametrize("structure", tuning.STRUCTURES)
def test_a_bound_never_reads_below_the_value(criterion, structure):
    p = tuning.params("pid", _agent("pid", 0.4, structure=structure), structure=structure)
    full = tuning.score_params(p, criterion)
    assert tuning.score_params(p, criterion, bound=full) == full  # reaching the bound only at the end: full
    for frac in (0.05, 0.5, 0.95):
        v = tuning.score_params(p, criterion, bound=frac * full)
        assert frac * full <= v <= full


@pytest.mark.parametrize("method", ["mabc", "abc"])
@pytest.mark.parametrize("criterion,structure", [("mse", "paper"), ("engineer", "paper"), ("engineer", "feedforward")])
def test_early_termination_leaves_the_run_bit_identical(method, criterion, structure):
    """With the engineer's six cases (the perturbed-feedforward circles only do something
    under the feedforward structure) as with eq. 13."""
    lo, hi = tuning.bounds("pid", structure=structure)
    res = {}
    for prune in (True, False):
        with tuning.evaluator("pid", 1, criterion=criterion, structure=structure) as ev:
            res[prune] = optim.make(method, ev, lo, hi, budget=36, seed=4, sn=4, prune=prune).run()
    a, b = res[True], res[False]
    assert a.f == b.f and a.x.tobytes() == b.x.tobytes() and a.evaluations == b.evaluations
    assert np.asarray(a.history).tobytes() == np.asarray(b.history).tobytes()


def test_pool_passes_bounds_in_row_order():
    X = np.stack([_agent("pid", u) for u in (0.2, 0.5, 0.7, 0.9)])
    with tuning.Evaluator("pid", workers=1) as e1, tuning.Evaluator("pid", workers=2) as e2:
        full = e1(X)
        bound = np.array([math.inf, 0.5 * full[1], math.inf, 0.5 * full[3]])
        a, b = e1(X, bound=bound), e2(X, bound=bound)
    assert a.tobytes() == b.tobytes()
    assert a[0] == full[0] and a[2] == full[2]
    assert np.all(a >= np.minimum(bound, full)) and np.all(a <= full)


def test_per_joint_gains_decode_joint_by_joint():
    lo, hi = tuning.bounds("fopid", "joint")
    assert lo.size == tuning.bounds("fopid")[0].size + 12
    x = lo + np.linspace(0.1, 0.9, lo.size) * (hi - lo)
    p = tuning.params("fopid", x, "joint")
    names = [g.name for g in tuning.space("fopid", "joint")]
    for j, jd in enumerate(p["joint"]):
        assert jd["kp"] == round(10 ** x[names.index(f"log_kp_{j + 1}")], 6)
    assert len({jd["kp"] for jd in p["joint"]}) == 6
    for corner in (lo, hi):
        tuning.decode("fopid", corner, "joint")  # the firmware parser's checks
    with pytest.raises(ValueError):
        tuning.space("fopid", "pairs")


def test_committed_tables_sit_inside_the_boxes_and_their_bound_genes_do_not_bind():
    """The committed tables (engineer criterion, feedforward structure, per-joint gains,
    bands and derivative cut-offs) lie in the tuner's box; the genes that sit on one of its
    bounds are listed here and in docs/abc.md, so that a re-tune that changes this is seen,
    and none of them binds: moved to twice (half) the bound, outside the box, the table
    scores no better on the training criterion (within 0.1 %).  The box was widened on 2026-12-24 where
    the tables had sat and the bound did bind (ki 100, kp 40, scale_e 64, then kd 2 and
    scale_e 256, then with the chatter spec ki 1000 and i_band 3 mrad, then 1 mrad).  What
    is left on a bound in the production study's selection from its first 24 cells: the
    FOPID's scale_e = 1 (the scheduler's error input compressed: the tuner weakens the
    scheduling) and the derivative cut-off 250 Hz on PID J5 (little filtering where kd is
    small, 0.098)."""
    boxes = (("kp", 1.0, tuning.KP_MAX), ("ki", 0.05, tuning.KI_MAX), ("kd", tuning.KD_MIN, tuning.KD_MAX),
             ("i_band", *tuning.I_BAND_BOX), ("d_cutoff_hz", *tuning.D_CUTOFF_BOX))
    on_bound = {}
    params = {}
    for kind in tuning.KINDS:
        p = params[kind] = T.load_params(T.TUNED_FILES[kind])
        for j, g in enumerate(p["joint"]):
            for name, lo, hi in boxes:
                assert lo * (1 - 1e-6) <= g[name] <= hi * (1 + 1e-6), (kind, j, name, g[name])
                for edge, out in ((lo, 0.5), (hi, 2.0)):
                    if math.isclose(g[name], edge, rel_tol=1e-6):
                        on_bound[(kind, j, name)] = edge * out
        if kind != "pid":
            fz = p["defaults"]["fuzzy"]
            for name, lo, hi in (("scale_e", 1.0, tuning.SCALE_E_MAX), ("scale_de", 0.1, 4.0)):
                assert lo * (1 - 1e-6) <= fz[name] <= hi * (1 + 1e-6), (kind, name, fz[name])
                for edge, out in ((lo, 0.5), (hi, 2.0)):
                    if math.isclose(fz[name], edge, rel_tol=1e-6):
                        on_bound[(kind, None, name)] = edge * out
    assert set(on_bound) == {("fopid", None, "scale_e"), ("pid", 4, "d_cutoff_hz")}, sorted(on_bound)
    for (kind, j, name), value in on_bound.items():
        p = copy.deepcopy(params[kind])
        (p["defaults"]["fuzzy"] if j is None else p["joint"][j])[name] = value
        # "no better" within 0.1 % of the value: the criterion is not smooth at that scale
        # (PID J5's cut-off at 125 Hz, inside the box, scores 0.03 % lower; the seed-0 FOPID's
        # J5 at 500 Hz 0.02 % lower, 400 Hz 0.08 % higher), and seeds differ by far more
        base = tuning.score_params(params[kind], "engineer")
        assert tuning.score_params(p, "engineer") >= base * (1 - 1e-3), (kind, j, name)


def test_skipped_mujoco_stages_change_nothing():
    """The tuning plants skip contact detection and island discovery (tuning._plant): the
    episode's sums are those of the full pipeline, to the bit, for a random agent of each
    kind, on every case of the engineer's set (the changed plants of the robustness cases too)."""
    rng = np.random.default_rng(11)
    for kind in tuning.KINDS:
        ctrl = tuning.NativeCtrl(tuning.decode(kind, _agent(kind, rng.random())))
        for c in tuning.engineer_set():
            plant = tuning._plant(*c.plant)
            flags = plant.model.opt.disableflags
            assert flags != 0
            try:
                fast = tuning._episode_c(ctrl, c)
                plant.model.opt.disableflags = 0
                full = tuning._episode_c(ctrl, c)
            finally:
                plant.model.opt.disableflags = flags
            assert fast == full, (kind, c.name)


def test_fuzzy_set_check_memo_is_transparent():
    """beearm.control.fuzzy remembers sets it passed (18 checks per candidate): the same
    reciprocals as the check itself, and an invalid set still raises every time."""
    from beearm import fixedpoint as fx
    from beearm.control import fuzzy

    c, w = tuning.mf_sets(1.2, 0.8)
    cq, wq = [fx.to_q30(v) for v in c], [fx.to_q30(v) for v in w]
    fuzzy._VALID.clear()
    a = fuzzy._validate_sets(cq, wq, "t", "_e")
    assert fuzzy._validate_sets(cq, wq, "t", "_e") == a == fuzzy._check_sets(cq, wq, "t", "_e")
    bad = list(wq)
    bad[3] = bad[3] // 4  # AZ too narrow: no overlap with its neighbours
    for _ in range(2):
        with pytest.raises(fuzzy.FuzzyError):
            fuzzy._validate_sets(cq, bad, "t", "_e")


def test_fracop_design_memo_returns_independent_equal_copies():
    from beearm.control import fracop

    fracop._DESIGNS.clear()
    a = fracop.design(0.73, 0.001, fracop.INTEGRAL, n_sections=5)
    b = fracop.design(0.73, 0.001, fracop.INTEGRAL, n_sections=5)
    assert a == b and a is not b and a.b0 is not b.b0
    a.b0[0] += 1  # a caller's change does not reach the next one
    assert fracop.design(0.73, 0.001, fracop.INTEGRAL, n_sections=5) == b
    fracop._DESIGNS.clear()
    assert fracop.design(0.73, 0.001, fracop.INTEGRAL, n_sections=5) == b
    with pytest.raises(ValueError):
        fracop.design(5.0, 0.001, fracop.INTEGRAL)


def test_checkpoint_resumes_across_the_prune_setting(tmp_path):
    """Early termination leaves the trajectory alone, so a checkpoint written with it on
    resumes with it off (and one from before the option existed would too)."""
    def f(X):
        return np.sum(np.asarray(X) ** 2, axis=1)

    lo, hi = -np.ones(3), np.ones(3)
    full = optim.make("mabc", f, lo, hi, budget=200, seed=2, sn=5).run()
    ck = tmp_path / "c.npz"
    a = optim.make("mabc", f, lo, hi, budget=200, seed=2, sn=5, prune=True)
    a.run(callback=lambda p: p.step >= 3, checkpoint=str(ck), checkpoint_every=1)
    b = optim.make("mabc", f, lo, hi, budget=200, seed=2, sn=5, prune=False)
    b.load(str(ck))
    assert b.run().f == full.f


def test_engineer_cases_are_in_its_training_set_and_disjoint_from_the_test_set():
    """Issue #13's additions: loaded steps at a bent pose and robustness circles, in the
    engineer criterion's cases only (eq. 13 / ITAE keep the paper's three), and nothing in
    them is a validation or test case of beearm.rig.compare: other pose, step size and hold
    than the square waves, the training circle (not a validation/test circle), plant changes
    and feedforward perturbations other than the test's."""
    from beearm.rig import compare
    from beearm.rig import experiments as E

    eng = tuning.engineer_set()
    names = [c.name for c in eng]
    assert names == ["step", "circle", "disturbance", "lstep", "robust-a", "robust-b"]
    assert [c.name for c in tuning.training_set()] == ["step", "circle", "disturbance"]
    assert tuning.cases_of("mse") == tuning.cases_of("itae") == tuning.training_set()
    assert tuning.cases_of("engineer") == eng
    ls = eng[3]
    poses = [E.HOME_Q, compare.Q_VAL, compare.Q_TEST, tuning.CIRCLE_Q0, (0.0,) * 6]
    assert all(np.max(np.abs(np.asarray(ls.q0) - q)) > 0.1 for q in poses)
    # square waves of the validation (±0.1 rad, 0.5 s) and the test (±0.15 rad, 0.75 s): steps of A and 2A
    sizes = {round(abs(s), 6) for _, _, s in ls.steps}
    val_test = {0.1, 0.2, 0.15, 0.3}
    assert sizes and not sizes & val_test
    assert sorted(j for _, j, _ in ls.steps) == sorted(list(range(6)) * 2)  # every joint, up and back
    for k, j, s in ls.steps:
        assert ls.target[k, j] - ls.target[k - 1, j] == pytest.approx(s)
    robust = eng[4:]
    circle = eng[1]
    test_plants = {(s, 1.0) if w == "payload" else (1.0, s) for w, s in E.ROBUSTNESS} | {(0.5, 1.0), (1.5, 1.0)}
    for c in robust:
        assert c.path == "circle" and c.target is circle.target and c.q0 is circle.q0  # the training circle
        assert c.plant != (1.0, 1.0) and c.plant not in test_plants and not {0.5, 1.5} & set(c.plant)
        assert c.ff_seed not in range(4)  # tests/bench/bench_robustness.py's seeds
    # the perturbations themselves differ from every one of the bench's
    p = tuning.params("pid", _agent("pid", 0.5, structure="feedforward"), structure="feedforward")
    for c in robust:
        mine = tuning.perturb_feedforward(p, c.ff_seed)["feedforward"]
        assert mine != p["feedforward"]
        for seed in range(4):  # the bench (tests/bench/bench_robustness.py) perturbs with this function too
            assert mine != tuning.perturb_feedforward(p, seed)["feedforward"]
        assert tuning.perturb_feedforward(p, c.ff_seed) == tuning.perturb_feedforward(p, c.ff_seed)  # fixed
    # the documented recipe: every per-joint term × (1 ± 0.2), all gravity parameters × one (1 ± 0.2)
    for seed in (0, 1, 100, 102):
        q = tuning.perturb_feedforward(p, seed)["feedforward"]
        for key in ("ff_v", "ff_c", "ff_a", "ff_tau"):
            for a, b in zip(q[key], p["feedforward"][key]):
                assert b == 0 or min(abs(a / b - 0.8), abs(a / b - 1.2)) < 1e-12
        ratios = {round(a / b, 12) for ra, rb in zip(q["gravity"], p["feedforward"]["gravity"])
                  for a, b in zip(ra, rb) if b != 0}
        assert len(ratios) == 1 and ratios <= {0.8, 1.2}
    # the gravity sign of each seed is the one paired with its payload change (docstring)
    g0 = p["feedforward"]["gravity"][1][1]
    ga, gb = (tuning.perturb_feedforward(p, c.ff_seed)["feedforward"]["gravity"][1][1] / g0 for c in robust)
    assert ga == pytest.approx(0.8) and robust[0].plant[0] > 1 and gb == pytest.approx(1.2) and robust[1].plant[0] < 1


def test_engineer_terms_are_non_negative_and_the_new_cases_count():
    """Every term ≥ 0; a table that misses the loaded steps and the robustness circles pays
    for them (the PID tuned on the earlier three-case criterion, kept as beearm identify's
    excitation controller: both terms > 0)."""
    p = T.load_params(T.DATA / "identify_pid.toml")
    ctrl = tuning.NativeCtrl.from_image(T.encode(T.from_params(p)))
    r = tuning.engineer_terms(ctrl, params=p)
    assert all(r[k] >= 0 for k in tuning.ENG_TERMS)
    assert r["value"] == pytest.approx(sum(r[k] for k in tuning.ENG_TERMS), rel=1e-12)
    assert r["robust"] > 0 and set(r["robust_rms_mm"]) == {"robust-a", "robust-b"}
    assert min(r["robust_rms_mm"].values()) > tuning.ENG_ROBUST_RMS_MM
    assert r["lstep"]["final_err_rad"].max() > tuning.ENG_FINAL_RAD
    with pytest.raises(ValueError):
        tuning.engineer_terms(ctrl)  # the perturbed cases need the parameters
    # bounded: the same lower-bound rule over the six cases
    for frac in (0.02, 0.3, 0.9):
        rb = tuning.engineer_terms(ctrl, bound=frac * r["value"], params=p)
        assert frac * r["value"] <= rb["value"] <= r["value"] and rb["pruned"] == (rb["value"] < r["value"])


def test_increment_rms_reads_tick_rate_switching_and_not_a_smooth_duty():
    """±a switching at the tick rate reads 2a; a ramp reads its slope; per column."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        a, slope, n = rng.uniform(0.001, 0.5), rng.uniform(-1e-3, 1e-3), int(rng.integers(10, 500))
        sw = a * (-1.0) ** np.arange(n)
        ramp = slope * np.arange(n)
        got = tuning.response.increment_rms(np.column_stack([sw, ramp]))
        assert got[0] == pytest.approx(2 * a, rel=1e-12) and got[1] == pytest.approx(abs(slope), rel=1e-9)


def test_chatter_term_is_the_circles_duty_increment_hinged_at_its_target():
    """The chatter term recomputed from the duties the bank drove on the three circle cases
    (training, robust-a, robust-b), along the path after the hold: 10 · mean over the
    circles of mean_j max(0, ΔU_j / 0.01 − 1); and the derivative filter is what it
    sees — a lower cut-off on the same gains lowers every joint's ΔU."""
    p = T.load_params(T.DATA / "identify_pid.toml")
    ctrl = tuning.NativeCtrl.from_image(T.encode(T.from_params(p)))
    r = tuning.engineer_terms(ctrl, params=p)
    circles = [c for c in tuning.engineer_set() if c.name == "circle" or c.path == "circle"]
    assert [c.name for c in circles] == ["circle", "robust-a", "robust-b"]
    k0 = int(round(tuning.CIRCLE_HOLD / tuning.TS))
    want = 0.0
    for c in circles:
        cc = ctrl if c.ff_seed is None else tuning.NativeCtrl.from_image(
            T.encode(T.from_params(tuning.perturb_feedforward(p, c.ff_seed))))
        _, _, _, u = tuning._run_keep(cc, c, "c")
        du = np.sqrt(np.mean(np.diff(u[k0:], axis=0) ** 2, axis=0))
        np.testing.assert_array_equal(du, r["duty_increment_rms"][c.name])
        want += 10 * np.mean(np.maximum(0, du / 0.01 - 1)) / 3
    assert r["chatter"] == pytest.approx(want, rel=1e-12)
    slow = T.load_params(T.DATA / "identify_pid.toml")
    for jd in slow["joint"]:
        jd["d_cutoff_hz"] = 20.0
    rs = tuning.engineer_terms(tuning.NativeCtrl.from_image(T.encode(T.from_params(slow))), params=slow)
    assert np.all(rs["duty_increment_rms"]["circle"] < r["duty_increment_rms"]["circle"])
