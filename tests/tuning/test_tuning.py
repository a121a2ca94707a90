"""Tuning problem: every agent decodes to a valid controller; the fitness runs the plant
through the firmware's arithmetic; a short `beearm tune` improves it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beearm import fixedpoint as fx
from beearm import tables
from beearm.control import fuzzy
from beearm.tuning import problem as tuning


@settings(max_examples=60, deadline=None)
@given(kind=st.sampled_from(tuning.KINDS), u=st.lists(st.floats(0, 1), min_size=15, max_size=15),
       corner=st.integers(0, 3))
def test_every_agent_decodes_to_a_valid_controller(kind, u, corner):
    lo, hi = tuning.bounds(kind)
    # lo + u·(hi − lo) can round one ulp past hi for u = 1: clip, as an optimiser's move does
    x = np.clip(lo + np.array(u[: lo.size]) * (hi - lo), lo, hi)
    if corner == 1:
        x = lo.copy()
    elif corner == 2:
        x = hi.copy()
    cfg = tuning.decode(kind, x)  # from_params: the firmware parser's checks
    assert cfg.kind == tables.KINDS[kind]
    p = tuning.params(kind, x)
    if kind != "pid":
        L = int(np.floor(x[-1]))
        assert len(p["defaults"]["fuzzy"]["rules"]) == L
    if kind == "fopid":
        assert p["defaults"]["lambda"] == pytest.approx(x[0], abs=1e-6)


@pytest.mark.parametrize("g", [1.0, 1.25, 1.5])
@pytest.mark.parametrize("rho", [0.68, 0.8, 0.95])
def test_mf_construction_meets_the_fuzzy_checks(g, rho):
    c, w = tuning.mf_sets(g, rho)
    assert c == sorted(c) and c[3] == 0 and c[6] == 1 and c[0] == -1
    assert c == [-v for v in reversed(c)]
    fuzzy._validate_sets([fx.to_q30(v) for v in c], [fx.to_q30(v) for v in w], "t", "_e")


def test_rule_rank_centre_first():
    order = tuning.rule_order()
    assert len(order) == 49 and len(set(order)) == 49
    assert order[0] == (3, 3)
    assert set(order[:9]) == {(i, j) for i in (2, 3, 4) for j in (2, 3, 4)}
    assert set(order[:25]) == {(i, j) for i in range(1, 6) for j in range(1, 6)}


def test_out_of_bounds_agent_refused():
    lo, hi = tuning.bounds("fopid")
    with pytest.raises(ValueError):
        tuning.params("fopid", hi + 1)
    with pytest.raises(ValueError):
        tuning.params("fopid", lo[:-1])
    with pytest.raises(ValueError):
        tuning.space("lqr")


def test_written_file_is_the_decoded_controller(tmp_path):
    lo, hi = tuning.bounds("fopid")
    x = lo + 0.37 * (hi - lo)
    tuning.write_params(tmp_path / "p.toml", "fopid", x, "header line")
    a = tables.encode(tables.from_params(tables.load_params(tmp_path / "p.toml")))
    b = tables.encode(tables.from_params(tuning.params("fopid", x)))
    assert a == b


def test_fitness_parallel_equals_serial_and_orders_controllers():
    lo, hi = tuning.bounds("pid")
    X = np.stack([lo + 0.6 * (hi - lo), lo])  # mid gains vs the weakest gains in the box
    with tuning.Evaluator("pid", workers=1) as e1, tuning.Evaluator("pid", workers=2) as e2:
        a, b = e1(X), e2(X)
    assert a.tobytes() == b.tobytes()  # deterministic plant + integer controller
    assert np.all(np.isfinite(a)) and a[0] < a[1]


def test_short_tune_improves_fitness(tmp_path):
    from beearm import cli
    out, log = tmp_path / "t.toml", tmp_path / "t.csv"
    cfg = tmp_path / "tune.toml"
    cfg.write_text('[tune]\nkind = "fopid"\nmethod = "mabc"\n[optimiser]\nsn = 3\n')
    rc = cli.main(["tune", "--config", str(cfg), "--seed", "2", "--budget", "30", "--workers", "2",
                   "--out", str(out), "--log", str(log)])
    assert rc == 0
    rows = [r.split(",") for r in log.read_text().splitlines()[1:]]
    first, last = float(rows[0][2]), float(rows[-1][2])
    assert int(rows[-1][1]) == 30
    assert last < first
    tables.from_params(tables.load_params(out))
    assert "tuned by `beearm tune" in out.read_text()


def test_bad_config_is_an_error(tmp_path, capsys):
    from beearm import cli
    cfg = tmp_path / "tune.toml"
    cfg.write_text('[tune]\nkinds = "fopid"\n')
    assert cli.main(["tune", "--config", str(cfg)]) == 1
    assert "unknown key" in capsys.readouterr().err
    assert cli.main(["tune", "--method", "abc", "--budget", "0", "--workers", "1"]) == 1


def test_tune_resume_continues_the_same_run(tmp_path):
    """Budgets on cycle boundaries (classic ABC, SN = 2: 2 + 4 per cycle, no scout this
    early): 6 evaluations then a resume to 14 give the controller of a direct 14."""
    from beearm import cli
    cfg = tmp_path / "tune.toml"
    cfg.write_text('[tune]\nkind = "pid"\nmethod = "abc"\nworkers = 2\nseed = 4\n[optimiser]\nsn = 2\n')
    ck = tmp_path / "ck.npz"
    base = ["tune", "--config", str(cfg)]
    assert cli.main(base + ["--budget", "6", "--out", str(tmp_path / "a.toml"), "--checkpoint", str(ck)]) == 0
    assert cli.main(base + ["--budget", "14", "--out", str(tmp_path / "b.toml"), "--checkpoint", str(ck),
                            "--resume"]) == 0
    assert cli.main(base + ["--budget", "14", "--out", str(tmp_path / "c.toml")]) == 0
    img = [tables.encode(tables.from_params(tables.load_params(tmp_path / f"{n}.toml"))) for n in "bc"]
    assert img[0] == img[1]
    # and it did resume: its log starts after the checkpoint (a fresh run's starts at 2)
    rows = (tmp_path / "b.log.csv").read_text().splitlines()[1:]
    assert [int(r.split(",")[1]) for r in rows] == [10, 14]


def _bench_tuning():
    import functools
    import importlib.util
    from pathlib import Path

    @functools.cache
    def load():
        spec = importlib.util.spec_from_file_location("bench_tuning_t", Path(__file__).parents[1] / "bench" / "bench_tuning.py")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return mod
    return load()


@settings(max_examples=40, deadline=None)
@given(vals=st.lists(st.lists(st.one_of(st.floats(1e-6, 1.0), st.just(float("inf"))), min_size=6, max_size=6),
                     min_size=2, max_size=5),
       pick=st.integers(0, 5))
def test_fig13_bench_statistics(vals, pick):
    """The Fig. 13 bench's curve, band, threshold and time-to-target (not the long run)."""
    b = _bench_tuning()
    C = np.stack([b.curve(v, 6) for v in vals])
    for v, c in zip(vals, C):  # running minimum, by brute force
        assert [c[i] for i in range(6)] == [min(v[: i + 1]) for i in range(6)]
    with pytest.raises(ValueError):
        b.curve(vals[0][:5], 6)
    bd = b.band(C)
    assert np.array_equal(bd["min"], C.min(axis=0)) and np.array_equal(bd["max"], C.max(axis=0))
    assert np.all(bd["min"] <= bd["median"]) and np.all(bd["median"] <= bd["max"])
    thr = float(np.sort(C[:, -1])[pick % len(vals)])
    t = b.time_to_target(C, thr)
    for c, ti in zip(C, t):
        if ti < 0:
            assert np.all(c > thr)
        else:
            assert c[ti - 1] <= thr and np.all(c[: ti - 1] > thr)
    assert (t > 0).sum() >= 1 + pick % len(vals)  # the runs at or below it reach it
    finals = {"x": C[:, -1], "y": C[:, -1] * 0.5}
    assert b.target(finals) == ("x", float(np.median(C[:, -1])))


