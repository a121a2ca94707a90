"""beearm compare: the statistics on planted effects, the case sets, and one tiny study
end to end through the real tuner and SIL runs."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beearm.arm import kinematics
from beearm.arm import trajectory as tr
from beearm.rig import compare as C
from beearm.rig import experiments as E
from beearm.sim import armconfig


def _runs(scores: dict[str, np.ndarray], methods=("mabc", "ga")) -> list[C.Run]:
    """Fake runs whose test score is given (per kind: array (methods, seeds))."""
    out = []
    for kind, arr in scores.items():
        for mi, m in enumerate(methods):
            for s, v in enumerate(arr[mi]):
                r = C.Run(kind, m, s, 10, "mse", float(v), {}, 0.0)
                r.test = {"c": {"cart_rms_mm": float(v) * C.CIRCLE_RMS_MM}}
                r.validation = {"c": {"cart_rms_mm": float(v) * 1.1 * C.CIRCLE_RMS_MM}}
                out.append(r)
    return out


def test_an_unfinished_study_says_how_far_it_is(tmp_path):
    """A production study spans sessions: its report opens with the cells done of those
    planned and the seeds whose blocks are complete; a finished study's report does not."""
    rng = np.random.default_rng(3)
    runs = _runs({"pid": rng.lognormal(0, 0.3, (2, 3)), "fopid": rng.lognormal(0, 0.3, (2, 3))})
    part = [r for r in runs if not (r.kind == "fopid" and r.method == "ga" and r.seed == 1)]
    plan = (("pid", "fopid"), ("mabc", "ga"), range(4))
    note = C.progress(part, plan)
    assert "11 of 16 cells done" in note and "cell of the seed done): 2 (seeds 0, 2)." in note
    md = C.report(part, C.analyse(part), tmp_path, "beearm compare (test)", plan=plan).read_text()
    assert note in md
    # and the summary `beearm demo` prints of a stored study repeats it
    assert note.replace("**", "") in C.committed_summary(tmp_path / "compare.json")
    C.report(runs, C.analyse(runs), tmp_path / "done", "beearm compare (test)", plan=plan[:2] + (range(3),))
    assert "in progress" not in C.committed_summary(tmp_path / "done" / "compare.json")
    assert C.progress(runs, (("pid", "fopid"), ("mabc", "ga"), range(3))) is None
    assert C.progress(runs, None) is None
    assert C.verdict([]) == ["No verdict: no two controller kinds have a paired (optimiser, seed) block yet."]


def test_the_setup_fingerprint_moves_with_the_criterion_definition(monkeypatch):
    """A cell is resumed only in its own setup: the fingerprint changes with the plant,
    the feedforward file and — read through a reference score — the criterion's definition,
    not only with its name."""
    from beearm.sim import model
    from beearm.tuning import problem as tuning

    base = C.setup_fingerprint("feedforward", "engineer")
    monkeypatch.setattr(tuning, "ENG_SPEC_WEIGHT", tuning.ENG_SPEC_WEIGHT * 2)
    assert C.setup_fingerprint("feedforward", "engineer") != base
    monkeypatch.undo()
    assert C.setup_fingerprint("feedforward", "engineer") == base
    monkeypatch.setattr(model, "FRICTION_SOLREF", (0.02, 1.0))
    assert C.setup_fingerprint("feedforward", "engineer") != base
    monkeypatch.undo()
    # a target the reference table meets (its hinge reads 0 either way) still moves it
    monkeypatch.setattr(tuning, "ENG_DU_RMS", tuning.ENG_DU_RMS * 2)
    assert C.setup_fingerprint("feedforward", "engineer") != base


def test_a_stored_study_on_another_plant_says_so(tmp_path):
    """`beearm demo` prints the committed study's verdict; when its cells ran on another
    plant or feedforward file (or predate the fingerprint) the summary says so."""
    import json

    rng = np.random.default_rng(4)
    runs = _runs({"pid": rng.lognormal(0, 0.3, (2, 3)), "fopid": rng.lognormal(0, 0.3, (2, 3))})
    for r in runs:
        r.setup = C.setup_fingerprint("paper", "mse")
    path = tmp_path / "compare.json"
    res = C.analyse(runs)
    path.write_text(json.dumps(C._jsonable(res)))
    assert C.stale_setup(res) is None and "note:" not in C.committed_summary(path)
    for r in runs[:2]:
        r.setup = "0" * 16
    res = C.analyse(runs)
    path.write_text(json.dumps(C._jsonable(res)))
    assert "another plant" in C.committed_summary(path)
    res.pop("setup")  # a study stored before the fingerprint
    path.write_text(json.dumps(C._jsonable(res)))
    assert "predate the plant fingerprint" in C.committed_summary(path)


