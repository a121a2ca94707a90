"""The public API of ``beearm`` (host/__init__.py): every advertised name resolves, import
is cheap (no numpy-heavy model or MuJoCo until used), and each does what its docstring
says in the units it states."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import beearm
from beearm import tables


def test_every_public_name_resolves_and_is_documented():
    for name in beearm.__all__:
        obj = getattr(beearm, name)
        assert obj.__doc__, name
        assert f"``{name}" in beearm.__doc__, f"{name} is not in the package docstring"


def test_import_is_cheap():
    code = "import sys, beearm; print(sorted(m for m in ('numpy', 'mujoco', 'beearm.arm.kinematics') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_fk_ik_round_trip_in_mm_and_rad():
    q = np.array([0.3, -0.5, 0.4, -0.9, 0.2, 0.1])
    T = beearm.fk(q)
    assert T.shape == (4, 4) and 200 < np.linalg.norm(T[:3, 3]) < 700  # mm
    sols = beearm.ik(T, q)
    assert np.max(np.abs(sols[0] - q)) < 1e-9


def test_load_table_builds_validates_and_refuses(tmp_path):
    img = beearm.load_table(tables.DEFAULT_FILES["fopid"])
    assert img == tables.default_image("fopid")
    (tmp_path / "t.bin").write_bytes(img)
    assert beearm.load_table(tmp_path / "t.bin") == img
    assert "FOPID" in beearm.describe_table(img).upper()
    bad = bytearray(img)
    bad[40] ^= 1
    (tmp_path / "bad.bin").write_bytes(bytes(bad))
    with pytest.raises(tables.TableError) as e:
        beearm.load_table(tmp_path / "bad.bin")
    assert e.value.reason == "BAD_CRC"


def test_tune_returns_a_parameter_dict_that_builds():
    p, res = beearm.tune("pid", budget=12, seed=1, workers=1)
    assert res.evaluations <= 12 + 10 and np.isfinite(res.f) and res.f > 0  # rad², eq. 13
    img = tables.encode(tables.from_params(p))
    assert tables.parse(img).kind == tables.KINDS["pid"]


def test_run_and_specs_and_link_are_the_documented_objects():
    from beearm.rig import emulate, experiments, hil
    from beearm.wire import link

    assert beearm.run is hil.run and beearm.Link is link.Link and beearm.Emulator is emulate.Emulator
    spec = beearm.circle_spec("fopid", radius_mm=20.0, period_s=2.0)
    assert spec is not None and spec.kind == "fopid" and beearm.square_spec is experiments.square_spec
