"""A co-simulated run against SIL: the acceptance comparison of docs/cosim.md.

``compare`` measures a co-simulated log against the SIL log of the same run spec
(Cartesian RMS, per-tick duty agreement in PWM counts, counts differences);
``circle_vs_sil`` runs the acceptance circle both ways and compares them.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from beearm import tables
from beearm.rig import experiments as E
from beearm.rig import hil, metrics


def compare(co: dict, sil: dict, meta: dict, pwm_period: int = 2500) -> dict:
    """A co-simulated run against the SIL run of the same spec (merged logs, beearm.rig.hil):
    Cartesian RMS of each (beearm.rig.metrics) and the per-tick duty agreement in PWM counts —
    over all ticks, and over the (tick, joint) pairs whose measured counts agree."""
    mc, ms = metrics.circle_metrics(co, meta), metrics.circle_metrics(sil, meta)
    counts = 32767.0 / pwm_period  # one PWM count in the telemetry's Q1.15
    d = np.abs(co["duty"] - sil["duty"]) * 32768.0 / counts
    ok = np.isfinite(d)
    agree = ok & (co["counts"] == sil["counts"])
    same_hist = np.cumprod(np.all(co["counts"] == sil["counts"], axis=1)).astype(bool)
    # a joint whose counts agreed for the last n ticks (the control law's derivative and
    # fractional terms remember the previous samples; docs/cosim.md)
    eq = co["counts"] == sil["counts"]
    run = np.zeros_like(d)
    for k in range(len(eq)):
        run[k] = np.where(eq[k], (run[k - 1] if k else 0) + 1, 0)
    window = {}
    for n in (2, 10):
        m = ok & (run >= n)
        window[f"duty_agree{n}_within1_pct"] = float(100.0 * np.mean(d[m] <= 1.0)) if m.any() else float("nan")
        window[f"duty_agree{n}_max_counts"] = float(d[m].max()) if m.any() else float("nan")
        window[f"duty_agree{n}_pairs"] = int(m.sum())
    return {
        **window,
        "cart_rms_mm": mc["cart_rms_mm"], "cart_rms_sil_mm": ms["cart_rms_mm"],
        "cart_rms_diff_mm": mc["cart_rms_mm"] - ms["cart_rms_mm"],
        "cart_max_mm": mc["cart_max_mm"], "cart_max_sil_mm": ms["cart_max_mm"],
        "count_diff_max": int(np.abs(co["counts"] - sil["counts"]).max()),
        "duty_diff_max_counts": float(np.nanmax(d)),
        "duty_agree_pairs": int(agree.sum()),
        "duty_agree_within1_pct": float(100.0 * np.mean(d[agree] <= 1.0)) if agree.any() else float("nan"),
        "duty_agree_max_counts": float(d[agree].max()) if agree.any() else float("nan"),
        "history_same_ticks": int(same_hist.sum()),
        "duty_history_same_max_counts": float(np.nanmax(d[same_hist])) if same_hist.any() else float("nan"),
        "faults": mc["faults"], "faults_sil": ms["faults"],
    }


def circle_vs_sil(workdir: Path, period_s: float = 1.0, kind: str = "fopid", table_image: bytes | None = None) -> dict:
    """The acceptance run: one turn of the experiment's circle (r = 40 mm, ``period_s``
    per turn, the committed tuned table of ``kind`` unless ``table_image``) co-simulated and
    in SIL, compared."""

    spec = E.circle_spec(kind, period_s=period_s)
    spec.table_image = table_image if table_image is not None else tables.build(tables.TUNED_FILES[kind])
    t0 = time.monotonic()
    sil = hil.run(spec, workdir=Path(workdir) / "sil")
    t1 = time.monotonic()
    co = hil.run(spec, controller="cosim", workdir=Path(workdir) / "cosim")
    t2 = time.monotonic()
    out = compare(co.log, sil.log, co.meta)
    out.update(ticks=spec.ticks, sim_s=spec.ticks * 1e-3, sil_wall_s=t1 - t0, cosim_wall_s=t2 - t1,
               sil_session_s=sil.meta["session_wall_s"], cosim_session_s=co.meta["session_wall_s"],
               stats=co.meta["cosim"], table_ok=co.meta["table_ok"] and sil.meta["table_ok"])
    return out
