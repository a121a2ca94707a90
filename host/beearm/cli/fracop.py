"""``beearm fracop …``: design fractional operators and (re)measure their accuracy table.

    beearm fracop design 0.6 --kind integral --ts 1e-3     quantised coefficients (JSON)
    (also: python -m beearm.cli.fracop fracop ...)
    beearm fracop table [--write]                          the accuracy table of
                                                           docs/control.md, measured on the
                                                           C operator (bit-exact with Python)
"""

from __future__ import annotations

import argparse
import json

from beearm.control import fracop
from beearm.native import ctrl as ctrl_native
from beearm.paths import DOCS


def _design(args) -> int:
    kind = fracop.INTEGRAL if args.kind == "integral" else fracop.DERIVATIVE
    try:
        c = fracop.design(args.order, args.ts, kind, n_sections=args.sections, wb=args.wb)
    except ValueError as exc:
        print(f"error: {exc}")
        return 2
    print(json.dumps({**c.as_dict(), "K": fracop.effective_k(c)}, indent=2))
    return 0


def _table(args) -> int:

    rows = fracop.accuracy_table(ts=args.ts, runner=ctrl_native.fracop_run)
    print(fracop.accuracy_markdown(rows, args.ts))
    bad = [r for r in rows if r[2] > fracop.ACCURACY_BOUND[0] or r[3] > fracop.ACCURACY_BOUND[1]]
    if args.write:
        changed = fracop.write_accuracy_table(DOCS / "control.md", rows, args.ts)
        print("wrote docs/control.md" if changed else "docs/control.md already current")
    return 1 if bad else 0


def register(sub) -> None:
    p = sub.add_parser("fracop", help="fractional operators s^q: design, accuracy table")
    s = p.add_subparsers(dest="fracop_cmd", metavar="ACTION", required=True)
    d = s.add_parser("design", help="quantised coefficients of D^q or D^-q")
    d.add_argument("order", type=float, help="q (μ or λ) in [0.05, 1.95]")
    d.add_argument("--kind", choices=["integral", "derivative"], required=True)
    d.add_argument("--ts", type=float, default=1e-3, help="sample period, s")
    d.add_argument("--sections", type=int, default=None, help="default: fracop.default_sections(ts)")
    d.add_argument("--wb", type=float, default=fracop.DEFAULT_WB, help="lower band edge, rad/s")
    d.set_defaults(func=_design)
    t = s.add_parser("table", help="measure the worst-case accuracy table (q = 0.1..1.9)")
    t.add_argument("--ts", type=float, default=1e-3)
    t.add_argument("--write", action="store_true", help="rewrite the table in docs/control.md")
    t.set_defaults(func=_table)


def main(argv: list[str] | None = None) -> int:
    """``python -m beearm.cli.fracop fracop …`` — the same commands without the full CLI."""

    ap = argparse.ArgumentParser(prog="python -m beearm.cli.fracop")
    register(ap.add_subparsers(dest="command", required=True))
    args = ap.parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    import sys

    sys.exit(main())
