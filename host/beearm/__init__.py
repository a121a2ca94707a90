"""beearm — host side: CLI, reference models, tuning, tables, links and experiments.

The import package ``beearm`` is ``host/beearm/`` (a module's path is its import path:
``beearm.control.fopid`` is ``host/beearm/control/fopid.py``); ``beearm.hw`` (gateware) is
``hw/`` and ``beearm.sim`` (MuJoCo plant) is ``sim/``.  The rooms and their one-way
import order are in docs/architecture.md.

The public API — what a researcher scripts against; everything else is reachable by
module but may move.  Units: joint angles rad, positions mm, poses 4×4 homogeneous
matrices in mm, times s unless a name says otherwise.

Kinematics (closed form, the firmware's twin in C):
    ``fk(q)``                 joint vector (6,) rad → tool pose (4, 4), mm; batched (n, 6) → (n, 4, 4)
    ``ik(T, seed=None)``      every in-limit solution of a pose, nearest to ``seed`` first
Tables (what the board runs):
    ``load_table(path)``      a parameter file (.toml/.json) or an image (.bin) → validated image bytes
    ``describe_table(image)`` a one-paragraph summary of an image
Links and experiments:
    ``Link``                  the firmware link: ``Link.tcp(host, port)``, ``Link.serial(port)``
                              (a device, a pty or a pyserial URL such as the emulator's)
    ``circle_spec(kind, …)``, ``square_spec(kind, …)``  the paper's experiments as RunSpecs
    ``run(spec, …)``          one lockstep run against the MuJoCo plant (SIL by default)
    ``Emulator(image)``       the board image on an emulated Cortex-A9 (QEMU)
Tuning:
    ``tune(kind, …)``         offline tuning on the plant with the board's arithmetic

Names are imported on first use (PEP 562), so ``import beearm`` stays cheap and pulls in
neither numpy-heavy models nor MuJoCo until a function needs them.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["fk", "ik", "load_table", "describe_table", "Link", "circle_spec", "square_spec", "run",
           "Emulator", "tune"]

# public name → (module, attribute)
_LAZY = {
    "fk": ("beearm.arm.kinematics", "fk"),
    "ik": ("beearm.arm.kinematics", "ik"),
    "Link": ("beearm.wire.link", "Link"),
    "circle_spec": ("beearm.rig.experiments", "circle_spec"),
    "square_spec": ("beearm.rig.experiments", "square_spec"),
    "run": ("beearm.rig.hil", "run"),
    "Emulator": ("beearm.rig.emulate", "Emulator"),
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'beearm' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(list(globals()) + list(_LAZY))


def load_table(path) -> bytes:
    """The table image of a parameter file (``.toml``/``.json``: built as ``beearm export``
    does) or of an image file (``.bin``), validated exactly as the firmware will
    (``bk_table_parse``'s rules); raises ``beearm.tables.TableError`` (with the reason
    name the firmware would NAK with) or ``beearm.tables.ParamError``."""
    from pathlib import Path

    from beearm import tables

    p = Path(path)
    if p.suffix.lower() in (".toml", ".json"):
        return tables.build(p)
    image = p.read_bytes()
    tables.parse(image)  # raises on anything the firmware would refuse
    return image


def describe_table(image: bytes) -> str:
    """Kind, sample period, per-joint gains and orders of an image, in words and units."""
    from beearm import tables

    return tables.describe(tables.parse(image))


def tune(kind: str = "fopid", *, method: str = "mabc", budget: int = 5000, seed: int = 0,
         criterion: str = "mse", workers: int | None = None, gains: str = "group",
         structure: str = "paper") -> tuple[dict, object]:
    """Tune a controller ``kind`` (``pid``, ``fuzzy_pid``, ``fopid``) on the MuJoCo plant.

    ``method``: ``mabc`` (the paper's modified ABC), ``abc``, ``ga`` or ``acor``;
    ``budget``: objective evaluations; ``criterion``: ``mse`` (eq. 13, rad²), ``itae``
    (rad) or ``engineer`` (dimensionless: circle tracking in units of 0.1 mm plus the step
    specs' excess and effort); ``gains``: ``group`` (shoulder/wrist share base gains) or
    ``joint``; ``structure``: ``paper`` (D on measurement, no feedforward) or ``feedforward``
    (D on error and the feedforward identified on the MuJoCo arm in every candidate);
    ``workers``: processes (default all cores, 1 = in-process).  Every evaluation
    runs the board's own parser and control tick (docs/abc.md).  Returns the parameter
    dict (``beearm.tuning.problem.write_params`` writes it, ``load_table`` builds it) and the
    optimiser's ``Result`` (best value ``.f`` in the criterion's unit, ``.history``)."""
    from beearm import optim
    from beearm.tuning import problem as tuning

    tuning.check_criterion(criterion)
    lo, hi = tuning.bounds(kind, gains, structure)
    with tuning.evaluator(kind, workers, criterion=criterion, gains=gains, structure=structure) as ev:
        res = optim.minimize(ev, lo, hi, method=method, budget=budget, seed=seed)
    return tuning.params(kind, res.x, gains, structure), res