def test_a_planted_difference_is_found_and_named():
    rng = np.random.default_rng(1)
    base = rng.lognormal(0, 0.3, size=(2, 10))
    res = C.analyse(_runs({"pid": base * 3.0, "fopid": base}))
    (c,) = res["controllers"]
    assert c["p_holm"] < 0.001 and c["r_rb"] < -0.9  # b (fopid) better
    assert res["verdict"][0].startswith("fopid is better than pid")
    assert res["selected"]["fopid"]["test_score"] == pytest.approx(float(base.min()))


def test_no_difference_is_reported_as_such():
    rng = np.random.default_rng(2)
    res = C.analyse(_runs({"pid": rng.lognormal(0, 0.3, (2, 10)), "fopid": rng.lognormal(0, 0.3, (2, 10))}))
    (c,) = res["controllers"]
    assert c["p_holm"] >= C.ALPHA
    assert "no significant difference" in res["verdict"][0]


def test_holm_adjusts_a_family_of_three():
    rng = np.random.default_rng(3)
    b = rng.lognormal(0, 0.3, (2, 10))
    res = C.analyse(_runs({"pid": b * 2, "fuzzy_pid": b * 1.5, "fopid": b}))
    ps = [c["p"] for c in res["controllers"]]
    adj = [c["p_holm"] for c in res["controllers"]]
    assert len(ps) == 3 and all(a >= p for a, p in zip(adj, ps))
    assert max(adj) <= 1.0


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(0.01, 100.0), min_size=3, max_size=25))
def test_median_ci_brackets_the_median(x):
    med, lo, hi = C.median_ci(x)
    assert med == pytest.approx(float(np.median(x)))
    assert lo <= med + 1e-12 and med <= hi + 1e-12


def test_a_faulted_run_ranks_last_without_breaking_the_statistics():
    rng = np.random.default_rng(4)
    a = rng.lognormal(0, 0.3, (2, 10))
    b = a * 2
    b[0, 3] = math.inf
    runs = _runs({"pid": b, "fopid": a})
    for r in runs:
        if r.test["c"]["cart_rms_mm"] == math.inf:
            r.test["c"] = {"fault": True, "cart_rms_mm": 1.0}
    res = C.analyse(runs)
    assert res["controllers"][0]["r_rb"] < 0 and res["controllers"][0]["p_holm"] < 0.01
    assert math.isfinite(res["cells"]["pid"]["all"]["median"])
    assert C.case_score({"fault": True, "cart_rms_mm": 0.01}) == math.inf


def test_case_scores_are_the_targets_ratios():
    assert C.case_score({"cart_rms_mm": 0.2}) == pytest.approx(2.0)
    assert C.case_score({"cart_rms_mm": 0.3}, robust=True) == pytest.approx(1.0)  # robustness: 0.3 mm
    robust = [c for c in C.test_set() if c.robust]
    assert {c.name for c in robust} >= {"demo-circle-payload1.5", "demo-circle-friction0.5"}
    assert all(c.ff_seed is None or c.robust for c in (*C.validation_set(), *C.test_set()))
    stored = {robust[0].name: {"cart_rms_mm": 0.3}, "demo-circle": {"cart_rms_mm": 0.1}}  # no flag stored
    assert C.set_score(stored) == pytest.approx(1.0)
    assert C.case_score({"overshoot_pct": 2.0, "settling_s": 0.3, "final_err_rad": 0.5e-3}) == pytest.approx(1.0)
    never = C.case_score({"overshoot_pct": 2.0, "settling_s": math.inf, "final_err_rad": 0.5e-3})
    late = C.case_score({"overshoot_pct": 2.0, "settling_s": 0.7, "final_err_rad": 0.5e-3})
    assert math.isfinite(never) and never > late > 1.0  # not settling is penalised, finitely
    # duty chatter: free up to its 0.01 target on the worst joint, then its relative excess
    calm = [0.004, 0.01, 0.002, 0.0, 0.003, 0.001]
    assert C.case_score({"cart_rms_mm": 0.2, "duty_increment_rms": calm}) == pytest.approx(2.0)
    assert C.case_score({"cart_rms_mm": 0.2, "duty_increment_rms": calm[:1] + [0.03] + calm[2:]}) == pytest.approx(4.0)
    assert C.case_score({"cart_rms_mm": 0.3, "duty_increment_rms": [0.015] * 6}, robust=True) == pytest.approx(1.5)


