"""``beearm hil`` (run experiments SIL or against an external controller) and
``beearm demo`` (the circle and the square wave for the three controllers → build/report;
printed: circle RMS / max next to overshoot, settling and final error per joint, then the
full tables).

    beearm hil [--experiment circle|square|robustness|all] [--kinds pid,fuzzy_pid,fopid]
               [--controller build/fw-host|cosim | --port /dev/ttyUSB0|socket://HOST:PORT [--baud N]
                [--plant-port 5600] | --emulate freertos|baremetal|IMAGE.elf]
               [--tables tuned|default | --table IMAGE.bin] [--radius 40] [--period 4] [--hold 0.75]
               [--out build/report] [--no-render]
    beearm demo [--tables tuned|default] [--period 4] [--hold 0.75] [--out build/report]

Tables: by default every run downloads the committed tuned table of its controller kind
(``host/beearm/data/tuned_*.toml``, produced by ``beearm tune`` with equal budgets — each file's
header records the command); ``--tables default`` runs the firmware's compiled-in
hand-picked tables instead.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from beearm import tables
from beearm.paths import BUILD, ROOT
from beearm.rig import compare, emulate, hil, report
from beearm.rig import experiments as E
from beearm.wire import mux as hilmux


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
    emu = None
    if getattr(args, "emulate", None):
        try:  # the emulated board is a board on one serial line: board mode below
            emu = emulate.Emulator(args.emulate, wait_ready=True)  # an ELF path too: HIL expected
        except emulate.EmulatorError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
        args.port = emu.url
        print(f"emulated board: {emu.image.name} on {emulate.MACHINE}, UART {emu.url}")
    try:
        return _run_with(args, experiments, kinds, out, table, circle_kw, emu)
    finally:
        if emu is not None:
            emu.close()


def _run_with(args, experiments, kinds, out, table, circle_kw, emu) -> int:
    run_kw, mux = _controller_kw(args)
    # a board boots one table and outlives its runs: it always gets each run's table
    board = mux is not None or bool(run_kw.get("serial_port"))
    which = getattr(args, "tables", "tuned")

    def own(specs):
        return _with_tables(specs, which, getattr(args, "table", None), board)
    t0 = time.monotonic()
    groups: dict[str, list] = {}
    try:
        if "circle" in experiments:
            groups["circle"] = E.run_all(own(E.circle_suite(kinds, **circle_kw)), out, **run_kw)
        if "square" in experiments:
            groups["square"] = E.run_all(own(E.square_suite(kinds, table_image=table,
                                                            half_period_s=getattr(args, "hold", 0.75))), out, **run_kw)
        if "robustness" in experiments:
            groups["robustness"] = E.run_all(own(E.robustness_suite(kinds, **circle_kw)), out, **run_kw)
    except (hil.HilError, hilmux.MuxError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        if mux is not None and mux.session is not None and mux.session.error:
            print(f"error: {mux.session.error}", file=sys.stderr)
        if mux is not None:
            mux.close()
            print(hilmux.summary(mux.history), file=sys.stderr)
        return 1
    finally:
        if mux is not None:
            mux.close()
    backend = (f"the emulated board (`{emu.image.name}` on QEMU {emu.machine}, "
               f"over its UART through `beearm.wire.mux`)" if emu is not None else
               f"a board on `{args.port}` (through `beearm.wire.mux`)" if mux is not None else
               f"a controller on `{args.port}`" if getattr(args, "port", None) else
               "`build/cosim/fw-cosim`: the firmware's MMIO HAL on a Verilator model of the shipped "
               "core Verilog, co-simulated (docs/cosim.md)" if getattr(args, "controller", None) == hil.COSIM
               else None)
    if backend:
        for rs in groups.values():
            for r in rs:
                r.meta["controller_backend"] = backend
    index = report.write_report(out, circle=groups.get("circle"), square=groups.get("square"),
                                robustness=groups.get("robustness"), render=not args.no_render,
                                command="beearm " + " ".join(sys.argv[1:]))
    print(f"report: {index}  ({time.monotonic() - t0:.1f} s)")
    if groups.get("circle") and groups.get("square"):
        print(report.summary_table(groups["circle"], groups["square"]))
        print()
        print(compare.committed_summary())
        print()
        if compare.PRODUCTION.exists():  # an unfinished production study says how far it is
            print(compare.committed_summary(compare.PRODUCTION))
            print()
    for name, fmt in (("circle", report.circle_table), ("square", report.square_table),
                        ("robustness", report.robustness_table)):
        if groups.get(name):
            print(fmt(groups[name]))
            print()
    if mux is not None:
        print(hilmux.summary(mux.history))
    return 0


def _with_tables(specs, which: str, explicit: str | None, board: bool):
    """Give each run its table and record where it came from (the report says it).

    ``explicit`` (--table): that image for the one kind.  ``which = "tuned"``: the committed
    ``beearm tune`` output for the run's kind (tables.TUNED_FILES), downloaded at tick 1.
    ``which = "default"``: the firmware's compiled-in default — downloaded anyway to a
    board (``board``), which booted one table and outlives its runs."""

    for s in specs:
        if explicit is not None:
            s.meta["table_source"] = str(explicit)
            continue
        if which == "tuned":
            path = tables.TUNED_FILES[s.kind]
        elif board:
            path = tables.DEFAULT_FILES[s.kind]
        else:
            continue  # SIL: fw-host boots with the compiled-in default of the run's kind
        s.table_image = tables.build(path)
        s.meta["table_source"] = path.relative_to(ROOT).as_posix()
        s.meta["table_provenance"] = tables.file_header(path) if which == "tuned" else ""
    return specs


def _controller_kw(args) -> tuple[dict, "hilmux.HilMux | None"]:
    """hil.run keywords for the controller: SIL (fw-host started here), a board on one
    serial line (--port: host link and plant through beearm.wire.mux), or split mode
    (--port with --plant-port: the controller connects its own plant link there)."""
    port = getattr(args, "port", None)
    plant_port = getattr(args, "plant_port", 0) or 0
    if port is None:
        return {"controller": getattr(args, "controller", None), "plant_port": plant_port}, None
    if plant_port:
        return {"serial_port": port, "plant_port": plant_port}, None
    mux = hilmux.HilMux(port, getattr(args, "baud", None) or hilmux.BAUD)
    return {"on_plant_ready": mux, "plant_port": 0}, mux


def cmd_hil(args) -> int:
    exps = ("circle", "square", "robustness") if args.experiment == "all" else (args.experiment,)
    return _run(args, exps)


def cmd_demo(args) -> int:
    args.kinds = ",".join(hil.CONTROLLERS)
    return _run(args, ("circle", "square"))


def _common(p) -> None:
    p.add_argument("--tables", choices=("tuned", "default"), default="tuned",
                   help="tuned: the committed `beearm tune` tables (host/beearm/data/tuned_*.toml, "
                        "downloaded before the run; default); default: the firmware's "
                        "compiled-in hand-picked tables (host/beearm/data/default_*.toml)")
    p.add_argument("--radius", type=float, default=40.0, help="circle radius, mm")
    p.add_argument("--period", type=float, default=4.0, help="s per turn")
    p.add_argument("--hold", type=float, default=0.75, help="square wave: s each level is held (Fig. 10: 0.75)")
    p.add_argument("--out", default=str(BUILD / "report"), help="report and logs directory")
    p.add_argument("--no-render", action="store_true", help="skip the MuJoCo rendering")


def register(sub) -> None:
    p = sub.add_parser("hil", help="run the paper's experiments SIL (fw-host) or HIL (serial) against MuJoCo")
    p.add_argument("--experiment", choices=("circle", "square", "robustness", "all"), default="circle")
    p.add_argument("--kinds", default=",".join(hil.CONTROLLERS), help="comma list: pid,fuzzy_pid,fopid")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--controller", help="SIL controller executable (default: build/fw-host, built on demand), "
                                        "or 'cosim': the firmware's MMIO HAL on the Verilated core "
                                        "(build/cosim/fw-cosim, docs/cosim.md)")
    g.add_argument("--port", help="serial device or pyserial URL (socket://127.0.0.1:PORT) of a board in HIL "
                                  "mode: host link and plant on one line (HIL)")
    g.add_argument("--emulate", metavar="IMAGE",
                   help="the board image on an emulated Cortex-A9 (QEMU; beearm emulate): freertos, baremetal "
                        "or an ELF path; runs as --port on its UART")
    p.add_argument("--baud", type=int, default=hilmux.BAUD,
                   help=f"board mode: baud rate of --port (default {hilmux.BAUD}, the HIL image's UART rate)")
    p.add_argument("--plant-port", type=int, default=0,
                   help="split mode with --port: the controller connects its own plant link to this port "
                        "(--port is then its host link only)")
    p.add_argument("--table", help="table image (.bin) to download before the run (one kind)")
    _common(p)
    p.set_defaults(func=cmd_hil)
    d = sub.add_parser("demo", help="circle and square-wave experiments for PID, fuzzy-PID, ABC-fuzzy FOPID "
                                    "→ build/report")
    _common(d)
    d.set_defaults(func=cmd_demo, controller=None, port=None, plant_port=0, table=None, emulate=None)
