"""Cost of one fuzzy gain-scheduler call (bk_fuzzy_schedule), x86-64 and Cortex-A9 builds.

Driver fw/bench/bench_fuzzy.c on the compiled-in default tables (49 rules, all six joints
in turn, random e/ė).  x86-64: gcc -O2 against the host build, instructions per call from
callgrind (--toggle-collect=bk_fuzzy_schedule, 4000 − 2000 calls), ns per call native
(median of 5 × 10⁶).  ARMv7: the armhf variant's flags, guest instructions counted by
qemu-arm-static -singlestep over 2000 − 1000 calls (whole program: set-up cancels, the
driver loop's ~20 instructions per call are included), split by function symbol so the
libgcc 64-bit division (the A9 has no divide instruction) is shown on its own.
"""

from __future__ import annotations

import bisect
import re
import shutil
import statistics
import subprocess
import tempfile
from collections import Counter
from pathlib import Path

TITLE = "Fuzzy gain scheduler: cost per call"
ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "fw" / "bench" / "bench_fuzzy.c"
INC = ROOT / "fw" / "include"


def _callgrind(exe: Path, kind: int, n: int, tmp: Path) -> int:
    out = tmp / f"cg.{n}"
    subprocess.run(["valgrind", "--tool=callgrind", "--toggle-collect=bk_fuzzy_schedule",
                    f"--callgrind-out-file={out}", str(exe), str(kind), str(n)],
                   check=True, capture_output=True, text=True)
    m = re.search(r"^summary:\s*(\d+)", out.read_text(), re.M)
    return int(m.group(1))


def _qemu(exe: Path, kind: int, n: int, tmp: Path, syms) -> Counter:
    log = tmp / "q.log"
    subprocess.run(["qemu-arm-static", "-singlestep", "-d", "exec,nochain", "-D", str(log),
                    str(exe), str(kind), str(n)], check=True, capture_output=True)
    addrs = [a for a, _ in syms]
    c: Counter = Counter()
    pat = re.compile(rb"\[[0-9a-f]+/([0-9a-f]+)/")
    with open(log, "rb") as f:
        for line in f:
            m = pat.search(line)
            if m:
                i = bisect.bisect_right(addrs, int(m.group(1), 16)) - 1
                c[syms[i][1] if i >= 0 else "?"] += 1
    log.unlink()
    return c


def run() -> str:
    from beearm.native import build

    rows = []
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        exe = tmp / "bench_fuzzy"
        subprocess.run(["gcc", "-std=c11", "-O2", "-g", "-Wall", "-Wextra", "-Werror", "-I", str(INC),
                        str(SRC), str(build("host") / "libbeearm.a"), "-o", str(exe)], check=True)
        arm = None
        if shutil.which("arm-linux-gnueabihf-gcc") and shutil.which("qemu-arm-static"):
            arm = tmp / "bench_fuzzy_arm"
            subprocess.run(["arm-linux-gnueabihf-gcc", "-std=c11", "-O2", "-mcpu=cortex-a9", "-mfpu=neon",
                            "-mfloat-abi=hard", "-static", "-I", str(INC), str(SRC),
                            str(build("armhf") / "libbeearm.a"), "-o", str(arm)], check=True)
            syms = []
            for line in subprocess.run(["arm-linux-gnueabihf-nm", "-n", str(arm)], capture_output=True,
                                       text=True, check=True).stdout.splitlines():
                p = line.split()
                if len(p) == 3 and p[1] in "tTwW":
                    syms.append((int(p[0], 16), p[2]))
        # fuzzy-PID and FOPID defaults carry the same scheduler, so one row
        for kind, label in ((3, "default table (49 rules, host/beearm/data/default_fopid.toml)"),):
            a, b = _callgrind(exe, kind, 2000, tmp), _callgrind(exe, kind, 4000, tmp)
            again = _callgrind(exe, kind, 4000, tmp)
            x86 = (b - a) / 2000
            ns = statistics.median(float(subprocess.run([str(exe), str(kind), "1000000", "t"], check=True,
                                                        capture_output=True, text=True).stdout)
                                   for _ in range(5))
            arm_cells = "n/a (no armhf toolchain / qemu) | n/a"
            if arm is not None:
                c1, c2 = _qemu(arm, kind, 1000, tmp, syms), _qemu(arm, kind, 2000, tmp, syms)
                total = (sum(c2.values()) - sum(c1.values())) / 1000
                div = sum(c2[k] - c1[k] for k in c2 if "div" in k) / 1000
                arm_cells = f"{total:.0f} | {div:.0f}"
            rows.append(f"| {label} | {x86:.1f} | {'yes' if again == b else 'NO'} | {ns:.1f} | {arm_cells} |")
    return "\n".join([
        "| scheduler | x86-64 instructions / call (callgrind) | repeatable | ns / call (median of 5 × 10⁶) | "
        "ARMv7 Cortex-A9 build: instructions / call (qemu) | of which libgcc 64-bit division |",
        "| --- | --- | --- | --- | --- | --- |",
        *rows,
        "",
        "Per call: two input normalisations, two 3-compare searches over the upper MF edges, "
        "up to four memberships and products, one exact reciprocal ⌊2^62/Σα⌋, up to twelve "
        "multiply-accumulates (fw/src/fuzzy.c). The A9 has no integer divide instruction; the "
        "reciprocal is computed without division (fw/src/recip.h: Möller–Granlund, 32×32→64 "
        "multiplies), so the last column (instructions spent in libgcc division) reads 0. "
        "ns are wall-clock on a shared 2-core machine (lower is possible); instruction counts do "
        "not depend on load.",
    ])