def test_fig13_bench_plot(tmp_path):
    b = _bench_tuning()
    C = np.minimum.accumulate(np.random.default_rng(1).random((3, 20)) + 1e-3, axis=1)
    png = tmp_path / "f.png"
    b.plot({"mabc": b.band(C), "ga": b.band(C * 2)}, png, "t")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_itae_tune_records_its_criterion_and_reproduces_it(tmp_path):
    """`--criterion itae`: the header and the log name the criterion, the recorded best
    value is what the written file scores (exact), and the run optimised that value."""
    from beearm import cli
    out, log = tmp_path / "i.toml", tmp_path / "i.csv"
    cfg = tmp_path / "tune.toml"
    cfg.write_text('[tune]\nkind = "pid"\nmethod = "mabc"\ncriterion = "itae"\n[optimiser]\nsn = 3\n')
    rc = cli.main(["tune", "--config", str(cfg), "--seed", "1", "--budget", "9", "--workers", "2",
                   "--out", str(out), "--log", str(log)])
    assert rc == 0
    rows = log.read_text().splitlines()
    assert rows[0] == "step,evaluations,best_itae_rad,elapsed_s"
    best = float(rows[-1].split(",")[2])
    head = [ln for ln in out.read_text().splitlines() if ln.startswith("#")]
    assert "criterion itae" in head[2] and f"best training ITAE {best!r} rad" in head[1]
    p = tables.load_params(out)
    assert tuning.score_params(p, "itae") == best
    assert tuning.score_params(p, "mse") != best
    # the command line overrides the file, and the mse header keeps its eq. 13 line
    rc = cli.main(["tune", "--config", str(cfg), "--criterion", "mse", "--seed", "1", "--budget", "3",
                   "--workers", "1", "--out", str(tmp_path / "m.toml")])
    assert rc == 0
    text = (tmp_path / "m.toml").read_text()
    assert "best training MSE" in text and "(beearm.tuning.problem, eq. 13; training set" in text
    assert "# criterion mse" in text


