"""pytest configuration for the whole suite.  The shared helpers (tool policy, C builds)
live in tests/support.py; this file only puts tests/ on sys.path for them."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

# Re-exported so that `from conftest import ...` in a test keeps working whichever
# conftest pytest imported under that name (tests/hw/rtl/conftest.py re-exports too);
# new code should import from support.
from support import *  # noqa: E402,F401,F403
from support import IN_CI, ROOT, fw_build, require_tool, run_c_test  # noqa: E402,F401
