"""``python -m beearm.cli``: the ``beearm`` command."""

import sys

from beearm.cli import main

sys.exit(main())
