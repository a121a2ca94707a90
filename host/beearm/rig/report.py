"""Report of the experiments: PNG plots (matplotlib, Agg), a MuJoCo rendering of the arm
on the circle, and ``index.md`` with the metrics tables (definitions: beearm.rig.metrics).

Plots: Fig. 10 (square wave per joint: angle relative to HOME_Q vs time, the set-point
and each controller), Fig. 11 (circle: commanded path and each controller's tool path
in the XY plane, by FK of the true joint angles), Fig. 12 (x/y/z tracking error vs
time), the scheduled gains of joint 2 along the circle.  The rendering replays the
logged joint angles of one circle run into the same MJCF the plant simulated (offscreen
``mujoco.Renderer``, MUJOCO_GL=egl, else osmesa); when neither backend works, the
report says so and has no rendering — never a placeholder image.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from beearm.rig import hil
from beearm.rig import metrics as M
from beearm.rig.hil import LABEL, RunResult
from beearm.sim.plant import Plant
from beearm.wire import codec as P

COLOURS = {"pid": "tab:blue", "fuzzy_pid": "tab:orange", "fopid": "tab:green"}


def _plt():
    os.environ.setdefault("MPLBACKEND", "Agg")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


# ----------------------------------------------------------------------------- plots

def plot_circle(results: list[RunResult], out: Path) -> list[Path]:
    plt = _plt()
    files = []
    fig, ax = plt.subplots(1, 2, figsize=(11, 5))
    circ = results[0].meta["circle"]
    for i, r in enumerate(results):
        t, p_cmd, e = M.cartesian_error(r.log, r.meta)
        p = p_cmd + e
        if i == 0:
            ax[0].plot(p_cmd[:, 0], p_cmd[:, 1], "k--", lw=1, label="commanded")
            ax[1].plot(t, p_cmd[:, 2], "k--", lw=1, label="commanded")
        ax[0].plot(p[:, 0], p[:, 1], color=COLOURS.get(r.spec.kind), lw=1, label=LABEL[r.spec.kind])
        ax[1].plot(t, p[:, 2], color=COLOURS.get(r.spec.kind), lw=1, label=LABEL[r.spec.kind])
    ax[0].set_aspect("equal")
    ax[0].set(xlabel="x (mm)", ylabel="y (mm)",
              title=f"Circle r = {circ['radius_mm']:g} mm, {circ['period_s']:g} s/turn (Fig. 11)")
    ax[1].set(xlabel="t (s)", ylabel="z (mm)", title="height of the tool")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    files.append(out / "fig11_circle.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for r in results:
        t, _, e = M.cartesian_error(r.log, r.meta)
        for k in range(3):
            ax[k].plot(t, e[:, k], color=COLOURS.get(r.spec.kind), lw=1, label=LABEL[r.spec.kind])
    for k, n in enumerate("xyz"):
        ax[k].set_ylabel(f"e_{n} (mm)")
        ax[k].grid(alpha=0.3)
    ax[0].legend(fontsize=8)
    ax[0].set_title("Tracking error, measured − commanded (Fig. 12)")
    ax[2].set_xlabel("t (s)")
    fig.tight_layout()
    files.append(out / "fig12_xyz_error.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for r in results:
        w = slice(int(r.meta["motion_tick"]), None)
        for k, g in enumerate(("kp", "ki", "kd")):
            ax[k].plot(r.log["time_s"][w], r.log[g][w, 1], color=COLOURS.get(r.spec.kind), lw=1,
                       label=LABEL[r.spec.kind])
    for k, (g, u) in enumerate((("Kp", "duty/rad"), ("Ki", "duty/(rad·s^λ)"), ("Kd", "duty·s^μ/rad"))):
        ax[k].set_ylabel(f"{g} ({u})")
        ax[k].grid(alpha=0.3)
    ax[0].legend(fontsize=8)
    ax[0].set_title("Scheduled gains of joint 2 along the circle (telemetry)")
    ax[2].set_xlabel("t (s)")
    fig.tight_layout()
    files.append(out / "gains_joint2.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    return files


def plot_square(results: list[RunResult], out: Path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(6, 1, figsize=(10, 12), sharex=True)
    q0 = np.asarray(results[0].spec.q0)
    for i, r in enumerate(results):
        t = r.log["time_s"]
        for j in range(6):
            if i == 0:
                ax[j].plot(t, r.log["q_target"][:, j] - q0[j], "k--", lw=1, label="set-point")
            ax[j].plot(t, r.log["q"][:, j] - q0[j], color=COLOURS.get(r.spec.kind), lw=1, label=LABEL[r.spec.kind])
    for j in range(6):
        ax[j].set_ylabel(f"q{j + 1} − q0 (rad)")
        ax[j].grid(alpha=0.3)
    ax[0].legend(fontsize=8, ncol=4)
    ax[0].set_title("Square-wave test per joint (Fig. 10)")
    ax[5].set_xlabel("t (s)")
    fig.tight_layout()
    path = out / "fig10_square.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


# ----------------------------------------------------------------------------- render

def render_circle(result: RunResult, out: Path, frames: int = 6, size=(320, 320)) -> tuple[Path | None, str]:
    """Montage of `frames` views of the arm along the circle; (path, note)."""
    notes = []
    for backend in ("egl", "osmesa"):
        try:
            return _render(result, out, frames, size, backend), f"rendered with MUJOCO_GL={backend}"
        except Exception as exc:  # a backend that is missing raises on import or on context
            notes.append(f"{backend}: {type(exc).__name__}: {exc}")
    return None, "no rendering: " + "; ".join(notes)


def _render(result: RunResult, out: Path, frames: int, size, backend: str) -> Path:

    # MUJOCO_GL is read when mujoco is imported: render in a child with the backend set.
    npz = result.npz_path
    if npz is None:
        raise RuntimeError("run has no saved log")
    path = out / "render_circle.png"
    code = (
        "import sys; from beearm.rig.report import _render_child; "
        f"_render_child({str(npz)!r}, {str(path)!r}, {frames}, {tuple(size)!r})"
    )
    env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend, MPLBACKEND="Agg")
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    if p.returncode != 0:
        raise RuntimeError(p.stderr.strip().splitlines()[-1] if p.stderr.strip() else f"rc {p.returncode}")
    return path


def _render_child(npz: str, path: str, frames: int, size) -> None:
    import mujoco


    log, meta = hil.load(Path(npz))
    plant = Plant(payload_scale=meta["payload_scale"], friction_scale=meta["friction_scale"])
    m, d = plant.model, plant.data
    h, w = size
    r = mujoco.Renderer(m, h, w)
    cam = mujoco.MjvCamera()
    circ = meta["circle"]
    c = np.asarray(circ["centre_mm"]) / 1000.0
    cam.lookat[:] = (c[0] * 0.5, c[1], c[2] * 0.55)
    cam.distance, cam.azimuth, cam.elevation = 1.15, 135.0, -15.0
    k0 = int(meta["motion_tick"])
    ks = np.linspace(k0, len(log["tick"]) - 1, frames).astype(int)
    p_cmd = M.positions_mm(log["q_target"][k0:][np.all(np.isfinite(log["q_target"][k0:]), axis=1)]) / 1000.0
    p_act = M.positions_mm(log["q"][k0:]) / 1000.0
    tiles = []
    for k in ks:
        d.qpos[:] = log["q"][k]
        mujoco.mj_forward(m, d)
        r.update_scene(d, cam)
        scn = r.scene
        for pts, rgba, rad in ((p_cmd[::40], (0.1, 0.1, 0.1, 1), 0.003),
                               (p_act[: k - k0 + 1: 20], (0.9, 0.2, 0.1, 1), 0.004)):
            for p in pts:
                if scn.ngeom >= scn.maxgeom:
                    break
                mujoco.mjv_initGeom(scn.geoms[scn.ngeom], mujoco.mjtGeom.mjGEOM_SPHERE,
                                    np.array([rad, 0, 0]), np.asarray(p, float), np.eye(3).ravel(),
                                    np.array(rgba, np.float32))
                scn.ngeom += 1
        tiles.append(r.render().copy())
    r.close()
    img = np.concatenate([np.concatenate(tiles[i:i + 3], axis=1) for i in range(0, len(tiles), 3)], axis=0)
    if img.std() < 1.0:
        raise RuntimeError("rendered image is blank")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.imsave(path, img)


# ----------------------------------------------------------------------------- tables

def _f(x, nd=2) -> str:
    if isinstance(x, float) and math.isinf(x):
        return "∞"
    return f"{x:.{nd}f}"


def circle_table(results: list[RunResult]) -> str:
    rows = ["| controller | Cartesian RMS (mm) | max (mm) | RMS x / y / z (mm) | joint RMS 1–6 (mrad) "
            "| effort RMS (duty) | energy (J) | saturated (%) | faults |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in results:
        m = M.metrics(r.log, r.meta)
        rows.append(
            f"| {LABEL[r.spec.kind]} | {_f(m['cart_rms_mm'])} | {_f(m['cart_max_mm'])} | "
            + " / ".join(_f(x) for x in m["axis_rms_mm"]) + " | "
            + " ".join(f"{1000 * x:.1f}" for x in m["joint_rms_rad"]) + f" | {_f(m['effort_rms'], 3)} | "
            f"{_f(m['energy_j'])} | {_f(m['saturation_pct'], 1)} | {_faults(m)} |")
    return "\n".join(rows)


def _faults(m) -> str:
    if not m["fault"]:
        return "none"

    return ", ".join(P.FAULT.name(f) for f in m["faults"]) or "FAULT"


def _joints(pj: dict, key: str, fmt) -> str:
    return " ".join(fmt(v[key]) for v in pj.values())


def square_table(results: list[RunResult]) -> str:
    rows = ["| controller | worst overshoot (%) | worst settling (s) | overshoot per joint 1–6 (%) "
            "| settling per joint 1–6 (s) | rise 10–90 % per joint 1–6 (s) | final error per joint 1–6 (mrad) "
            "| effort RMS per joint 1–6 (duty) | saturated per joint 1–6 (%) | windup per joint 1–6 (s) "
            "| joint RMS 1–6 (mrad) | saturated (%) | faults |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in results:
        m = M.metrics(r.log, r.meta)
        pj = m["per_joint"]
        rows.append(
            f"| {LABEL[r.spec.kind]} | {_f(m['overshoot_pct'], 1)} | {_f(m['settling_s'], 3)} | "
            + _joints(pj, "overshoot_pct", lambda x: _f(x, 1)) + " | "
            + _joints(pj, "settling_s", lambda x: _f(x, 3)) + " | "
            + _joints(pj, "rise_s", lambda x: _f(x, 3)) + " | "
            + _joints(pj, "final_err_rad", lambda x: f"{1000 * x:.2f}") + " | "
            + _joints(pj, "effort_rms", lambda x: _f(x, 3)) + " | "
            + _joints(pj, "saturation_pct", lambda x: _f(x, 1)) + " | "
            + _joints(pj, "windup_s", lambda x: _f(x, 3)) + " | "
            + " ".join(f"{1000 * x:.1f}" for x in m["joint_rms_rad"])
            + f" | {_f(m['saturation_pct'], 1)} | {_faults(m)} |")
    return "\n".join(rows)


def summary_table(circle: list[RunResult], square: list[RunResult]) -> str:
    """Per controller: the circle's Cartesian RMS / max next to the square wave's overshoot,
    2 % settling time and final error per joint (what ``beearm demo`` prints first)."""
    sq = {r.spec.kind: M.metrics(r.log, r.meta) for r in square}
    rows = ["| controller | circle RMS / max (mm) | circle duty Δ RMS J1–J6 (duty/tick) | overshoot J1–J6 (%) "
            "| settling J1–J6 (s) | final error J1–J6 (mrad) | faults |",
            "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in circle:
        c = M.metrics(r.log, r.meta)
        m = sq.get(r.spec.kind)
        if m is None:
            continue
        pj = m["per_joint"]
        rows.append(f"| {LABEL[r.spec.kind]} | {_f(c['cart_rms_mm'])} / {_f(c['cart_max_mm'])} | "
                    + " ".join(_f(x, 3) for x in c["duty_increment_rms"]) + " | "
                    + _joints(pj, "overshoot_pct", lambda x: _f(x, 1)) + " | "
                    + _joints(pj, "settling_s", lambda x: _f(x, 3)) + " | "
                    + _joints(pj, "final_err_rad", lambda x: f"{1000 * x:.2f}") + " | "
                    + ("none" if not (c["fault"] or m["fault"]) else f"{_faults(c)}; {_faults(m)}") + " |")
    return "\n".join(rows)


def robustness_table(results: list[RunResult]) -> str:
    rows = ["| controller | payload × | friction × | Cartesian RMS (mm) | max (mm) | effort RMS | saturated (%) | faults |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in results:
        m = M.metrics(r.log, r.meta)
        rows.append(f"| {LABEL[r.spec.kind]} | {r.spec.payload_scale:g} | {r.spec.friction_scale:g} | "
                    f"{_f(m['cart_rms_mm'])} | {_f(m['cart_max_mm'])} | {_f(m['effort_rms'], 3)} | "
                    f"{_f(m['saturation_pct'], 1)} | {_faults(m)} |")
    return "\n".join(rows)


def tables_statement(results: list[RunResult]) -> str:
    lines = []
    for r in results:
        meta = r.meta
        if meta["table"] == "compiled-in default":
            src = (f"the hand-picked default table `host/beearm/data/default_{r.spec.kind}.toml` (compiled into "
                   f"the firmware; `--tables default`)")
        elif meta.get("table_source"):
            src = f"`{meta['table_source']}`, downloaded by the runner before the motion"
            if meta.get("table_provenance"):
                src += " (" + "; ".join(meta["table_provenance"].splitlines()) + ")"
        else:
            src = "a table downloaded by the runner"
        ok = "matches" if meta["table_ok"] else "does **NOT** match"
        a = meta["table_active"]
        lines.append(f"- {LABEL[r.spec.kind]}: {src}; image CRC field 0x{meta['table_image_crc']:08x}; the "
                     f"firmware's active table read back after the run (kind {a['kind'] if a else '?'}, "
                     f"{a['len'] if a else '?'} bytes, TABLE_CRC 0x{a['crc'] if a else 0:08x}) {ok} the "
                     f"expected image")
    if any(r.meta["table"] == "compiled-in default" for r in results):
        lines += ["", "The default tables are hand-picked starting points (docs/tables.md), not tuned: "
                      "differences between the controllers below say nothing about the paper's "
                      "claim for the ABC-tuned FOPID."]
    if any("tuned_" in (r.meta.get("table_source") or "") for r in results):
        lines += ["", "The tuned tables come from `beearm tune` with the same optimiser, seed and "
                      "evaluation budget for all three controllers (the commands above, re-runnable); "
                      "fitness = eq. 13 on the training set of docs/abc.md, which does not contain "
                      "this report's circle — it is a test case for the tuned controllers."]
    lines.append("")
    lines.append("(TABLE_CRC is the active image's own CRC-32 field, which the firmware checked "
                 "when it accepted the image: it identifies the table; kind and length are "
                 "compared as well.)")
    return "\n".join(dict.fromkeys(lines))


def write_report(out: Path, *, circle: list[RunResult], square: list[RunResult] | None = None,
                 robustness: list[RunResult] | None = None, render: bool = True, command: str = "") -> Path:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    md = ["# beearm SIL report", ""]
    if command:
        md += [f"Command: `{command}`", ""]
    circle = circle or []
    runs = circle + (square or []) + (robustness or [])
    controller = ", ".join(sorted({r.meta.get("controller_backend", "`build/fw-host`, the same C as the board")
                                   for r in runs})) or "`build/fw-host`, the same C as the board"
    md += [
        f"Lockstep software-in-the-loop: the firmware ({controller}) "
        "against the MuJoCo plant (`beearm.sim`), Ts = 1 ms; every tick logged "
        "(docs/experiments.md has the log format and the metric definitions).  Plant backend: "
        + ", ".join(sorted({f"`{r.meta.get('plant_backend', '?')}`" for r in
                           circle + (square or []) + (robustness or [])}))
        + " (`fast` = sim/cplant/plant_fast.c, `python` = beearm.sim.server; same model and "
        "arithmetic, tested to give the same log).", "",
        "## Tables used", "", tables_statement(circle + (square or []) + (robustness or [])), "",
    ]
    if circle and square:
        md += ["## Summary", "", "Circle tracking next to the square wave's step figures per joint "
               "(definitions: `beearm.rig.metrics`; targets of the engineer criterion, docs/abc.md: circle "
               "RMS 0.1 mm, duty chatter (RMS of the tick-to-tick duty change) ≤ 0.01, overshoot ≤ 2 %, "
               "2 % settling ≤ 0.3 s, final error ≤ 0.5 mrad).", "",
               summary_table(circle, square), ""]
    if circle:
        md += _circle_section(circle, out, render)
    if square:
        md += ["## Square wave per joint (Fig. 10)", "",
               f"Steps of ±{square[0].meta['amplitude']:g} rad about q0, each held "
               f"{square[0].meta['half_period_s']:g} s, one joint after another.  Overshoot and "
               "settling (2 % band, at least 1 mrad; ∞ = still outside it when the next step came), "
               "rise (10–90 %), final error (mean of the last 50 ms of the hold) and windup (s saturated "
               "towards the step past the target) per step; the table gives each joint's worst step, "
               "effort RMS and saturation over the joint's steps (definitions: `beearm.rig.metrics`).", "",
               square_table(square), "", f"![fig10]({plot_square(square, out).name})", ""]
    if robustness:
        md += ["## Robustness (payload and friction ±50 %)", "", robustness_table(robustness), ""]
    md += ["## Logs", "", "Merged per-tick logs (`.npz`, `beearm.rig.hil.load`) next to this file: "
           + ", ".join(f"`{r.npz_path.name}`" for r in circle + (square or []) + (robustness or [])
                       if r.npz_path is not None), ""]
    index = out / "index.md"
    index.write_text("\n".join(md))
    return index


def _circle_section(circle: list[RunResult], out: Path, render: bool) -> list[str]:
    c0 = circle[0]
    circ = c0.meta["circle"]
    md = [
        "## Circle (Figs. 11, 12)", "",
        f"Start pose q0 = {tuple(round(x, 3) for x in c0.spec.q0)} rad; circle in the XY plane, centre "
        f"{tuple(round(x, 1) for x in circ['centre_mm'])} mm, radius {circ['radius_mm']:g} mm, "
        f"{circ['period_s']:g} s per turn, {circ['turns']} turn(s), tool orientation of q0 held "
        f"(rpy {tuple(round(x, 3) for x in circ['rpy_rad'])} rad).  Metrics from the motion command "
        f"(tick {c0.meta['motion_tick']}) to the end of the run ({c0.spec.ticks} ticks).", "",
        circle_table(circle), "",
    ]
    files = plot_circle(circle, out)
    md += [f"![{f.stem}]({f.name})" for f in files] + [""]
    if render:
        pick = next((r for r in circle if r.spec.kind == "fopid"), circle[0])
        path, note = render_circle(pick, out)
        md += ["### Rendering", ""]
        if path is not None:
            md += [f"The arm along the circle ({LABEL[pick.spec.kind]} run; black: commanded path, red: "
                   f"the tool's path so far), {note}.", "", f"![render]({path.name})", ""]
        else:
            md += [f"Rendering skipped — {note}.", ""]
    return md
