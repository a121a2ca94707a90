"""Amaranth → Verilog: the one place gateware becomes the Verilog that ships.

Every consumer of generated Verilog (the cocotb benches under ``tests/hw/rtl``, the Verilator
lint, the yosys resource estimate, the Quartus project) goes through :func:`emit`, so the
benches test exactly the text that Quartus compiles.

Determinism: the output depends only on the design.  ``emit_src=False`` keeps the
absolute paths of the Python sources (machine-specific) out of the ``(* src *)``
attributes, and the file is rewritten only when its text changes, so a simulator's
incremental build (Verilator skips identical inputs, Icarus compares mtimes) is not
triggered by a regeneration that changed nothing.

Amaranth's Verilog carries no ``timescale``; simulators are given one by the runner
(``tests/hw/rtl/harness.py`` passes 1 ns / 1 ps).
"""

from __future__ import annotations

import os
from pathlib import Path

from amaranth.back import verilog as _verilog

from beearm.paths import BUILD

HW_BUILD = BUILD / "hw"


def to_text(component, name: str) -> str:
    """Verilog text of ``component`` (a ``wiring.Component``) with top module ``name``.

    The ports are the component's signature; nothing else is exported.
    """
    if not name.isidentifier():
        raise ValueError(f"Verilog module name must be an identifier, got {name!r}")
    return _verilog.convert(component, name=name, emit_src=False)


def emit(component, name: str, path: os.PathLike | str | None = None) -> Path:
    """Write the Verilog of ``component`` as ``<path>/<name>.v`` and return that file.

    ``path`` defaults to ``build/hw/<name>/``.  The file is left untouched (mtime kept)
    when the text is identical to what is already there.
    """
    text = to_text(component, name)
    out_dir = Path(path) if path is not None else HW_BUILD / name
    out_dir.mkdir(parents=True, exist_ok=True)
    out = out_dir / f"{name}.v"
    if not out.exists() or out.read_text() != text:
        tmp = out.with_suffix(f".v.tmp{os.getpid()}")
        tmp.write_text(text)
        os.replace(tmp, out)  # atomic: a parallel reader never sees half a file
    return out
