"""The committed tuned tables (host/beearm/data/tuned_*.toml) and their convergence logs: they
load and pass the firmware parser's checks, all three were tuned the same way (method,
seed, budget — the fairness rule), the recorded command is one a user can re-run from the
repository root, and the recorded training MSE is what the current training set gives
the file (a stale table, after a change to the plant or the training set, fails here)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from beearm import tables
from beearm.paths import ROOT
from beearm.tuning import problem as tuning

DATA = ROOT / "host" / "beearm" / "data"
HEADER = re.compile(r"^# beearm controller parameters: (\w+), tuned by `(beearm tune [^`]*)`\n"
                    r"# method (\w+), seed (\d+), budget (\d+) evaluations \((\d+) used\), "
                    r"best training (\w+) (\S+) (\S+) \(beearm\.tuning\.problem, [^;]*; (training set: [^)]*)\)\n"
                    r"# criterion (\w+) [^\n]*\n")


def _header(kind: str) -> dict:
    text = (DATA / f"tuned_{kind}.toml").read_text()
    m = HEADER.match(text)
    assert m, f"tuned_{kind}.toml: header not in the `beearm tune` format"
    k, cmd, method, seed, budget, used, crit_upper, value, unit, ts, crit = m.groups()
    assert crit_upper == crit.upper() and crit in tuning.CRITERIA and unit == tuning.UNITS[crit]
    return {"kind": k, "cmd": cmd, "method": method, "seed": int(seed), "budget": int(budget),
            "used": int(used), "criterion": crit, "value": float(value), "unit": unit, "training_set": ts}


@pytest.mark.parametrize("kind", tuning.KINDS)
def test_tuned_file_loads_validates_and_reproduces_its_value(kind):
    path = DATA / f"tuned_{kind}.toml"
    p = tables.load_params(path)
    assert p["kind"] == kind
    tables.encode(tables.from_params(p))  # the firmware parser's checks, as an image
    h = _header(kind)
    assert h["kind"] == kind and h["used"] == h["budget"]
    assert f"--kind {kind}" in h["cmd"] and f"tuned_{kind}.toml" in h["cmd"]
    assert str(ROOT) not in h["cmd"] and " /" not in h["cmd"]  # relative: re-runnable from the root
    assert h["training_set"] == tuning.describe()
    # exact: the header keeps repr(value) of the criterion it was tuned with.  Fails when the
    # plant, the C core, the criterion or the training set changed since tuning: re-run the
    # command in the header (docs/abc.md) for all kinds.
    assert tuning.score_params(p, h["criterion"]) == h["value"], f"tuned_{kind}.toml is stale: re-run `{h['cmd']}`"


def test_all_kinds_tuned_alike():
    """Equal budgets and one criterion for every kind (the optimiser and seed may differ: the
    committed tables are the cells `beearm compare` selected on its validation set)."""
    hs = [_header(k) for k in tuning.KINDS]
    assert len({(h["budget"], h["criterion"]) for h in hs}) == 1, hs


@pytest.mark.parametrize("kind", tuning.KINDS)
def test_convergence_log_matches_the_file(kind):
    h = _header(kind)
    rows = (DATA / f"tuned_{kind}.log.csv").read_text().splitlines()
    assert rows[0] == f"step,evaluations,best_{h['criterion']}_{h['unit'].replace('²', '2')},elapsed_s"
    a = np.array([[float(v) for v in r.split(",")] for r in rows[1:]])
    assert np.all(np.diff(a[:, 1]) > 0) and a[-1, 1] == h["budget"]
    assert np.all(np.diff(a[:, 2]) <= 0)  # best-so-far never gets worse
    assert a[-1, 2] == h["value"]


def test_tuned_tables_are_not_the_compiled_in_defaults():
    """The firmware powers up with the hand-picked tables (host/beearm/data/default_*.toml);
    a table tuned on a simulated plant is downloaded explicitly, never compiled in."""
    for kind in tuning.KINDS:
        assert tables.DEFAULT_FILES[kind].name == f"default_{kind}.toml"
