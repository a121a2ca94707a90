"""``beearm ik table3``: the paper's Table 3 round trip, printed in the layout of Table 4.

For each of the ten Table 3 patterns q: T = fk(q), then the IK solution nearest to q
(seeded with q, as a controller seeds with the current joints; ``--no-seed`` seeds with
the zero configuration instead), for the Python reference and for the C firmware solver
(libbeearm via ctypes).  Columns: the solution (deg, 3 decimals as in the paper), the
number of in-limit solutions, max |Δθ| against the pattern (deg), the FK→IK→FK position
error (mm) and orientation error (rad), and for comparison the paper's own Table 4
max |Δθ| (deg; pattern 9 is the elbow-straight singularity where the paper's solver
fails).  Exit status 1 if any round trip misses 1e-9 mm / 1e-9 rad.
"""

from __future__ import annotations

import argparse

import numpy as np

from beearm.arm import kinematics as K
from beearm.native import kinematics as KC

# Paper Table 4 (the paper's IK results for the Table 3 patterns, degrees): comparison only.
PAPER_TABLE4_DEG: tuple[tuple[float, ...], ...] = (
    (-60.006, -60.004, -60.014, 40.004, 49.994, 60.003),
    (-69.989, -69.993, -69.988, 49.997, -60.005, -69.996),
    (-45.001, -25.002, -35.002, 85.001, -64.999, -35.001),
    (49.999, 60.002, 69.998, 69.999, 60.001, 5.001),
    (59.999, -50.001, 79.999, 60.001, 49.998, 19.999),
    (-19.994, -75.011, 40.002, 30.004, 9.999, -25.002),
    (15.001, 20.001, 25.004, 29.999, 34.999, 45.001),
    (25.000, 30.001, 35.004, 40.000, 44.997, 49.999),
    (10.099, 20.193, 25.124, -0.458, 0.092, -9.757),
    (-29.998, -14.996, 9.991, 19.995, 45.010, -19.996),
)

POSE_TOL_MM = 1e-9
POSE_TOL_RAD = 1e-9


def round_trip(solver: str, seeded: bool = True) -> list[dict]:
    """One row per pattern: solution, count, errors (raises nothing: errors are rows)."""
    ik = K.ik if solver == "python" else KC.c_ik
    fk = K.fk if solver == "python" else KC.c_fk
    rows = []
    for k, q in enumerate(K.table3_rad()):
        T = fk(q)
        seed = q if seeded else np.zeros(6)
        row = {"pattern": k + 1, "q": q}
        try:
            sols = ik(T, seed)
        except K.KinematicsError as exc:
            row["error"] = f"{type(exc).__name__}: {exc}"
            rows.append(row)
            continue
        sol = sols[0]
        dp, dr = K.pose_error(fk(sol), T)
        row.update(
            sol=sol,
            n=len(sols),
            dq_deg=float(np.degrees(np.max(np.abs(sol - q)))),
            found=min(float(np.max(np.abs(s - q))) for s in sols),
            dp=dp,
            dr=dr,
        )
        rows.append(row)
    return rows


def _fmt_angles(vals) -> str:
    return " ".join(f"{v:9.3f}" for v in vals)


def format_table(title: str, rows: list[dict]) -> str:
    head = " ".join(f"{'θ' + str(i + 1) + ' (deg)':>9s}" for i in range(6))
    out = [title, f"{'':3s} {head} {'sols':>4s} {'max|Δθ| deg':>11s} {'pos err mm':>10s} "
           f"{'rot err rad':>11s} {'paper |Δθ|':>10s}"]
    for row in rows:
        paper = np.max(np.abs(np.array(PAPER_TABLE4_DEG[row["pattern"] - 1]) - np.degrees(row["q"])))
        if "error" in row:
            out.append(f"{row['pattern']:3d} {row['error']}")
            continue
        out.append(
            f"{row['pattern']:3d} {_fmt_angles(np.degrees(row['sol']))} {row['n']:4d} "
            f"{row['dq_deg']:11.1e} {row['dp']:10.1e} {row['dr']:11.1e} {paper:10.3f}"
        )
    return "\n".join(out)


def rows_ok(rows: list[dict], need_pattern: bool = True) -> bool:
    """Every round trip within tolerance (and, if need_pattern, the pattern among the solutions)."""
    return all(
        "error" not in r
        and r["dp"] <= POSE_TOL_MM
        and r["dr"] <= POSE_TOL_RAD
        and (r["found"] <= 1e-9 or not need_pattern)
        for r in rows
    )


def cmd_table3(args: argparse.Namespace) -> int:
    seeded = not args.no_seed
    head = " ".join(f"{'θ' + str(i + 1) + ' (deg)':>9s}" for i in range(6))
    print("Table 3 — test patterns (paper)")
    print(f"{'':3s} {head}")
    for k, q in enumerate(K.TABLE3_DEG):
        print(f"{k + 1:3d} {_fmt_angles(q)}")
    print()
    seed_txt = "seeded with the pattern" if seeded else "seeded with the zero configuration"
    ok = True
    solvers = ["python", "c"] if args.solver == "both" else [args.solver]
    for solver in solvers:
        name = "Python reference (beearm.arm.kinematics)" if solver == "python" else "C firmware (libbeearm bk_ik)"
        rows = round_trip(solver, seeded)
        print(format_table(f"Table 4 layout — {name}, FK→IK nearest solution, {seed_txt}", rows))
        # Unseeded, pattern 9 (elbow straight) has a continuum of solutions: the pattern is
        # one member, not necessarily the one returned, so only the pose is checked then.
        good = rows_ok(rows, need_pattern=seeded)
        ok &= good
        what = "pattern among the solutions" if seeded else "pose only"
        print(f"    {'all ten round trips within' if good else 'FAILED: not all within'} "
              f"{POSE_TOL_MM:g} mm / {POSE_TOL_RAD:g} rad ({what})\n")
    return 0 if ok else 1


def register(subparsers) -> None:
    ik = subparsers.add_parser("ik", help="inverse kinematics tools")
    sub = ik.add_subparsers(dest="ik_command", metavar="IK_COMMAND")
    t3 = sub.add_parser(
        "table3",
        help="paper Table 3 patterns, FK→IK round trip in Table 4's layout (Python and C)",
        description=__doc__.split("\n\n")[1],
    )
    t3.add_argument("--solver", choices=("python", "c", "both"), default="both")
    t3.add_argument("--no-seed", action="store_true", help="seed with zeros instead of the pattern")
    t3.set_defaults(func=cmd_table3)
    ik.set_defaults(func=lambda args: (ik.print_help(), 2)[1])
