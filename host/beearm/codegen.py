"""Committed files generated from the project's single sources of truth.

Anything shared between hw, fw and host (D-H model, register map, Q-formats, table
schema, protocol constants, default tables) is defined once in Python and *generated*
into C headers and docs.  Generated files are committed so that the firmware builds
without Python; ``tests/test_generated.py`` fails when any of them is stale, and
``make generate`` (``python -m beearm.codegen --write``) rewrites them.

To add a generated file, add ``"module:function"`` to GENERATORS; the function returns
``{relative_path: text}``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys

from beearm import tables
from beearm.hw import regmap
from beearm.paths import ROOT
from beearm.wire import spec as protocol_spec

GENERATORS: list[str] = [
    "beearm.arm.kinematics:generated_files",
    "beearm.hw.regmap:generated_files",
    "beearm.hw.de1soc:generated_files",
    "beearm.wire.spec:generated_files",
    "beearm.fixedpoint:generated_files",
    "beearm.arm.trajectory:generated_files",
    "beearm.tables:generated_files",
    "beearm.sim.armconfig:generated_files",
    "beearm.wire.params:generated_files",
    "beearm.sim.model:generated_files",
    "beearm.rig.hil:generated_files",
    "beearm.wire.mux:generated_files",
]


def all_files() -> dict[str, str]:
    files: dict[str, str] = {}
    for spec in GENERATORS:
        mod_name, func_name = spec.split(":")
        produced = getattr(importlib.import_module(mod_name), func_name)()
        for rel, text in produced.items():
            if rel in files:
                raise RuntimeError(f"{rel} generated twice (second by {spec})")
            files[rel] = text
    return files


def stale() -> list[str]:
    """Relative paths whose committed content differs from what the generators make."""
    out = []
    for rel, text in all_files().items():
        path = ROOT / rel
        if not path.exists() or path.read_text() != text:
            out.append(rel)
    return out


def schemas() -> dict:
    """The three single sources written in beearm.schema — protocol, table image, register
    map — as plain data (``python -m beearm.codegen --schemas``)."""
    return {
        "protocol": {
            "version": protocol_spec.PROTOCOL_VERSION,
            "messages": [{"type_id": m.type_id, "name": m.name, "direction": m.direction, "doc": m.doc,
                          "tail_max": m.tail_max, **m.body.to_dict()} for m in protocol_spec.MESSAGES],
            "enums": [e.to_dict() for e in protocol_spec.ENUMS.values()],
        },
        "table": {"version": tables.VERSION,
                  "blocks": [b.to_dict() for b in (tables.HEADER, tables.CONTROLLER, tables.LIMITS, tables.FUZZY)]},
        "regmap": regmap.MAP.to_dict(),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m beearm.codegen", description=__doc__.split("\n")[0])
    ap.add_argument("--write", action="store_true", help="rewrite stale files")
    ap.add_argument("--schemas", action="store_true",
                    help="print the protocol, table and register schemas as JSON and exit")
    args = ap.parse_args(argv)
    if args.schemas:
        print(json.dumps(schemas(), indent=2, ensure_ascii=False))
        return 0
    bad = stale()
    if args.write:
        for rel, text in all_files().items():
            if rel in bad:
                path = ROOT / rel
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(text)
                print(f"wrote {rel}")
        return 0
    for rel in bad:
        print(f"stale: {rel}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
