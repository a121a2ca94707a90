"""The package's rooms and their one-way import order (docs/architecture.md).

Every module of ``beearm`` (host/beearm/), ``beearm.hw`` (hw/) and ``beearm.sim`` (sim/)
is parsed; its project imports must point to its own room or one of lower rank, sit at
the top of the module (the public-API facade ``beearm/__init__.py`` alone imports on
first use), and form no cycle.  A file's path is its import path, except for the two
folders pyproject.toml maps (hw/ and sim/), which is checked too.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
import tomllib

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = {"host/beearm": "beearm", "hw": "beearm.hw", "sim": "beearm.sim"}

# room → rank; a module may import its own room and rooms of lower rank only
RANK = {
    "beearm": 0, "beearm.paths": 0, "beearm.schema": 0, "beearm.fixedpoint": 0, "beearm.hw": 0,
    "beearm.arm": 1,
    "beearm.control": 2,
    "beearm.tables": 3,
    "beearm.wire": 4,
    "beearm.native": 5,
    "beearm.sim": 6,
    "beearm.optim": 7,
    "beearm.tuning": 8,
    "beearm.rig": 9,
    "beearm.cli": 10, "beearm.codegen": 10,
}
FACADE = "beearm"  # beearm/__init__.py: PEP 562 lazy public API


def _modules() -> dict[str, Path]:
    out = {}
    for folder, pkg in FOLDERS.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            parts = path.relative_to(ROOT / folder).with_suffix("").parts
            name = ".".join((pkg, *parts))
            out[name.removesuffix(".__init__")] = path
    return out


MODULES = _modules()


def room(module: str) -> str:
    best = max((r for r in RANK if module == r or module.startswith(r + ".")), key=len, default=None)
    if best is None:
        raise KeyError(f"{module} is in no room of RANK (docs/architecture.md): add it")
    return best


def _resolve(name: str) -> str:
    """The project module an import names (``from beearm.rig import hil`` → beearm.rig.hil)."""
    while name not in MODULES and "." in name:
        name = name.rsplit(".", 1)[0]
    return name


def _imports(module: str) -> list[tuple[str, int, bool]]:
    """(imported project module, line, at module level?) of one module."""
    tree = ast.parse(MODULES[module].read_text())
    out = []

    def visit(node, in_function: bool):
        for ch in ast.iter_child_nodes(node):
            if isinstance(ch, ast.Import):
                out.extend((_resolve(a.name), ch.lineno, not in_function) for a in ch.names if a.name.startswith("beearm"))
            elif isinstance(ch, ast.ImportFrom):
                assert ch.level == 0, f"{module}:{ch.lineno}: relative import (absolute imports only)"
                if (ch.module or "").startswith("beearm"):
                    for a in ch.names:
                        full = f"{ch.module}.{a.name}"
                        out.append((_resolve(full if full in MODULES else ch.module), ch.lineno, not in_function))
            visit(ch, in_function or isinstance(ch, (ast.FunctionDef, ast.AsyncFunctionDef)))

    visit(tree, False)
    return out


def test_every_module_has_a_room():
    for m in MODULES:
        room(m)


def test_pyproject_maps_the_folders_the_test_walks():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert {v: k for k, v in cfg["package-dir"].items()} == FOLDERS
    packages = {m for m, p in MODULES.items() if p.name == "__init__.py"}
    assert set(cfg["packages"]) == packages, "pyproject.toml's packages must list every package folder"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_point_down_and_sit_at_the_top(module):
    mine = RANK[room(module)]
    for target, line, top in _imports(module):
        if module == FACADE and not top:
            continue  # the facade's names are imported on first use, from any room
        where = f"{MODULES[module].relative_to(ROOT)}:{line} imports {target}"
        assert RANK[room(target)] <= mine, f"{where}: rank {RANK[room(target)]} above {room(module)} ({mine})"
        assert top or module == FACADE, f"{where} inside a function (module-top imports only)"


def test_no_import_cycle():
    graph = {m: {t for t, _, top in _imports(m) if top and t != m} for m in MODULES}
    state: dict[str, int] = {}
    stack: list[str] = []

    def dfs(m: str):
        state[m] = 1
        stack.append(m)
        for t in sorted(graph.get(m, ())):
            # a package's __init__ is imported on the way to any of its modules
            if state.get(t) == 1 and not m.startswith(t + "."):
                raise AssertionError("import cycle: " + " → ".join(stack[stack.index(t):] + [t]))
            if t not in state:
                dfs(t)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            dfs(m)
