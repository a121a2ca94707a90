"""``beearm export`` (parameter file → table image [+ C header]) and ``beearm table-info``.

    beearm export PARAMS.toml -o table.bin [--header table.h] [--symbol NAME]
    beearm table-info table.bin

Exit codes (both commands):
  0  success
  1  invalid input: the parameter file or image is rejected; stderr names the field path
     and the reason code (docs/tables.md), e.g.
     ``error: joint[3].fuzzy.widths_e[1]: sets NM and PS overlap ... [MF_OVERLAP3]``
  2  usage error (argparse)
  3  an output file cannot be written
Nothing is written unless the whole parameter set is valid.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from beearm import tables as T


def _export(args) -> int:
    try:
        table = T.from_params(T.load_params(args.params))
        img = T.encode(table)
    except (T.ParamError, T.TableError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    symbol = args.symbol or "bk_table_" + re.sub(r"\W", "_", Path(args.params).stem)
    if not re.fullmatch(r"[A-Za-z_]\w*", symbol):
        print(f"error: --symbol {symbol!r} is not a C identifier", file=sys.stderr)
        return 2
    outputs = [(Path(args.output), img)]
    if args.header:
        outputs.append((Path(args.header), T.image_header(img, symbol, Path(args.params).name).encode()))
    for path, data in outputs:
        try:
            path.write_bytes(data)
        except OSError as exc:
            print(f"error: cannot write {path}: {exc.strerror}", file=sys.stderr)
            return 3
    print(f"wrote {args.output} ({len(img)} bytes, {T.KIND_NAMES[table.kind]})"
          + (f" and {args.header}" if args.header else ""))
    return 0


def _info(args) -> int:
    try:
        img = Path(args.image).read_bytes()
    except OSError as exc:
        print(f"error: cannot read {args.image}: {exc.strerror}", file=sys.stderr)
        return 1
    try:
        table = T.parse(img)
    except T.TableError as exc:
        print(f"error: {exc} (code {exc.code})", file=sys.stderr)
        return 1
    print(T.describe(table))
    return 0


def register(sub) -> None:
    p = sub.add_parser("export", help="parameter file (TOML/JSON) -> controller table image",
                       description=__doc__.split("\n\n")[0])
    p.add_argument("params", help="parameter file (.toml, or .json)")
    p.add_argument("-o", "--output", required=True, help="image file to write")
    p.add_argument("--header", help="also write a C header holding the image")
    p.add_argument("--symbol", help="C array name in --header (default bk_table_<params stem>)")
    p.set_defaults(func=_export)
    q = sub.add_parser("table-info", help="validate a table image and summarise it")
    q.add_argument("image")
    q.set_defaults(func=_info)
