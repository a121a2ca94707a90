"""Tuning problem: every agent decodes to a valid controller; the fitness runs the plant
through the firmware's arithmetic; a short `beearm tune` improves it."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beearm import fuzzy, tables, tuning
from beearm import fixedpoint as fx


@settings(max_examples=60, deadline=None)
@given(kind=st.sampled_from(tuning.KINDS), u=st.lists(st.floats(0, 1), min_size=15, max_size=15),
       corner=st.integers(0, 3))
def test_every_agent_decodes_to_a_valid_controller(kind, u, corner):
    lo, hi = tuning.bounds(kind)
    x = lo + np.array(u[: lo.size]) * (hi - lo)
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
    rc = cli.main(["tune", "--config", str(cfg), "--seed", "2", "--budget", "14", "--workers", "2",
                   "--out", str(out), "--log", str(log)])
    assert rc == 0
    rows = [r.split(",") for r in log.read_text().splitlines()[1:]]
    first, last = float(rows[0][2]), float(rows[-1][2])
    assert int(rows[-1][1]) == 14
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
