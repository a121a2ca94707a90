"""pytest configuration for the whole suite.  The shared helpers (tool policy, C builds)
live in tests/support.py; this file only puts tests/ on sys.path for them."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
