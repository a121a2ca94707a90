"""beearm.sim — MuJoCo model of the arm with its DC gearmotors, and the plant server."""
