"""``beearm proto decode``: read a captured byte stream and show what a receiver sees.

Every frame delimiter gives one line: the verdict (ok, bad_crc, …, as the firmware's
decoder would count it), and for valid frames the type, flags, seq, the field values
(raw wire integers) and the body validation result (the NAK reason a receiver would
answer).  Input: a binary capture file, ``-`` for stdin, or ``--hex`` text.  Exit code
0 if every frame was valid, 1 if any was dropped or refused.  Decoding uses
``beearm.wire.codec`` (the same verdicts as fw/src/protocol.c, see docs/protocol.md).
"""

from __future__ import annotations

import sys

from beearm.wire import codec as P


def _read(args) -> bytes:
    data = sys.stdin.buffer.read() if args.input == "-" else open(args.input, "rb").read()
    if args.hex:
        data = bytes.fromhex(data.decode("ascii").replace("\n", " "))
    return data


def decode_lines(data: bytes) -> tuple[list[str], bool]:
    """Human-readable lines for a stream and whether everything in it was acceptable."""
    dec = P.Decoder()
    lines: list[str] = []
    clean = True
    for b in data:
        r = dec.push(b)
        if r is None:
            continue
        verdict, frame = r
        if frame is None:
            lines.append(f"DROP {verdict}")
            clean = False
            continue
        reason = P.validate_body(frame.type, frame.body)
        head = f"{frame.name} flags=0x{frame.flags:02X} seq={frame.seq}"
        if reason != "NONE":
            lines.append(f"NAK  {head}: {reason} ({frame.body.hex()})")
            clean = False
            continue
        fields = P.unpack(frame.type, frame.body)
        text = " ".join(f"{k}={v.hex() if isinstance(v, bytes) else v}" for k, v in fields.items())
        lines.append(f"OK   {head} {text}".rstrip())
    stats = dec.stats()
    lines.append("counters: " + " ".join(f"{k}={v}" for k, v in stats.items()))
    if dec._started:
        lines.append("trailing bytes without a delimiter (an unfinished frame)")
    return lines, clean


def _cmd_decode(args) -> int:
    try:
        data = _read(args)
    except (OSError, ValueError) as exc:
        print(f"beearm proto decode: {exc}", file=sys.stderr)
        return 2
    lines, clean = decode_lines(data)
    print("\n".join(lines))
    return 0 if clean else 1


def register(sub) -> None:
    p = sub.add_parser("proto", help="wire-protocol tools (decode captured streams)")
    psub = p.add_subparsers(dest="proto_command", metavar="SUBCOMMAND")
    d = psub.add_parser("decode", help="decode a captured byte stream frame by frame")
    d.add_argument("input", help="capture file, or - for stdin")
    d.add_argument("--hex", action="store_true", help="input is hex text, not binary")
    d.set_defaults(func=_cmd_decode)
    p.set_defaults(func=lambda a: (p.print_help(), 2)[1])
