"""``beearm flash`` — download a controller table to a board (serial) or to fw-host (TCP).

    beearm flash table.bin --port /dev/ttyUSB0
    beearm flash host/beearm/data/default_fopid.toml --tcp 127.0.0.1:5700

The source is a table image (``beearm export``) or a parameter file (exported on the
fly).  The image is validated on the host first, then sent in chunks (begin / chunk /
commit); the firmware validates it again (length, CRC-32, version, every bound) and
swaps it in at a tick boundary while disarmed; the download is verified by reading back
the active table's CRC-32 and length.  The firmware's refusals are reported in words.

Exit codes: 0 flashed and verified · 1 refused by the firmware (NAK, reason printed) ·
2 bad input (file missing, invalid image or parameter file) · 3 the arm is armed or in
FAULT (tables change only while disarmed: disarm / clear first) · 4 link error (no
answer, connection lost, verification mismatch).
"""

from __future__ import annotations

import sys
from pathlib import Path

from beearm import tables
from beearm.wire import codec as P
from beearm.wire.link import Link, LinkError, NakError

EXIT_OK, EXIT_NAK, EXIT_INPUT, EXIT_STATE, EXIT_LINK = 0, 1, 2, 3, 4


def load_image(path: Path) -> bytes:

    if path.suffix.lower() in (".toml", ".json"):
        return tables.build(path)
    img = path.read_bytes()
    tables.parse(img)  # raises TableError with the reason and field
    return img


def _connect(args):

    if args.tcp:
        host, _, port = args.tcp.rpartition(":")
        return Link.tcp(host or "127.0.0.1", int(port), timeout=args.timeout)
    return Link.serial(args.port, baudrate=args.baud, timeout=args.timeout)


def cmd_flash(args) -> int:

    try:
        image = load_image(Path(args.source))
    except FileNotFoundError:
        print(f"beearm flash: {args.source}: no such file", file=sys.stderr)
        return EXIT_INPUT
    except (ValueError, OSError) as exc:  # TableError is a ValueError
        print(f"beearm flash: {args.source}: invalid: {exc}", file=sys.stderr)
        return EXIT_INPUT
    try:
        link = _connect(args)
    except (LinkError, OSError, ValueError) as exc:
        print(f"beearm flash: cannot open the link: {exc}", file=sys.stderr)
        return EXIT_LINK
    with link:
        try:
            link.hello()
            state = link.get_param("STATE")
            if state != P.STATE.DISARMED:
                print(f"beearm flash: refusing: the firmware is {P.STATE.name(state)}; "
                      "tables change only while DISARMED (disarm / clear the fault first)",
                      file=sys.stderr)
                return EXIT_STATE

            def progress(done: int, total: int) -> None:
                if not args.quiet:
                    bar = "#" * (30 * done // total)
                    print(f"\r[{bar:<30}] {done}/{total} B", end="", file=sys.stderr, flush=True)

            crc = link.download_table(image, progress=progress)
            if not args.quiet:
                print(file=sys.stderr)
            if link.get_param("TABLE_LEN") != len(image):
                print("beearm flash: verification failed: active table length differs", file=sys.stderr)
                return EXIT_LINK
        except NakError as exc:
            print(f"\nbeearm flash: {exc}", file=sys.stderr)
            return EXIT_STATE if exc.reason_name == "BAD_STATE" else EXIT_NAK
        except (LinkError, OSError) as exc:
            print(f"\nbeearm flash: link error: {exc}", file=sys.stderr)
            return EXIT_LINK
    print(f"flashed {len(image)} bytes, CRC-32 0x{crc:08X}, verified")
    return EXIT_OK


def register(sub) -> None:
    p = sub.add_parser("flash", help="download a controller table to the board or fw-host",
                       description=__doc__.split("\n\n")[1], epilog=__doc__.split("\n\n")[-1])
    p.add_argument("source", help="table image (.bin) or parameter file (.toml/.json)")
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--port", help="serial device of the board (e.g. /dev/ttyUSB0)")
    where.add_argument("--tcp", metavar="HOST:PORT", help="fw-host's host link")
    p.add_argument("--baud", type=int, default=115200)
    p.add_argument("--timeout", type=float, default=3.0, help="s per request")
    p.add_argument("-q", "--quiet", action="store_true")
    p.set_defaults(func=cmd_flash)
