"""beearm — host side: CLI, reference models, tuning, tables, links and experiments.

The import package ``beearm`` lives in ``host/``; ``beearm.hw`` (gateware) in ``hw/`` and
``beearm.sim`` (MuJoCo plant) in ``sim/``.  See ../shared/DESIGN.md and README.md.
"""

__version__ = "0.1.0"