def test_bad_criterion_is_a_clear_error(tmp_path, capsys):
    from beearm import cli
    with pytest.raises(ValueError, match="criterion"):
        tuning.evaluator("pid", workers=1, criterion="iae")
    with pytest.raises(ValueError, match="criterion"):
        tuning.score_params(tuning.params("pid", tuning.bounds("pid")[0]), "MSE")
    assert cli.main(["tune", "--criterion", "iae", "--budget", "3", "--workers", "1",
                     "--out", str(tmp_path / "x.toml")]) == 1
    assert "criterion must be one of" in capsys.readouterr().err
    cfg = tmp_path / "tune.toml"
    cfg.write_text('[tune]\ncriterion = 2\n')
    assert cli.main(["tune", "--config", str(cfg), "--out", str(tmp_path / "x.toml")]) == 1
    assert "criterion must be one of" in capsys.readouterr().err
    assert not (tmp_path / "x.toml").exists()


def test_evaluators_pass_the_criterion_through():
    """Process pool and Dask (an in-process local cluster) evaluate the chosen criterion,
    bit for bit what the serial objective gives, in population order."""
    lo, hi = tuning.bounds("pid")
    X = lo + np.random.default_rng(5).random((2, lo.size)) * (hi - lo)
    want = np.array([tuning.itae("pid", x) for x in X])
    assert not np.array_equal(want, [tuning.mse("pid", x) for x in X])
    with tuning.evaluator("pid", workers=2, criterion="itae") as ev:
        assert ev.criterion == "itae"
        assert ev(X).tobytes() == want.tobytes()
    try:
        import distributed
    except ImportError:
        from support import IN_CI
        if IN_CI:
            raise
        pytest.skip("distributed not installed")
    # processes=False: the in-process transport, no socket at all
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster, set_as_default=False) as client:
        with tuning.DaskEvaluator("pid", client, criterion="itae") as ev:
            assert ev(X).tobytes() == want.tobytes()


