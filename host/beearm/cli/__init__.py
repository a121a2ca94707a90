"""``beearm`` — one command for tuning, flashing, kinematics and experiments.

Each concept module that offers commands exposes ``register(subparsers)``, adding its
sub-command(s) with ``set_defaults(func=...)``; the function gets the parsed arguments
and returns the process exit code.  Add the module to COMMAND_MODULES to wire it in.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from beearm import __version__

COMMAND_MODULES: list[str] = [
    "beearm.cli.ik",
    "beearm.cli.fracop",
    "beearm.cli.export",
    "beearm.cli.flash",
    "beearm.cli.hil",
    "beearm.cli.proto",
    "beearm.cli.tune",
    "beearm.cli.emulate",
    "beearm.cli.probe",
    "beearm.cli.compare",
    "beearm.cli.identify",
]


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="beearm", description=__doc__.split("\n")[0].replace("``", ""))
    ap.add_argument("--version", action="version", version=f"beearm {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    if not getattr(args, "func", None):
        ap.print_help()
        return 2
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
