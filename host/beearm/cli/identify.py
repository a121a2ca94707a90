"""``beearm identify``: feedforward parameters by identification (issue #13).

    beearm identify [--port DEV [--baud N] | --emulate IMAGE | (default) SIL]
                    --out ff.toml [--merge tuned_fopid.toml] [--plant-params FILE]
                    [--excitation full|quick] [--payload-scale X] [--friction-scale X]
                    [--band-vel RAD_S] [--logs DIR] [--from-logs DIR] [--versus-model]

Runs the exciting trajectories (static poses, per-joint sweeps; beearm.rig.identify) in
closed loop through the hil runner against the MuJoCo plant — with the SIL controller
(build/fw-host, default), the emulated board (--emulate) or a board in HIL mode (--port)
— fits the feedforward model by least squares, prints the conditioning report and
writes the [feedforward] section (alone, or merged into --merge's controller file) for
``beearm export``.  docs/identification.md.

Exit codes: 0 written; 1 the runs or the fit failed (stderr says why); 2 usage.
"""

from __future__ import annotations

import sys
from pathlib import Path

from beearm.paths import BUILD
from beearm.rig import emulate, hil
from beearm.rig import identify as I
from beearm.sim import params as plant_params
from beearm.wire import mux as hilmux

UNITS = """units: angles rad, speeds rad/s, duties fractions of full scale (±1).  Written
[feedforward] (lists of six, joint 1 first): gravity = six rows [m kg, hx hy hz kg·m]
(h = m·c, D-H frame i, metres); ff_tau duty/(N·m) (known: R/(Kt·G·V_bus) from
--plant-params, or --merge's ff_tau); ff_v duty·s/rad; ff_c duty; ff_c_vel rad/s
(fixed); ff_a duty·s²/rad."""


def _known(args, p) -> tuple:
    """ff_tau and ff_c_vel taken as known: --merge's [feedforward] if it has them, else
    the datasheet values of the plant file."""
    ds = I.datasheet(p)
    ff_tau, ff_c_vel = ds["ff_tau"], ds["ff_c_vel"]
    if args.merge:
        try:
            ff = I.read_feedforward(Path(args.merge))
        except I.IdentifyError:
            ff = {}
        ff_tau = ff.get("ff_tau", ff_tau)
        ff_c_vel = ff.get("ff_c_vel", ff_c_vel)
    if args.ff_c_vel is not None:
        ff_c_vel = [args.ff_c_vel] * len(ff_c_vel)
    return ff_tau, ff_c_vel


def _run_kw(args):
    if args.port is None:
        return {"controller": args.controller}, None
    mux = hilmux.HilMux(args.port, args.baud)
    return {"on_plant_ready": mux}, mux


def cmd_identify(args) -> int:
    try:
        p = plant_params.load(args.plant_params)
    except (plant_params.PlantParamsError, OSError) as exc:
        print(f"error: --plant-params: {exc}", file=sys.stderr)
        return 1
    ff_tau, ff_c_vel = _known(args, p)
    try:
        if args.from_logs:
            logs = sorted(Path(args.from_logs).glob("identify-*.npz"))
            if not logs:
                print(f"error: no identify-*.npz logs in {args.from_logs}", file=sys.stderr)
                return 1
            results = [hil.load(x) for x in logs]
            how = f"refit of {len(logs)} logs in {_shown(args.from_logs)}"
        else:
            kind, image = I.controller_table(Path(args.merge) if args.merge else None)
            specs = I.excitation(args.excitation, kind=kind, table_image=image, seed=args.seed,
                                 payload_scale=args.payload_scale, friction_scale=args.friction_scale)
            results, how = _run(args, specs)
            if results is None:
                return 1
        f = I.identify(results, p, ff_tau=ff_tau, ff_c_vel=ff_c_vel, band_vel=args.band_vel)
    except (I.IdentifyError, hil.HilError, hilmux.MuxError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    command = "beearm " + " ".join(sys.argv[1:]) if sys.argv[1:2] == ["identify"] else "beearm identify"
    header = (f"[feedforward] identified by `{command}`\n{how}; rank {f.rank}/{f.n_params}, "
              f"condition number {f.cond:.3g}, residual RMS (duty) "
              + " ".join(f"{x:.2e}" for x in f.residual_rms))
    try:
        out = I.write(f, Path(args.out), Path(args.merge) if args.merge else None, header=header)
    except I.IdentifyError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"error: cannot write {args.out}: {exc.strerror}", file=sys.stderr)
        return 1
    text = f"{how}\n{f.report()}\n"
    if args.versus_model:
        text += I.versus_model(f, p, payload_scale=args.payload_scale, friction_scale=args.friction_scale) + "\n"
    report = out.with_suffix(".report.txt")
    report.write_text(f"$ {command}\n{text}", encoding="utf-8")
    print(text + f"wrote {out} (report {report})")
    return 0


