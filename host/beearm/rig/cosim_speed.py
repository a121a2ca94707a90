"""The co-simulation's speed on docs/cosim.md's move: simulated cycles per CPU second of
fw-cosim and, under callgrind, instructions per evaluated clock (docs/cosim.md, Speed).

    python -m beearm.rig.cosim_speed TICKS [--idle 0|1|2] [--callgrind] [--exe PATH]

prints the figures as JSON; ``--exe`` measures a saved fw-cosim (e.g. the build before a
change) instead of building one.
"""

from __future__ import annotations

import argparse
import json
import re
import tempfile
from pathlib import Path

from beearm.rig import cosim, hil
from beearm.rig import experiments as E


def measure(ticks: int, idle: int = 1, callgrind: bool = False, exe: Path | None = None) -> dict:
    """The move of docs/cosim.md's speed table (arm at tick 2, joint 1 by 0.05 rad from tick
    10) co-simulated for ``ticks`` ticks with ``exe`` (default: build()); ``idle`` as env()'s.
    Returns the statistics' counters, simulated cycles per CPU second of fw-cosim and, with
    ``callgrind``, valgrind's instruction count for the whole of fw-cosim per evaluated clock."""
    work = Path(tempfile.mkdtemp(prefix="cosim-measure-"))
    exe = Path(exe).resolve() if exe else cosim.build()
    run_exe = exe
    if callgrind:
        out = work / "callgrind.out"
        run_exe = work / "fw-cosim-callgrind"
        run_exe.write_text(f"#!/bin/sh\nexec valgrind --tool=callgrind --callgrind-out-file={out} {exe} \"$@\"\n")
        run_exe.chmod(0o755)
    spec = hil.RunSpec("cosim-measure", "fopid", E.HOME_Q, ticks,
                       [hil.Command(2, "arm"), hil.Command(10, "traj_joint_move", ((0.05, -0.4, 0.0, -0.9, 0.0, 0.0),))])
    # hil.run(controller="cosim") asks cosim.build() for the executable
    saved = cosim.build
    cosim.build = lambda *a, **k: run_exe
    try:
        r = hil.run(spec, controller="cosim", workdir=work / "run",
                    cosim_env=cosim.env(idle={0: False, 1: True, 2: 2}[idle]))
    finally:
        cosim.build = saved
    st = r.meta["cosim"]
    res = {k: st.get(k) for k in ("cycles", "cycles_evaluated", "idle_clocks", "rest_clocks", "qep_rest_clocks",
                                  "process_cpu_s")}
    res["M_cycles_per_cpu_s"] = round(st["cycles"] / st["process_cpu_s"] / 1e6, 3)
    if callgrind:
        m = re.search(r"^(?:summary|totals):\s*(\d+)", out.read_text(), re.M)
        res["instructions"] = int(m.group(1))
        res["instructions_per_evaluated_clock"] = round(int(m.group(1)) / st["cycles_evaluated"], 1)
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m beearm.rig.cosim_speed",
                                 description="Co-simulate docs/cosim.md's speed move and print its figures (JSON).")
    ap.add_argument("ticks", type=int, help="control ticks to run (200: the docs' step table; 30 under callgrind)")
    ap.add_argument("--idle", type=int, choices=(0, 1, 2), default=1,
                    help="0 full block, 1 all idle levels, 2 levels 1 and 2 only")
    ap.add_argument("--callgrind", action="store_true", help="under valgrind --tool=callgrind")
    ap.add_argument("--exe", type=Path, help="this fw-cosim instead of building one")
    args = ap.parse_args(argv)
    print(json.dumps(measure(args.ticks, args.idle, args.callgrind, args.exe)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
