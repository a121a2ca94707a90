"""beearm.sim — MuJoCo model of the arm with its DC gearmotors, and the plant server.

``params`` (sim/data/plant.toml, the one parameter file) → ``model`` (MJCF generated from
the D-H table) → ``plant`` (per-tick step API with H-bridges and ``sensors``, the
encoders) → ``server`` (TCP plant server speaking HIL sense/actuate).  See docs/plant.md.
"""
