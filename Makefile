# beearm — one entry point for people.  Every target bootstraps .venv with pip on
# first use (and again whenever pyproject.toml changes); nothing relies on packages
# installed by hand.  The C firmware build lives in fw/Makefile and is driven from here.

PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-dev
BENCH_STAMP := $(VENV)/.installed-bench

.PHONY: all venv test sim bench generate format fw fw-cross fw-arm emu quartus demo clean distclean help

all: test

help:
	@echo "make test      - every test (pytest: host, C units native + qemu, RTL, protocol)"
	@echo "make sim       - RTL suite (cocotb) on Verilator and Icarus; prints which simulators ran"
	@echo "make bench     - benchmarks -> docs/benchmarks.md (BENCH=name for one section)"
	@echo "make generate  - regenerate committed files derived from one source of truth"
	@echo "make format    - clang-format 14 the firmware's C (tests/fw/test_format.py checks it)"
	@echo "make quartus   - DE1-SoC Quartus project + Platform Designer component -> build/quartus"
	@echo "make fw        - build the firmware core for this machine (build/fw/host)"
	@echo "make fw-cross  - cross-build the core for the HPS (armhf) and bare metal (none-eabi)"
	@echo "make fw-host   - build/fw-host, the firmware on Linux (SIL controller)"
	@echo "make fw-arm    - the FreeRTOS DE1-SoC image (build/fw/none-eabi/beearm-freertos.elf)"
	@echo "make emu       - the images for the emulated board (QEMU npcm750-evb) -> build/emu/"
	@echo "make demo      - SIL circle + square wave for PID, fuzzy-PID, ABC-fuzzy FOPID vs MuJoCo -> build/report"
	@echo "make cosim     - the circle co-simulated: firmware MMIO HAL + Verilated core + MuJoCo -> build/cosim/report"

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev]'
	touch $@

# Optional benchmark references (Robotics Toolbox, niapy, cma).  A reference that fails
# to install is reported as missing in docs/benchmarks.md, never silently dropped.
$(BENCH_STAMP): $(STAMP)
	-$(PY) -m pip install -q -e '.[dev,bench]'
	touch $@

test: $(STAMP)
	$(PY) -m pytest

# The RTL summary (one line per simulator: ran or not, passed/failed/skipped) comes from
# tests/hw/rtl/conftest.py.
sim: $(STAMP)
	$(PY) -m pytest tests/hw -q

bench: $(BENCH_STAMP)
	$(PY) tests/bench/run.py $(if $(BENCH),--only $(BENCH),)

generate: $(STAMP)
	$(PY) -m beearm.codegen --write

# The firmware's C style (.clang-format); generated files are left to their generators.
CLANG_FORMAT ?= $(shell command -v clang-format-14 || command -v clang-format)
format:
	git ls-files 'fw/*.c' 'fw/*.h' 'fw/*.cc' 'sim/cplant/*.c' | grep -Ev '(^|/)gen/|^fw/tests/(kinematics_table3|trajectory_vectors)\.h$$' | xargs $(CLANG_FORMAT) --style=file -i

# DE1-SoC project (qpf/qsf/sdc, top level, core + _hw.tcl, README); Quartus not needed.
quartus: $(STAMP)
	$(PY) -m beearm.hw.de1soc --out build/quartus

fw:
	$(MAKE) -C fw VARIANT=host

# build/fw-host: the firmware runtime on Linux — the software-in-the-loop controller.
fw-host:
	$(MAKE) -C fw VARIANT=host fw-host
	cp build/fw/host/fw-host build/fw-host

# The main job: the circle experiment for the three controllers in lockstep against the
# MuJoCo plant, from the committed default tables -> build/report/index.md + metrics table.
demo: $(STAMP) fw-host
	MPLBACKEND=Agg $(PY) -m beearm.cli demo --out build/report

# The FreeRTOS image for the DE1-SoC; the kernel is ../shared/third_party/FreeRTOS-Kernel
# when present, or FREERTOS_KERNEL_PATH=/path/to/FreeRTOS-Kernel (V11).
fw-arm:
	$(MAKE) -C fw VARIANT=none-eabi fw-arm
	$(MAKE) -C fw VARIANT=none-eabi fw-arm HIL=1

# Both HIL images (FreeRTOS, kernel-less) and both MMIO images for the emulated board:
# `beearm emulate freertos` / `beearm hil --emulate freertos` run them.
emu:
	$(MAKE) -C fw VARIANT=none-eabi BOARD=emu emu-images

# The circle (ABC-fuzzy FOPID, tuned table, one 1 s turn) co-simulated: the firmware's
# MMIO HAL on a Verilator model of the shipped core against MuJoCo (docs/cosim.md).
.PHONY: cosim
cosim: $(STAMP)
	MPLBACKEND=Agg $(PY) -m beearm.cli hil --controller cosim --experiment circle --kinds fopid --period 1 --out build/cosim/report

fw-cross:
	$(MAKE) -C fw VARIANT=armhf
	$(MAKE) -C fw VARIANT=none-eabi

clean:
	rm -rf build

distclean: clean
	rm -rf $(VENV)
