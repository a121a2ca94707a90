"""Closed loop, SIL (fw-host against the MuJoCo plant): the feedforward of issue 13 makes the
circle markedly better.  The tuned FOPID table's gains with the derivative on the
measurement and no feedforward against the same gains with the datasheet feedforward
(beearm.sim.inertial) and the derivative on the error.  Measured when written with the
eq. 13 table (docs/control.md "Feedforward"): cart RMS 1.286 → 0.050 mm, max 1.978 →
0.129 mm; with the committed (feedforward-tuned) gains see the assertion message; the
thresholds leave a wide margin."""

from __future__ import annotations

import numpy as np

from beearm import tables
from beearm.rig import experiments as E
from beearm.rig import hil
from beearm.rig import metrics as M
from beearm.sim import inertial
from conftest import fw_build


def _image(kind: str, ff: bool, d_source: str) -> bytes:
    p = tables.load_params(tables.TUNED_FILES[kind])
    for d in [p["defaults"], *p.get("joint", [])]:
        d.pop("d_on_measurement", None)
    p["defaults"]["d_source"] = d_source
    p.pop("feedforward", None)  # the committed table's identified one: replaced or removed
    if ff:
        p["feedforward"] = inertial.feedforward_section()
    return tables.encode(tables.from_params(p))


def _circle(kind, image, exe, tmp_path, name):
    spec = E.circle_spec(kind, table_image=image, name=name)
    r = hil.run(spec, controller=exe, workdir=tmp_path / name)
    assert r.meta["table_ok"] and not r.meta["faults"] and r.meta["telemetry_missing"] == 0
    return M.metrics(r.log, spec.meta), r.log


def test_feedforward_improves_the_circle(tmp_path):
    exe = fw_build("host", "fw-host") / "fw-host"
    off, _ = _circle("fopid", _image("fopid", False, "measurement"), exe, tmp_path, "off")
    on, log = _circle("fopid", _image("fopid", True, "error"), exe, tmp_path, "on")
    assert off["cart_rms_mm"] > 0.3, off  # the baseline misses the 0.1 mm target by far (was 1.29 mm with the eq. 13 table, 0.47 with the committed high-Ki one)
    assert on["cart_rms_mm"] < 0.25 and on["cart_rms_mm"] < 0.25 * off["cart_rms_mm"], (off, on)
    assert on["cart_max_mm"] < 0.4 and on["cart_max_mm"] < 0.3 * off["cart_max_mm"], (off, on)
    assert np.all(np.isfinite(log["duty"])) and np.abs(log["duty"]).max() < 1.0  # not saturated


def test_arming_with_the_derivative_on_the_measurement_does_not_kick(tmp_path):
    """The compiled-in default tables put D on the measurement.  From a zeroed derivative
    history the first sample was D^μ(−q) ≈ −3q/(2Ts): J2 went to full duty for 6 ticks at
    arming and the arm jumped ~8 mrad (docs/feedforward_study.md).  The derivative now sees
    the measurement relative to the first reading after reset, so arming starts at rest:
    the first ticks after arming stay near the holding duty (≈ 0.03 measured, was 1.0)."""
    exe = fw_build("host", "fw-host") / "fw-host"
    for kind in ("pid", "fopid"):
        spec = E.circle_spec(kind, name=f"arm-{kind}", settle_s=0.0, period_s=1.0)
        r = hil.run(spec, controller=exe, workdir=tmp_path / kind)
        assert r.meta["table_ok"] and not r.meta["faults"]
        first = np.abs(r.log["duty"][E.ARM_TICK:E.ARM_TICK + 20]).max()
        assert first < 0.1, (kind, first)