def test_the_sets_share_no_case_and_every_circle_is_reachable():
    val, test = C.validation_set(), C.test_set()
    assert not {c.name for c in val} & {c.name for c in test}
    specs = [c.make("fopid", None) for c in (*val, *test)]
    cfg = armconfig.derive()
    vmax, amax = np.array(cfg["vmax"]), np.array(cfg["amax"])
    for s in specs:
        if s.meta["experiment"] != "circle":
            continue
        circ = s.meta["circle"]
        T = kinematics.fk(np.asarray(s.q0))
        speed = 2 * math.pi * circ["radius_mm"] / circ["period_s"]
        ramp = min(circ["period_s"] / 4, 0.5)  # as the firmware's cmd_traj_circle
        path = tr.Circle(circ["centre_mm"], circ["radius_mm"], T[:3, :3], axes=(np.eye(3)[0], np.eye(3)[1]),
                         period=circ["period_s"], accel=speed / ramp)
        tr.path_to_joints(path, np.asarray(s.q0), vmax, amax)  # raises if unreachable or too fast
    # the training circle is none of them
    from beearm.tuning import problem

    assert all(s.q0 != problem.CIRCLE_Q0 for s in specs)


def test_feedforward_cases_run_the_table_with_its_feedforward_off_and_seeds_no_other_set_uses(monkeypatch):
    from beearm import tables
    from beearm.tuning import problem

    val, test = C.validation_set(), C.test_set()
    seeds = [c.ff_seed for c in (*val, *test) if c.ff_seed is not None]
    assert len([c for c in val if c.ff_seed is not None]) >= 1 and len([c for c in test if c.ff_seed is not None]) >= 1
    assert len(set(seeds)) == len(seeds)
    train = {c.ff_seed for c in problem.engineer_set() if getattr(c, "ff_seed", None) is not None}
    assert train and not train & set(seeds) and not set(range(4)) & set(seeds)  # bench: seeds 0-3
    p = tables.load_params(tables.TUNED_FILES["pid"])
    base = tables.encode(tables.from_params(p))
    seen = []

    class _R:
        log, meta = None, {"table_ok": True}

    monkeypatch.setattr(C.hil, "run", lambda spec, workdir: (seen.append(spec.table_image), _R())[1])
    monkeypatch.setattr(C.metrics, "metrics", lambda log, meta: {"cart_rms_mm": 0.1})
    cases = [c for c in test if c.ff_seed is not None][:1] + [test[0]]
    C.measure("pid", base, cases, Path("unused"), p)
    assert seen[0] != base and seen[1] == base
    assert seen[0] == tables.encode(tables.from_params(problem.perturb_feedforward(p, cases[0].ff_seed)))
    with pytest.raises(ValueError, match="needs the parameters"):
        C.measure("pid", base, cases, Path("unused"))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.0, 1e6), min_size=1, max_size=600), st.integers(2, 50))
def test_thinned_history_keeps_real_rows_first_and_last(fs, points):
    best = np.minimum.accumulate(np.array(fs))
    h = np.stack([np.arange(1, len(fs) + 1) * 5.0, best], axis=1)
    t = np.array(C.thin_history(h, points))
    assert len(t) <= max(points, 1) and t[0].tolist() == h[0].tolist() and t[-1].tolist() == h[-1].tolist()
    assert all(row.tolist() in h.tolist() for row in t)  # rows kept, never averaged
    grid = np.arange(0, len(fs) * 5 + 7)
    b = C.best_so_far(t, grid)
    assert np.isinf(b[grid < 5]).all()
    assert (np.diff(b[grid >= 5]) <= 0).all()  # a best-so-far never rises


def test_a_planted_optimiser_difference_in_training_value_is_found():
    rng = np.random.default_rng(5)
    base = rng.lognormal(0, 0.2, size=10)
    runs = []
    for mi, m in enumerate(("mabc", "abc", "ga")):
        for s, v in enumerate(base * (1.0, 1.02, 4.0)[mi]):
            r = C.Run("pid", m, s, 10, "engineer", float(v), {}, 0.0, history=[[1.0, 10 * v], [10.0, float(v)]])
            r.test = {"c": {"cart_rms_mm": float(rng.uniform(0.05, 0.2))}}
            r.validation = {"c": {"cart_rms_mm": float(rng.uniform(0.05, 0.2))}}
            runs.append(r)
    conv = C.analyse(runs)["convergence"]["pid"]
    assert conv["friedman_p"] < 0.001
    ga = {(q["a"], q["b"]): q for q in conv["pairs"]}
    assert ga[("mabc", "ga")]["p_holm"] < 0.05 and ga[("mabc", "ga")]["r_rb"] > 0.9  # mabc better
    assert conv["mabc"]["median"] == pytest.approx(float(np.median(base)))