def _run(args, specs):
    emu = None
    if args.emulate:
        try:
            emu = emulate.Emulator(args.emulate, wait_ready=True)
        except emulate.EmulatorError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return None, ""
        args.port = emu.url
    try:
        run_kw, mux = _run_kw(args)
        try:
            results = I.run_excitation(specs, Path(args.logs), **run_kw)
        finally:
            if mux is not None:
                mux.close()
    finally:
        if emu is not None:
            emu.close()
    what = (f"the emulated board ({args.emulate})" if emu is not None else f"the board on {args.port}"
            if args.port else "SIL (fw-host)")
    ticks = sum(s.ticks for s in specs)
    return results, (f"{args.excitation} excitation, {ticks / 1000:.0f} s of plant time on {what}, "
                     f"payload ×{args.payload_scale:g}, friction ×{args.friction_scale:g}; logs in {_shown(args.logs)}")


def _shown(path) -> str:
    """``path`` relative to the working directory when it is inside it (reports, headers)."""
    p = Path(path).resolve()
    try:
        return p.relative_to(Path.cwd()).as_posix()
    except ValueError:
        return str(path)


def register(sub) -> None:
    p = sub.add_parser("identify", help="identify the feedforward parameters (gravity, friction, back-EMF, "
                                         "inertia) on the plant → [feedforward] for beearm export",
                       description=__doc__.split("\n\n")[2], epilog=UNITS)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--controller", help="SIL controller executable (default build/fw-host, built on demand)")
    g.add_argument("--port", help="serial device or pyserial URL of a board in HIL mode (host link and plant "
                                  "share its line)")
    g.add_argument("--emulate", metavar="IMAGE", help="the board image on the emulated Cortex-A9 "
                                                      "(freertos, baremetal or an ELF path)")
    p.add_argument("--baud", type=int, default=hilmux.BAUD, help=f"baud rate of --port (default {hilmux.BAUD})")
    p.add_argument("--out", required=True, help="parameter file to write (TOML): [feedforward] alone, or merged")
    p.add_argument("--merge", help="controller parameter file (e.g. host/beearm/data/tuned_fopid.toml): its "
                                   "controller runs the excitation and the output is this file with the "
                                   "identified [feedforward] (its own ff_tau / ff_c_vel, if any, are kept "
                                   "as the known values)")
    p.add_argument("--plant-params", help="plant parameter file (default sim/data/plant.toml, what the SIL "
                                          "plant simulates): motor R, Kt, gear, V_bus for the known ff_tau, "
                                          "encoder counts per rad")
    p.add_argument("--excitation", choices=("full", "quick"), default="full",
                   help="full: 40 poses + sweeps at 0.2/0.5/1.0 rad/s (≈ 5 min plant time); quick: 12 poses "
                        "+ sweeps at 0.5/1.2 rad/s (≈ 2 min)")
    p.add_argument("--ff-c-vel", type=float, metavar="RAD_S",
                   help=f"the Coulomb ramp half-width fixed in the fit and written, rad/s (default: --merge's "
                        f"ff_c_vel, else {I.FF_C_VEL})")
    p.add_argument("--band-vel", type=float, default=I.BAND_VEL, metavar="RAD_S",
                   help=f"stiction band (default {I.BAND_VEL} rad/s): equations with |q̇| below it get a Coulomb "
                        f"term of their own (held joints, holds, sweep ends), ff_c is fitted from the sliding "
                        f"ones; 0 fits ff_c's ramp on every equation")
    p.add_argument("--seed", type=int, default=0, help="seed of the random static poses")
    p.add_argument("--payload-scale", type=float, default=1.0,
                   help="plant: × the nominal payload mass (0.3 kg at the tool; 2.667 = +0.5 kg)")
    p.add_argument("--friction-scale", type=float, default=1.0, help="plant: × every friction term")
    p.add_argument("--logs", default=str(BUILD / "identify"), help="directory for the runs' merged logs "
                                                                   "(default build/identify)")
    p.add_argument("--from-logs", metavar="DIR", help="no runs: refit the identify-*.npz logs in DIR")
    p.add_argument("--versus-model", action="store_true",
                   help="also compare with the MuJoCo model the plant simulates (g(q) at held-out poses in N·m, "
                        "base parameters, ff_v/ff_c/ff_a vs the datasheet, %%)")
    p.set_defaults(func=cmd_identify)
