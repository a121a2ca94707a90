"""``beearm hil`` (run experiments SIL or against an external controller) and
``beearm demo`` (the circle for the three controllers → build/report, metrics printed).

    beearm hil [--experiment circle|square|robustness|all] [--kinds pid,fuzzy_pid,fopid]
               [--controller build/fw-host | --port /dev/ttyUSB0 --plant-port 5600]
               [--radius 40] [--period 4] [--out build/report] [--no-render]
    beearm demo [--period 4] [--out build/report]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from beearm import experiments as E
from beearm import hil, report
from beearm.paths import BUILD


def _kinds(text: str) -> tuple[str, ...]:
    ks = tuple(k.strip().replace("-", "_") for k in text.split(",") if k.strip())
    bad = [k for k in ks if k not in hil.CONTROLLERS]
    if bad or not ks:
        raise SystemExit(f"error: --kinds takes a comma list of {', '.join(hil.CONTROLLERS)}, got {text!r}")
    return ks


def _run(args, experiments: tuple[str, ...]) -> int:
    kinds = _kinds(args.kinds)
    out = Path(args.out)
    table = None
    if getattr(args, "table", None):
        if len(kinds) != 1:
            print("error: --table needs exactly one --kinds entry", file=sys.stderr)
            return 2
        table = Path(args.table).read_bytes()  # `beearm export` output; the firmware validates it
    circle_kw = {"radius_mm": args.radius, "period_s": args.period, "table_image": table}
    run_kw = {"controller": getattr(args, "controller", None), "serial_port": getattr(args, "port", None),
              "plant_port": getattr(args, "plant_port", 0) or 0}
    if run_kw["serial_port"] and not run_kw["plant_port"]:
        run_kw["plant_port"] = 5600
    t0 = time.monotonic()
    groups: dict[str, list] = {}
    try:
        if "circle" in experiments:
            groups["circle"] = E.run_all(E.circle_suite(kinds, **circle_kw), out, **run_kw)
        if "square" in experiments:
            groups["square"] = E.run_all(E.square_suite(kinds, table_image=table), out, **run_kw)
        if "robustness" in experiments:
            groups["robustness"] = E.run_all(E.robustness_suite(kinds, **circle_kw), out, **run_kw)
    except hil.HilError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    index = report.write_report(out, circle=groups.get("circle"), square=groups.get("square"),
                                robustness=groups.get("robustness"), render=not args.no_render,
                                command="beearm " + " ".join(sys.argv[1:]))
    print(f"report: {index}  ({time.monotonic() - t0:.1f} s)")
    for name, fmt in (("circle", report.circle_table), ("square", report.square_table),
                        ("robustness", report.robustness_table)):
        if groups.get(name):
            print(fmt(groups[name]))
            print()
    return 0


def cmd_hil(args) -> int:
    exps = ("circle", "square", "robustness") if args.experiment == "all" else (args.experiment,)
    return _run(args, exps)


def cmd_demo(args) -> int:
    args.kinds = ",".join(hil.CONTROLLERS)
    return _run(args, ("circle",))


def _common(p) -> None:
    p.add_argument("--radius", type=float, default=40.0, help="circle radius, mm")
    p.add_argument("--period", type=float, default=4.0, help="s per turn")
    p.add_argument("--out", default=str(BUILD / "report"), help="report and logs directory")
    p.add_argument("--no-render", action="store_true", help="skip the MuJoCo rendering")


def register(sub) -> None:
    p = sub.add_parser("hil", help="run the paper's experiments SIL (fw-host) or HIL (serial) against MuJoCo")
    p.add_argument("--experiment", choices=("circle", "square", "robustness", "all"), default="circle")
    p.add_argument("--kinds", default=",".join(hil.CONTROLLERS), help="comma list: pid,fuzzy_pid,fopid")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--controller", help="SIL controller executable (default: build/fw-host, built on demand)")
    g.add_argument("--port", help="serial device of an external controller's host link (HIL)")
    p.add_argument("--plant-port", type=int, default=0,
                   help="plant server port (with --port the controller connects here; default 5600)")
    p.add_argument("--table", help="table image (.bin) to download before the run (one kind)")
    _common(p)
    p.set_defaults(func=cmd_hil)
    d = sub.add_parser("demo", help="circle experiment for PID, fuzzy-PID, ABC-fuzzy FOPID → build/report")
    _common(d)
    d.set_defaults(func=cmd_demo, controller=None, port=None, plant_port=0, table=None)
