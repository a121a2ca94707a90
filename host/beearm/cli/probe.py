"""``beearm probe`` — what a board (or fw-host, or the emulated board) says of itself.

    beearm probe --port /dev/ttyUSB0 | --port socket://127.0.0.1:PORT | --tcp HOST:PORT
                 [--baud 115200] [--seconds 1]

One command on the bench for the checks of docs/runtime.md "Bring-up on the board":
the firmware's HELLO and version; the Cortex-A9's SCTLR decoded (MMU, D-cache, I-cache,
branch prediction) and the L2; the kernel tick's rate measured against the global timer
over ``--seconds`` of the board's own time; and the control tick's execution time as the
firmware measures it (telemetry ``exec_*_ns``), also in CPU cycles (the A9's PERIPHCLK is
a quarter of its clock).  Exit status 0, or 1 when a check fails (caches or MMU off, no
kernel tick on a FreeRTOS image), 4 on a link error.
"""

from __future__ import annotations

import sys
import time

from beearm.wire import codec as P
from beearm.wire.link import Link, LinkError, NakError

SCTLR_BITS = (("M", 0, "MMU"), ("C", 2, "D-cache"), ("Z", 11, "branch prediction"), ("I", 12, "I-cache"))


def _connect(args):

    if args.tcp:
        host, _, port = args.tcp.rpartition(":")
        return Link.tcp(host or "127.0.0.1", int(port), timeout=args.timeout)
    return Link.serial(args.port, baudrate=args.baud, timeout=args.timeout)


def tick_sample(link) -> tuple[int, int]:
    """(OS_TICKS, the global timer at that same instant): the firmware latches the timer
    when OS_TICKS is read (TIMER_AT_OS_TICKS), so the link's round trips do not enter the
    measurement — only the ±1 tick of quantisation does."""
    t = link.get_param("OS_TICKS")
    return t, link.get_param("TIMER_AT_OS_TICKS") & 0xFFFFFFFF


def probe(link, seconds: float = 1.0) -> tuple[list[str], bool]:
    """Lines to print and whether every check passed."""

    ok = True
    hello = link.hello()
    v = link.get_param("FW_VERSION")
    lines = [f"firmware {v >> 16}.{(v >> 8) & 0xFF}.{v & 0xFF}, protocol {hello.proto_version}, "
             f"tick {hello.tick_hz} Hz, state {P.STATE.name(link.get_param('STATE'))}"]
    hz = link.get_param("TIMER_HZ")
    if hz == 0:
        lines.append("platform: none reported (fw-host: Linux, no Cortex-A9 registers)")
        return lines, ok
    sctlr = link.get_param("CPU_SCTLR") & 0xFFFFFFFF
    flags = []
    for letter, bit, name in SCTLR_BITS:
        on = bool(sctlr >> bit & 1)
        ok &= on
        flags.append(f"{name} {'on' if on else 'OFF'}")
    l2 = link.get_param("CPU_L2")
    ok &= l2 == 1
    lines.append(f"CPU: SCTLR 0x{sctlr:08x} ({', '.join(flags)}), L2 {'on' if l2 else 'OFF'}, "
                 f"TTBR0 0x{link.get_param('CPU_TTBR0') & 0xFFFFFFFF:08x}, global timer {hz / 1e6:g} MHz")
    t0, c0 = tick_sample(link)
    deadline = time.monotonic() + 10 * seconds + 5
    while True:
        t1, c1 = tick_sample(link)
        dc = (c1 - c0) & 0xFFFFFFFF
        if dc >= seconds * hz or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    if t0 == t1 == 0:
        lines.append("kernel tick: none (kernel-less image)")
    else:
        rate = (t1 - t0) / (dc / hz)
        good = abs(rate - hello.tick_hz) <= 0.01 * hello.tick_hz
        ok &= good
        lines.append(f"kernel tick: {t1 - t0} in {dc / hz:.3f} s of the global timer = {rate:.1f} Hz"
                     f"{'' if good else '  <-- expected ' + str(hello.tick_hz)}")
    recs = link.drain_telemetry() or list(link.telemetry(timeout=2.0))
    if recs:
        t = recs[-1]
        cyc = 4 * hz / 1e9
        lines.append(f"control tick (firmware's own measurement, {t.tick} ticks): mean {t.exec_mean_ns} ns "
                     f"≈ {t.exec_mean_ns * cyc:.0f} CPU cycles, max {t.exec_max_ns} ns ≈ "
                     f"{t.exec_max_ns * cyc:.0f} cycles, deadline misses {t.deadline_misses}")
    else:
        lines.append("control tick: no telemetry (no ticks running: a HIL image waits for its plant)")
    return lines, ok


def cmd_probe(args) -> int:

    try:
        link = _connect(args)
    except (LinkError, OSError, ValueError) as exc:
        print(f"beearm probe: cannot open the link: {exc}", file=sys.stderr)
        return 4
    with link:
        try:
            lines, ok = probe(link, args.seconds)
        except (LinkError, NakError, OSError) as exc:
            print(f"beearm probe: {exc}", file=sys.stderr)
            return 4
    print("\n".join(lines))
    return 0 if ok else 1


def register(sub) -> None:
    p = sub.add_parser("probe", help="what the board says of itself: CPU caches/MMU, kernel tick rate, tick cost")
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--port", help="serial device or pyserial URL of the board")
    where.add_argument("--tcp", metavar="HOST:PORT", help="fw-host's host link")
    p.add_argument("--baud", type=int, default=115200)
    p.add_argument("--seconds", type=float, default=1.0, help="board seconds to measure the kernel tick over")
    p.add_argument("--timeout", type=float, default=3.0, help="s per request")
    p.set_defaults(func=cmd_probe)
