"""beearm.hw — Amaranth 0.5 gateware for the DE1-SoC FPGA fabric (see README.md)."""
