"""Cost of one six-joint control tick: ABC-fuzzy FOPID, fuzzy-PID, PID.

Builds fw/bench/bench_ctrl.c against the host build of the core (same flags as
``make -C fw VARIANT=host``: gcc -O3), runs it natively (ns per tick: median of 7 runs of
200 000 ticks) and under ``valgrind --tool=callgrind --toggle-collect=bk_ctrl_step``
(instructions per tick, inclusive of the fuzzy scheduler and the operators; repeatable to
the instruction).  Also the ctypes batch path (``bk_ctrl_run``, what host tools use) and
the pure-Python reference, per tick.  Inputs: the compiled-in default tables.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

TITLE = "Control tick (six joints): PID, fuzzy-PID, ABC-fuzzy FOPID"
ROOT = Path(__file__).resolve().parents[2]
# (kind, label, n_sections override or None = the committed default parameter file's)
# FOPID as committed, and with 6 sections per operator to show what accuracy margin costs.
# "+ff": the same table with the datasheet feedforward (beearm.sim.inertial: the MuJoCo
# links' θ_g and the motor/gearhead gains), bk_ff_step counted with bk_ctrl_step.
CASES = [(3, "ABC-fuzzy FOPID", None), (3, "ABC-fuzzy FOPID + feedforward", "+ff"), (3, "ABC-fuzzy FOPID", 6),
         (2, "fuzzy-PID", None), (2, "fuzzy-PID + feedforward", "+ff"), (1, "PID", None),
         (1, "PID + feedforward", "+ff")]
TARGET_A9_FF = 8000  # issue 13: the whole FOPID tick with feedforward on the Cortex-A9
KIND_FILE = {1: "pid", 2: "fuzzy_pid", 3: "fopid"}
TARGET_INSTR = 4000
CFLAGS = ["-std=c11", "-O3", "-g", "-Wall", "-Wextra", "-Werror"]  # as fw/Makefile builds the core


def _build(out: Path) -> Path:
    from beearm.native import build

    lib = build("host") / "libbeearm.a"
    exe = out / "bench_ctrl"
    subprocess.run(["gcc", *CFLAGS, "-I", str(ROOT / "fw" / "include"),
                    str(ROOT / "fw" / "bench" / "bench_ctrl.c"), str(lib), "-o", str(exe), "-lm"],
                   check=True, capture_output=True, text=True)
    return exe


ARM_CFLAGS = ["-std=c11", "-O3", "-mcpu=cortex-a9", "-mfpu=neon", "-mfloat-abi=hard", "-static"]


def _build_arm(out: Path) -> Path | None:
    """The same driver for the HPS (armhf variant flags), or None without the toolchain."""
    if not (shutil.which("arm-linux-gnueabihf-gcc") and shutil.which("qemu-arm-static")):
        return None
    from beearm.native import build

    lib = build("armhf") / "libbeearm.a"
    exe = out / "bench_ctrl_arm"
    subprocess.run(["arm-linux-gnueabihf-gcc", *ARM_CFLAGS, "-I", str(ROOT / "fw" / "include"),
                    str(ROOT / "fw" / "bench" / "bench_ctrl.c"), str(lib), "-o", str(exe), "-lm"],
                   check=True, capture_output=True, text=True)
    return exe


def _arm_count(exe: Path, kind: int, ticks: int, image: Path, tmp: Path) -> int:
    """Guest instructions executed by the whole program under qemu -singlestep (one
    instruction per translation block, each logged once by -d exec,nochain)."""
    log = tmp / "qemu.log"
    subprocess.run(["qemu-arm-static", "-singlestep", "-d", "exec,nochain", "-D", str(log),
                    str(exe), str(kind), str(ticks), "1", str(image)], check=True,
                   capture_output=True, text=True)
    n = 0
    with open(log, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 24), b""):
            n += chunk.count(b"Trace ")
    log.unlink()
    return n


def _image(kind: int, sections, tmp: Path) -> tuple[Path, int]:
    """The default parameter file of kind as an image file, optionally with n_sections set
    ('auto' = beearm.control.fracop.default_sections(ts)); returns (path, sections used)."""
    from beearm import tables
    from beearm.control import fracop

    p = tables.load_params(tables.DEFAULT_FILES[KIND_FILE[kind]])
    if sections == "+ff":
        from beearm.sim import inertial

        p["feedforward"] = inertial.feedforward_section()
        sections = None
    if sections is not None:
        n = fracop.default_sections(p["ts"]) if sections == "auto" else int(sections)
        p.setdefault("defaults", {})["n_sections"] = n
        for j in p.get("joint", []):
            j.pop("n_sections", None)
    t = tables.from_params(p)
    path = tmp / f"table.{kind}.{sections}.{'ff' if 'feedforward' in p else ''}.bin"
    path.write_bytes(tables.encode(t))
    n = t.joints[0]["controller"]["integral.n_sections"]
    return path, n


def _native_ns(exe: Path, kind: int, image: Path) -> tuple[float, float]:
    out = subprocess.run([str(exe), str(kind), "200000", "7", str(image)], check=True,
                         capture_output=True, text=True).stdout
    m = re.search(r"ns_per_tick=([\d.]+) min=([\d.]+)", out)
    return float(m.group(1)), float(m.group(2))


def _callgrind(exe: Path, kind: int, ticks: int, image: Path, tmp: Path) -> int:
    """Instructions executed inside bk_ctrl_step and bk_ff_step (inclusive) over ``ticks`` ticks."""
    outf = tmp / f"cg.{image.name}.{ticks}"
    subprocess.run(["valgrind", "--tool=callgrind", "--toggle-collect=bk_ctrl_step", "--toggle-collect=bk_ff_step",
                    f"--callgrind-out-file={outf}", str(exe), str(kind), str(ticks), "1", str(image)],
                   check=True, capture_output=True, text=True)
    text = outf.read_text()
    total = int(re.search(r"^(?:summary|totals):\s+(\d+)", text, re.M).group(1))
    ann = subprocess.run(["callgrind_annotate", "--inclusive=yes", str(outf)], check=True,
                         capture_output=True, text=True).stdout
    m = re.search(r"^\s*([\d,]+)\s.*:bk_fuzzy_schedule\s", ann, re.M)
    fuzzy = int(m.group(1).replace(",", "")) if m else 0
    m = re.search(r"^\s*([\d,]+)\s.*:bk_ff_step\s", ann, re.M)
    ff = int(m.group(1).replace(",", "")) if m else 0
    return total, fuzzy, ff


def _python_paths(image: Path, ticks: int) -> tuple[float, float]:
    """µs per tick: the ctypes batch (bk_ctrl_run) and the pure-Python reference."""
    from beearm import tables
    from beearm.control import ctrl
    from beearm.native import ctrl as ctrl_native

    t = tables.parse(image.read_bytes())
    cfg = ctrl.config_from_table(t)
    r = np.random.default_rng(0)
    tgt = (r.integers(0, 1 << 15, size=(ticks, 6))).astype(np.int64)
    meas = tgt - r.integers(-300, 700, size=(ticks, 6))
    nat = ctrl_native.NativeCtrl(cfg)
    t0 = time.perf_counter()
    nat.run(tgt, meas)
    c_us = (time.perf_counter() - t0) / ticks * 1e6
    ref = ctrl.Ctrl(cfg)
    n_py = min(ticks, 2000)
    t0 = time.perf_counter()
    d_py = ref.run(tgt[:n_py], meas[:n_py])
    py_us = (time.perf_counter() - t0) / n_py * 1e6
    nat.reset()
    assert np.array_equal(nat.run(tgt[:n_py], meas[:n_py]), d_py), "C and Python disagree"
    return c_us, py_us


def run() -> str:
    if not shutil.which("valgrind"):
        raise RuntimeError("valgrind not found: instructions per tick cannot be measured")
    rows = []
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        exe = _build(tmp)
        arm = _build_arm(tmp)
        for kind, name, sections in CASES:
            image, n = _image(kind, sections, tmp)
            ns_med, ns_min = _native_ns(exe, kind, image)
            # difference of two run lengths cancels start-up (table parse, reset, input gen)
            i1, f1, ff1 = _callgrind(exe, kind, 2000, image, tmp)
            i2, f2, ff2 = _callgrind(exe, kind, 4000, image, tmp)
            i2b, _, _ = _callgrind(exe, kind, 4000, image, tmp)
            per_tick = (i2 - i1) / 2000
            fz_tick = (f2 - f1) / 2000
            ff_tick = (ff2 - ff1) / 2000
            arm_tick = None
            if arm is not None:
                arm_tick = (_arm_count(arm, kind, 150, image, tmp) - _arm_count(arm, kind, 50, image, tmp)) / 100
            c_us, py_us = _python_paths(image, 20000)
            label = f"{name}, {n} sections/operator" if kind == 3 else name
            rows.append((label, per_tick, fz_tick, ff_tick, arm_tick, i2 == i2b, ns_med, ns_min, c_us, py_us))
    load = os.getloadavg()[0]
    cc = subprocess.run(["gcc", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    out = [
        f"Six-joint tick `bk_ctrl_step` on tables built from the committed default parameter files "
        f"(host/beearm/data/default_*.toml: Ts = 1 ms, fuzzy scheduler with 49 rules; the committed FOPID "
        f"uses 4 sections per operator, the fewest meeting the accuracy bound, docs/control.md), and "
        f"the FOPID with 6 sections for comparison; '+ feedforward': the same table with the datasheet "
        f"feedforward of the simulated arm (beearm.sim.inertial; gravity, back-EMF/viscous, Coulomb, inertia), "
        f"the tick then includes the runtime's bk_ff_step of the set-point (double precision on the VFP; sin/cos by fdlibm's kernel polynomials, fw/src/feedforward.c). "
        f"x86-64 build: {cc}, "
        f"`{' '.join(CFLAGS)}`. Target: ≤ {TARGET_INSTR} instructions per six-joint tick (x86-64); "
        f"issue 13: the whole FOPID tick with feedforward ≤ {TARGET_A9_FF} Cortex-A9 instructions.",
        "",
        "| controller | x86-64 instructions / tick (callgrind) | of which fuzzy scheduler | of which feedforward | FOPID/PID part | ARMv7 Cortex-A9 build: instructions / tick (qemu) | repeatable | ns / tick (median of 7 × 200k) | min ns | ctypes batch µs / tick | Python reference µs / tick |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, it, fz_it, ff_it, arm_it, rep, ns_med, ns_min, c_us, py_us in rows:
        verdict = "meets" if it <= TARGET_INSTR else "MISSES"
        arm_s = "n/a (no arm-linux-gnueabihf-gcc / qemu-arm-static)" if arm_it is None else f"{arm_it:.0f}"
        if arm_it is not None and "FOPID + feedforward" in name:
            arm_s += f" ({'meets' if arm_it <= TARGET_A9_FF else 'MISSES'} ≤ {TARGET_A9_FF})"
        out.append(f"| {name} | {it:.0f} ({verdict} ≤ {TARGET_INSTR}) | {fz_it:.0f} | {ff_it:.0f} | {it - fz_it - ff_it:.0f} | {arm_s} | "
                   f"{'yes' if rep else 'NO'} | "
                   f"{ns_med:.0f} | {ns_min:.0f} | {c_us:.2f} | {py_us:.0f} |")
    missed = [r[0] for r in rows if r[1] > TARGET_INSTR]
    verdict_text = (f"The {TARGET_INSTR}-instruction target (x86-64) is met by every kind." if not missed else
                    f"The {TARGET_INSTR}-instruction target is missed by: {', '.join(missed)} "
                    "(the fuzzy scheduler takes the column shown; the FOPID/PID part is the rest).")
    out += ["", "Instructions per tick = (Ir inside bk_ctrl_step and bk_ff_step over 4000 ticks − over 2000 ticks) / 2000, "
            "so table parsing and set-up are excluded; 'repeatable' = two 4000-tick runs gave the "
            "identical count. ARMv7: the same driver built with the armhf variant's flags "
            f"(`{' '.join(ARM_CFLAGS)}`) counted by `qemu-arm-static -singlestep -d exec,nochain` "
            "over 150 − 50 ticks (whole program, so set-up cancels; the loop's input indexing is "
            "included, a few instructions per tick). The ctypes column includes the Python call overhead amortised over "
            "20 000 ticks per call; the Python column is the bit-exact numpy reference (checked "
            f"equal to C on the same 2000 ticks in this run). {verdict_text} "
            f"Timing is wall-clock on a shared machine (1-min load average "
            f"{load:.1f} at the end of this run); instruction counts do not depend on load."]
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    print(run())