@pytest.mark.slow
def test_tiny_study_end_to_end(tmp_path):
    """Two kinds, one optimiser, two seeds, a tiny budget and one short case per set, in the
    setting the committed tables are tuned in (per-joint gains, structure feedforward): the
    real tuner, table build and SIL runs, the report and the selected files; a second
    call resumes from the saved results instead of re-running."""
    short = (C.Case("square-j1", lambda k, img: E.square_spec(k, amplitude=0.05, half_period_s=0.2, joints=[0],
                                                              table_image=img)),)
    runs = C.study(tmp_path, kinds=("pid", "fopid"), methods=("ga",), seeds=range(2), budget=8, workers=1,
                   log=lambda s: None, val_cases=short, test_cases=short, gains="joint", structure="feedforward")
    assert len(runs) == 4 and all(math.isfinite(r.train_f) for r in runs)
    assert all("square-j1" in r.test and "overshoot_pct" in r.test["square-j1"] for r in runs)
    res = C.analyse(runs)
    md = C.report(runs, res, tmp_path, "beearm compare (test)")
    assert "## Verdict" in md.read_text() and (tmp_path / "compare_box.png").stat().st_size > 1000
    assert all(r.history and r.history[-1][1] == r.train_f for r in runs)
    assert "Fig. 13 redone" in md.read_text() and (tmp_path / "compare_convergence.png").stat().st_size > 1000
    paths = C.write_selected(runs, res, tmp_path)
    from beearm import tables

    for p in paths:
        tables.build(p)  # the selected files export to images the firmware accepts
    again = C.study(tmp_path, kinds=("pid", "fopid"), methods=("ga",), seeds=range(2), budget=8, workers=1,
                    log=lambda s: pytest.fail("re-ran a saved cell"), val_cases=short, test_cases=short,
                    gains="joint", structure="feedforward")
    assert [r.key for r in again] == [r.key for r in runs]
    assert all(r.box == C.search_box(r.kind, "joint", "feedforward") for r in again)
    # a cell tuned in another box (here: the box before a widening) is a different
    # experiment: the study re-runs it instead of mixing it in
    stale = tmp_path / "runs" / "pid-ga-s0.json"
    r0 = C.load_run(stale)
    r0.box = [[n, lo, hi * 0.5] for n, lo, hi in r0.box]
    C.save_run(r0, stale)
    rerun = []
    C.study(tmp_path, kinds=("pid",), methods=("ga",), seeds=range(1), budget=8, workers=1, log=rerun.append,
            val_cases=short, test_cases=short, gains="joint", structure="feedforward")
    assert len(rerun) == 1 and rerun[0].startswith("pid-ga-s0")
    assert C.load_run(stale).box == C.search_box("pid", "joint", "feedforward")
    # so is a cell on another plant or feedforward file
    r0 = C.load_run(stale)
    assert r0.setup == C.setup_fingerprint("feedforward") != C.setup_fingerprint("paper")
    assert C.setup_fingerprint("feedforward", "engineer") != C.setup_fingerprint("feedforward", "mse")
    r0.setup = "0" * 16
    C.save_run(r0, stale)
    rerun.clear()
    C.study(tmp_path, kinds=("pid",), methods=("ga",), seeds=range(1), budget=8, workers=1, log=rerun.append,
            val_cases=short, test_cases=short, gains="joint", structure="feedforward")
    assert len(rerun) == 1 and C.load_run(stale).setup == C.setup_fingerprint("feedforward")


def test_cli_compare_reports_an_unreachable_scheduler_and_keeps_nothing_half_done(tmp_path, capsys, monkeypatch):
    import socket

    from beearm import cli
    from beearm.optim import evaluators

    monkeypatch.setattr(evaluators, "CONNECT_TIMEOUT_S", 1.0)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    rc = cli.main(["compare", "--kinds", "pid", "--methods", "ga", "--seeds", "1", "--budget", "4",
                   "--scheduler", f"tcp://127.0.0.1:{port}", "--out", str(tmp_path)])
    assert rc == 1
    err = capsys.readouterr().err
    assert "cannot reach a Dask scheduler" in err and "resume" in err
    assert not list(tmp_path.glob("runs/*.json"))  # no cell was saved
    rc = cli.main(["compare", "--kinds", "pid", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1",
                   "--out", str(tmp_path)])
    assert rc == 1 and "exclude each other" in capsys.readouterr().err
