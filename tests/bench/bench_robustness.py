"""Robustness of the committed tables (issue #13's target: ≤ 0.3 mm RMS on the demo circle
with payload/friction ×0.5…1.5 and the feedforward parameters 20 % off).

For each kind, SEEDS perturbations of the table's [feedforward]
(``beearm.tuning.problem.perturb_feedforward``, the one recipe the tuner's and the
comparison's robustness cases use too): every friction, back-EMF, inertia and
duty-per-torque gain of every joint scaled by 1 ± 0.2 (sign drawn per term and joint), the
gravity parameters all by the same 1 ± 0.2 (sign per seed: a gravity model 20 % off); each on the nominal plant and with payload ×0.5 and ×1.5.  SIL runs of the demo
circle (beearm.rig.experiments.circle_spec), Cartesian RMS / max from beearm.rig.metrics.
Environment: BEEARM_ROBUST_SEEDS (default 4).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

TITLE = "Robustness: demo circle with the feedforward 20 % off and payload x0.5 / x1.5"


def run() -> str:
    from beearm import tables as T
    from beearm.rig import experiments as E
    from beearm.rig import hil, metrics
    from beearm.tuning.problem import perturb_feedforward

    seeds = int(os.environ.get("BEEARM_ROBUST_SEEDS", "4"))
    work = Path(tempfile.mkdtemp(prefix="bench-robust-"))
    rows = ["| kind | feedforward seed | payload × | Cartesian RMS / max (mm) |", "| --- | --- | --- | --- |"]
    summary = []
    for kind in ("pid", "fuzzy_pid", "fopid"):
        base = T.load_params(T.TUNED_FILES[kind])
        rms = []
        for seed in range(seeds):
            img = T.encode(T.from_params(perturb_feedforward(base, seed)))
            for payload in (0.5, 1.0, 1.5):
                spec = E.circle_spec(kind, table_image=img, payload_scale=payload, name=f"rob-{kind}-{seed}-{payload}")
                r = hil.run(spec, workdir=work / spec.name)
                m = metrics.metrics(r.log, r.meta)
                rms.append(m["cart_rms_mm"])
                rows.append(f"| {kind} | {seed} | {payload:g} | {m['cart_rms_mm']:.3f} / {m['cart_max_mm']:.3f}"
                            + (" (fault)" if m["fault"] else "") + " |")
        summary.append(f"- {kind}: RMS {min(rms):.2f}–{max(rms):.2f} mm over {len(rms)} runs "
                       f"({sum(x <= 0.3 for x in rms)} within the 0.3 mm target)")
    return "\n".join(summary) + "\n\n" + "\n".join(rows) + "\n"
