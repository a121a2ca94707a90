"""Where things are in a source checkout.

beearm is developed and run from a checkout (``pip install -e .`` via the Makefile):
the firmware sources, generated headers and the ``build/`` tree sit next to the Python
packages.  ``BEEARM_ROOT`` overrides the guess for unusual installs.
"""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(os.environ.get("BEEARM_ROOT", Path(__file__).resolve().parents[2]))
FW = ROOT / "fw"
FW_INCLUDE_GEN = FW / "include" / "beearm" / "gen"
BUILD = ROOT / "build"
DOCS = ROOT / "docs"