def test_structure_feedforward_puts_the_identified_loop_in_every_candidate(tmp_path):
    """structure "feedforward": D on the error and FEEDFORWARD_FILE's [feedforward] in the
    candidate's table (what `beearm tune --structure feedforward` writes loads back the
    same); "paper" keeps the committed defaults' loop; an unknown structure is refused."""
    lo, hi = tuning.bounds("fopid", structure="feedforward")
    x = (lo + hi) / 2
    ff = tables.load_params(tuning.FEEDFORWARD_FILE)["feedforward"]
    p = tuning.params("fopid", x, structure="feedforward")
    assert p["feedforward"] == ff and p["defaults"]["d_source"] == "error"
    img = tables.encode(tables.from_params(p))
    t = tables.parse(img)
    assert all(j["controller"]["d_source"] == 0 for j in t.joints)
    paper = tables.parse(tables.encode(tables.from_params(tuning.params("fopid", x[:tuning.bounds("fopid")[0].size]))))
    assert all(j["controller"]["d_source"] == 1 for j in paper.joints)
    out = tmp_path / "ff.toml"
    tuning.write_params(out, "fopid", x, "test", structure="feedforward")
    assert tables.build(out) == img
    with pytest.raises(ValueError, match="structure"):
        tuning.params("fopid", x, structure="magic")


@pytest.mark.parametrize("gains", tuning.GAIN_LAYOUTS)
@pytest.mark.parametrize("kind", tuning.KINDS)
def test_integral_separation_band_and_derivative_cutoff_are_feedforward_genes(kind, gains, tmp_path):
    """structure "feedforward" appends one log10 i_band gene per group / joint (box
    I_BAND_BOX, 0.1–100 mrad around the prototype's 0.02 rad), then one log10 derivative cut-off
    (D_CUTOFF_BOX, 5–250 Hz); the written file carries each joint's band and cut-off and
    `beearm export` (tables.build) puts them into the image.  "paper" has exactly the old
    genes and writes no band (i_band = 0 in the table) and the defaults' 100 Hz."""
    paper = tuning.space(kind, gains)
    ff = tuning.space(kind, gains, "feedforward")
    groups = ["s", "w"] if gains == "group" else [str(j + 1) for j in range(6)]
    n = len(groups)
    assert ff[:len(paper)] == paper
    assert [g.name for g in ff[len(paper):]] == [f"log_iband_{g}" for g in groups] + [f"log_dcut_{g}" for g in groups]
    assert all((g.lo, g.hi) == (math.log10(0.0001), math.log10(0.1)) for g in ff[len(paper):len(paper) + n])
    assert all((g.lo, g.hi) == (math.log10(5.0), math.log10(250.0)) for g in ff[len(paper) + n:])
    assert not any("iband" in g.name or "dcut" in g.name for g in paper)
    lo, hi = tuning.bounds(kind, gains, "feedforward")
    x = lo + np.linspace(0.2, 0.8, lo.size) * (hi - lo)
    p = tuning.params(kind, x, gains, "feedforward")
    want = [round(10 ** x[len(paper) + groups.index(tuning._group_of(j, gains))], 6)
            for j in range(6)]
    assert [jd["i_band"] for jd in p["joint"]] == want
    assert all(0.0001 <= b <= 0.1 for b in want)
    out = tmp_path / "ff.toml"
    tuning.write_params(out, kind, x, "test", gains, "feedforward")
    t = tables.parse(tables.build(out))
    assert [jt["controller"]["i_band"] for jt in t.joints] == [fx.to_q16(b) for b in want]
    fc = [round(10 ** x[len(paper) + n + groups.index(tuning._group_of(j, gains))], 3) for j in range(6)]
    assert [jd["d_cutoff_hz"] for jd in p["joint"]] == fc
    # the firmware's low-pass coefficient, α = 1 − exp(−2π f Ts) in Q2.30 (tables.from_params)
    assert [jt["controller"]["d_alpha"] for jt in t.joints] == \
        [fx.to_q30(1.0 - math.exp(-2 * math.pi * f * tuning.TS)) for f in fc]
    pp = tuning.params(kind, x[:len(paper)], gains)
    assert all("i_band" not in jd for jd in pp["joint"]) and "i_band" not in pp["defaults"]
    assert all(jt["controller"]["i_band"] == 0 for jt in tables.from_params(pp).joints)
    with pytest.raises(ValueError, match="genes"):  # a paper-sized agent under "feedforward"
        tuning.params(kind, x[:len(paper)], gains, "feedforward")
