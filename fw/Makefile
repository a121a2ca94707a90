# beearm firmware build.  Plain GNU Make rather than CMake: the build is a handful of
# toolchain *variants* of the same sources (native, sanitizers, HPS Linux cross,
# bare-metal Cortex-A9), which is one variable each here and a toolchain file plus a
# separate build tree each in CMake.  Driven from the top Makefile and from pytest.
#
#   make -C fw VARIANT=host       native gcc: libbeearm.a, libbeearm.so (ctypes), unit tests
#   make -C fw VARIANT=sanitize   native clang/gcc with ASan+UBSan: unit tests, fuzz drivers
#   make -C fw VARIANT=armhf      arm-linux-gnueabihf-gcc, Cortex-A9 + NEON, hard float,
#                                 static unit tests that run under qemu-arm-static
#   make -C fw VARIANT=none-eabi  arm-none-eabi-gcc bare-metal objects of the core + size
#   make -C fw fuzz               clang libFuzzer+ASan+UBSan drivers fw/fuzz/fuzz_*.c
#
# Layout: src/*.c is the portable core (no OS, no I/O, no malloc); include/beearm/*.h its
# API; host/*.c (and the generated include/beearm/gen/*.c) the host-only glue of the ctypes
# bindings and tests (batch loops, tables built from structs, flat protocol views),
# linked into the Linux variants' libraries, never into a board image;
# include/beearm/gen/ is generated from the Python single sources of truth (`make
# generate` at the top); tests/test_*.c are unit-test programs, one per concept.

VARIANT ?= host
ROOT    := $(abspath ..)
OUT     := $(ROOT)/build/fw/$(VARIANT)

WARN    := -Wall -Wextra -Werror -Wshadow -Wconversion -Wno-sign-conversion -Wstrict-prototypes -Wmissing-prototypes
STD     := -std=c11
INC     := -Iinclude
CFLAGS_COMMON := $(STD) $(WARN) $(INC)

ifeq ($(VARIANT),host)
  CC      ?= gcc
  CFLAGS  := $(CFLAGS_COMMON) -O3 -g -fPIC
  LDLIBS  := -lm
  RUN     :=
  SHARED  := 1
else ifeq ($(VARIANT),sanitize)
  CC      := $(shell command -v clang >/dev/null 2>&1 && echo clang || echo gcc)
  CFLAGS  := $(CFLAGS_COMMON) -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=all
  LDFLAGS := -fsanitize=address,undefined
  LDLIBS  := -lm
  RUN     :=
else ifeq ($(VARIANT),fuzz)
  # libFuzzer drivers fw/fuzz/fuzz_*.c: the core is instrumented for coverage and built
  # with ASan+UBSan; each driver links libFuzzer's main (make -C fw fuzz).
  CC      := clang
  CFLAGS  := $(CFLAGS_COMMON) -O1 -g -fno-omit-frame-pointer -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
  LDFLAGS := -fsanitize=fuzzer,address,undefined
  LDLIBS  := -lm
  NOTESTS := 1
  FUZZERS := 1
else ifeq ($(VARIANT),armhf)
  CC      := arm-linux-gnueabihf-gcc
  CFLAGS  := $(CFLAGS_COMMON) -O3 -mcpu=cortex-a9 -mfpu=neon -mfloat-abi=hard
  LDFLAGS := -static
  LDLIBS  := -lm
  RUN     := qemu-arm-static
else ifeq ($(VARIANT),none-eabi)
  CC      := arm-none-eabi-gcc
  CFLAGS  := $(CFLAGS_COMMON) -O3 -mcpu=cortex-a9 -mfpu=neon -mfloat-abi=hard -ffreestanding -ffunction-sections -fdata-sections
  NOTESTS := 1
else
  $(error unknown VARIANT=$(VARIANT))
endif

CORE_SRC  := $(sort $(wildcard src/*.c))
CORE_OBJ  := $(patsubst src/%.c,$(OUT)/obj/%.o,$(CORE_SRC))
HOST_SRC  := $(sort $(wildcard host/*.c include/beearm/gen/*.c))
ifeq ($(VARIANT),none-eabi)
  LIB_OBJ := $(CORE_OBJ)
else
  LIB_OBJ := $(CORE_OBJ) $(patsubst %.c,$(OUT)/obj/%.o,$(HOST_SRC))
endif
TEST_SRC  := $(sort $(wildcard tests/test_*.c))
TEST_BIN  := $(patsubst tests/%.c,$(OUT)/tests/%,$(TEST_SRC))
TEST_LIB  := $(patsubst tests/%.c,$(OUT)/obj/tests/%.o,$(wildcard tests/lib_*.c))
HEADERS   := $(wildcard include/beearm/*.h include/beearm/gen/*.h src/*.h tests/*.h)

TARGETS := $(OUT)/libbeearm.a
ifdef SHARED
  TARGETS += $(OUT)/libbeearm.so
endif
ifndef NOTESTS
  TARGETS += $(TEST_BIN)
endif
FUZZ_SRC  := $(sort $(wildcard fuzz/fuzz_*.c))
FUZZ_BIN  := $(patsubst fuzz/%.c,$(OUT)/%,$(FUZZ_SRC))
ifdef FUZZERS
  TARGETS += $(FUZZ_BIN)
endif

.PHONY: all check size clean fuzz
all: $(TARGETS)

# Every fw/fuzz/fuzz_<name>.c -> build/fw/fuzz/fuzz_<name> (tests/fw/test_fuzz.py runs them).
fuzz:
	$(MAKE) VARIANT=fuzz all

$(OUT)/fuzz_%: fuzz/fuzz_%.c $(OUT)/libbeearm.a $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(LDFLAGS) -o $@ $< $(OUT)/libbeearm.a $(LDLIBS)

$(OUT)/obj/%.o: src/%.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -c $< -o $@

$(OUT)/obj/host/%.o: host/%.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -c $< -o $@

$(OUT)/obj/include/beearm/gen/%.o: include/beearm/gen/%.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -c $< -o $@

$(OUT)/obj/tests/%.o: tests/%.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -c $< -o $@

$(OUT)/libbeearm.a: $(LIB_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@
	$(if $(filter none-eabi,$(VARIANT)),arm-none-eabi-ar,$(if $(filter armhf,$(VARIANT)),arm-linux-gnueabihf-ar,ar)) rcs $@ $^

$(OUT)/libbeearm.so: $(LIB_OBJ)
	$(CC) -shared $(LDFLAGS) -o $@ $^ $(LDLIBS)

$(OUT)/tests/%: tests/%.c $(OUT)/libbeearm.a $(TEST_LIB) $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(LDFLAGS) -o $@ $< $(TEST_LIB) $(OUT)/libbeearm.a $(LDLIBS)

# Run every unit-test program (under qemu for armhf); pytest does the same per program.
check: all
	@set -e; for t in $(TEST_BIN); do echo "== $$t"; $(RUN) $$t; done

size: $(OUT)/libbeearm.a
	$(if $(filter none-eabi,$(VARIANT)),arm-none-eabi-size,size) -t $(OUT)/libbeearm.a

# ---- the firmware runtime (fw/runtime + fw/port) -------------------------------------
# fw/runtime/*.c is OS-independent and built once per port with that port's osal_port.h:
#   host/sanitize  fw-host: the SIL controller (POSIX OSAL, SIL HAL)     make fw-host
#   none-eabi      the kernel-less bare-metal image of control path + HAL  make image
#   none-eabi      the same image as a board in HIL mode (SIL HAL, plant on UART0)  make image-hil
#   fw-arm         the FreeRTOS image [HIL=1]                             make fw-arm
#   (any of the three for the emulated board: BOARD=emu; all of them: emu-images)
RT_SRC     := runtime/runtime.c runtime/armio.c runtime/homing.c
RT_HEADERS := $(wildcard runtime/*.h port/*/*.h)
POSIX_SRC  := $(RT_SRC) runtime/hal_sil.c runtime/hil_link.c $(sort $(wildcard port/posix/*.c))
POSIX_OBJ  := $(patsubst %.c,$(OUT)/obj/posix/%.o,$(POSIX_SRC))

.PHONY: fw-host image image-hil fw-arm osal-test hal-sil-test
fw-host: $(OUT)/fw-host

# Unit test of the POSIX OSAL backend (tests/fw/test_fw_host.py runs it natively and under
# sanitizers).
osal-test: $(OUT)/tests/posix/test_osal_posix

$(OUT)/tests/posix/test_osal_posix: tests/posix/test_osal_posix.c $(OUT)/obj/posix/port/posix/osal_posix.o
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -Iport/posix $(LDFLAGS) -o $@ $^ -lpthread

# Unit test of the SIL HAL, the bank model fw-host and the HIL image run on (same runs).
hal-sil-test: $(OUT)/tests/posix/test_hal_sil

$(OUT)/tests/posix/test_hal_sil: tests/posix/test_hal_sil.c $(OUT)/obj/posix/runtime/hal_sil.o
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -Iruntime -Itests $(LDFLAGS) -o $@ $^

$(OUT)/obj/posix/%.o: %.c $(HEADERS) $(RT_HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -Iruntime -Iport/posix -c $< -o $@

$(OUT)/fw-host: $(POSIX_OBJ) $(OUT)/libbeearm.a
	$(CC) $(LDFLAGS) -o $@ $(POSIX_OBJ) $(OUT)/libbeearm.a $(LDLIBS) -lpthread

# The board's sensing/actuation path as fw-host links it: armio over the SIL bank model,
# the very objects above (position-independent in VARIANT=host).  The tuning episode
# (sim/cplant/episode.c) links them, so tuning runs the board's conversions, not a copy.
.PHONY: sil-io
sil-io: $(OUT)/obj/posix/runtime/armio.o $(OUT)/obj/posix/runtime/hal_sil.o

# ---- the Cortex-A9 images: OS axis x board axis ---------------------------------------
# OS axis: port/baremetal (super-loop) or port/freertos (the production build).
# Board axis: BOARD=de1soc (default) or BOARD=emu (QEMU npcm750-evb, `make emu`):
# fw/board/$(BOARD)/board.h holds every address and clock that differs; the start-up,
# MMU/cache set-up, GIC, timer and UART code (port/hps) is the same for both.  Images go
# to build/fw/none-eabi/ (DE1-SoC) or build/emu/ (emulated board); the core library is
# board-independent and shared.
#   image / image-hil        kernel-less image, MMIO HAL / HIL (SIL HAL, plant on the UART)
#   fw-arm [HIL=1]           FreeRTOS image, MMIO / HIL
#   emu-images               all four for the emulated board (BOARD=emu)
BOARD   ?= de1soc
ifeq ($(BOARD),de1soc)
  IMG   := $(OUT)
else
  IMG   := $(ROOT)/build/$(BOARD)
endif
BOARD_H := board/$(BOARD)/board.h
ifeq ($(wildcard $(BOARD_H)),)
  ifneq ($(filter image image-hil fw-arm emu-images emu-fpu-test,$(MAKECMDGOALS)),)
    $(error unknown BOARD=$(BOARD): no $(BOARD_H))
  endif
endif
HPS_INC     := -Iruntime -Iport/hps -Iboard/$(BOARD)
HPS_HEADERS := $(wildcard port/hps/*.h) $(BOARD_H)
HPS_LDFLAGS := -nostartfiles -T port/hps/hps.ld --specs=nosys.specs -Wl,--gc-sections
HPS_SRC     := port/hps/uart.c port/hps/cpu.c port/hps/hps_params.c
STARTUP_OBJ := $(IMG)/obj/startup.o

$(STARTUP_OBJ): port/hps/startup.S $(HPS_HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(filter -mcpu=% -mfpu=% -mfloat-abi=%,$(CFLAGS)) -Iboard/$(BOARD) -c $< -o $@

# The kernel-less image: control path + MMIO HAL + UART, super-loop, linked with newlib
# at 0x00100000 (port/hps/hps.ld).  CI builds it with -Werror.
IMAGE_SRC := $(RT_SRC) runtime/hal_mmio.c port/baremetal/osal_baremetal.c $(HPS_SRC) port/hps/main_baremetal.c
IMAGE_OBJ := $(patsubst %.c,$(IMG)/obj/bm/%.o,$(IMAGE_SRC)) $(STARTUP_OBJ)

image: $(IMG)/beearm-baremetal.elf
	arm-none-eabi-size $<

$(IMG)/obj/bm/%.o: %.c $(HEADERS) $(RT_HEADERS) $(HPS_HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(HPS_INC) -Iport/baremetal -c $< -o $@

$(IMG)/beearm-baremetal.elf: $(IMAGE_OBJ) $(OUT)/libbeearm.a port/hps/hps.ld
	$(CC) $(CFLAGS) $(HPS_LDFLAGS) -o $@ $(IMAGE_OBJ) $(OUT)/libbeearm.a -lm

# The board in HIL mode: the same super-loop built with -DBK_HIL_BOARD over the SIL HAL
# (nothing writes the FPGA bank: its outputs stay inert) and the HIL plant link sharing
# the UART with the host link at BK_HIL_BAUD (docs/runtime.md).  The link map lists
# every object linked (tests/wire/test_hil_board.py checks hal_mmio is not).
HIL_IMAGE_SRC := $(RT_SRC) runtime/hal_sil.c runtime/hil_link.c port/baremetal/osal_baremetal.c $(HPS_SRC) port/hps/main_baremetal.c
HIL_IMAGE_OBJ := $(patsubst %.c,$(IMG)/obj/bmhil/%.o,$(HIL_IMAGE_SRC)) $(STARTUP_OBJ)

image-hil: $(IMG)/beearm-baremetal-hil.elf
	arm-none-eabi-size $<

$(IMG)/obj/bmhil/%.o: %.c $(HEADERS) $(RT_HEADERS) $(HPS_HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -DBK_HIL_BOARD $(HPS_INC) -Iport/baremetal -c $< -o $@

$(IMG)/beearm-baremetal-hil.elf: $(HIL_IMAGE_OBJ) $(OUT)/libbeearm.a port/hps/hps.ld
	$(CC) $(CFLAGS) $(HPS_LDFLAGS) -Wl,-Map=$(IMG)/beearm-baremetal-hil.map -o $@ $(HIL_IMAGE_OBJ) $(OUT)/libbeearm.a -lm

# The FreeRTOS image: make -C fw fw-arm [HIL=1] [FREERTOS_KERNEL_PATH=…] -> beearm-freertos.elf
# (HIL=1: beearm-freertos-hil.elf).  FREERTOS_KERNEL_PATH: a FreeRTOS-Kernel V11 checkout
# (its GCC/ARM_CA9 port); by default ../shared/third_party/FreeRTOS-Kernel beside this
# repository when it exists (the copy CI builds from); a user's own path overrides it.
FREERTOS_KERNEL_PATH ?= $(if $(wildcard $(ROOT)/../shared/third_party/FreeRTOS-Kernel/tasks.c),$(abspath $(ROOT)/../shared/third_party/FreeRTOS-Kernel),)
FRT        := $(FREERTOS_KERNEL_PATH)
FRT_PORT   := $(FRT)/portable/GCC/ARM_CA9
FRT_INC    := -I$(FRT)/include -I$(FRT_PORT) -Iport/freertos
FRT_CHECK   = @test -n "$(FRT)" -a -f "$(FRT)/tasks.c" || { echo "no FreeRTOS kernel: set FREERTOS_KERNEL_PATH to a FreeRTOS-Kernel V11 checkout"; exit 2; }
FRT_KOBJ   := $(patsubst $(FRT)/%.c,$(IMG)/obj/frtk/%.o,$(FRT)/tasks.c $(FRT)/queue.c $(FRT)/list.c $(FRT_PORT)/port.c) $(IMG)/obj/frtk/portASM.o
FRT_SRC_COMMON := $(RT_SRC) $(HPS_SRC) port/hps/gic.c $(sort $(wildcard port/freertos/*.c))
# HIL=1: the board in HIL mode (main_freertos.c BK_HIL_BOARD: SIL HAL, plant on the UART).
ifeq ($(HIL),1)
  FRT_SRC  := $(FRT_SRC_COMMON) runtime/hal_sil.c runtime/hil_link.c
  FRT_DEFS := -DBK_HIL_BOARD
  FRT_NAME := beearm-freertos-hil
else
  FRT_SRC  := $(FRT_SRC_COMMON) runtime/hal_mmio.c
  FRT_DEFS :=
  FRT_NAME := beearm-freertos
endif
# FPU_CLOBBER=1 (tests only): the IRQ handler scribbles over the VFP registers
# (hps_irq.c, BK_TEST_CLOBBER_FPU_IN_IRQ) to prove the port saves them.
ifeq ($(FPU_CLOBBER),1)
  FRT_DEFS += -DBK_TEST_CLOBBER_FPU_IN_IRQ
  FRT_NAME := $(FRT_NAME)-fpuclobber
endif
FRT_OBJ    := $(patsubst %.c,$(IMG)/obj/$(FRT_NAME)/%.o,$(FRT_SRC))

fw-arm:
	$(FRT_CHECK)
	$(MAKE) VARIANT=none-eabi $(IMG)/$(FRT_NAME).elf

$(IMG)/obj/$(FRT_NAME)/%.o: %.c $(HEADERS) $(RT_HEADERS) $(HPS_HEADERS) port/freertos/FreeRTOSConfig.h
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(FRT_DEFS) $(HPS_INC) $(FRT_INC) -c $< -o $@

# The kernel is third-party code: our warning set is not applied to it.
$(IMG)/obj/frtk/%.o: $(FRT)/%.c port/freertos/FreeRTOSConfig.h $(BOARD_H)
	@mkdir -p $(dir $@)
	$(CC) -std=c11 -O2 -mcpu=cortex-a9 -mfpu=neon -mfloat-abi=hard -ffreestanding -ffunction-sections -fdata-sections -Iboard/$(BOARD) $(FRT_INC) -c $< -o $@

$(IMG)/obj/frtk/portASM.o: $(FRT_PORT)/portASM.S port/freertos/FreeRTOSConfig.h $(BOARD_H)
	@mkdir -p $(dir $@)
	$(CC) -mcpu=cortex-a9 -mfpu=neon -mfloat-abi=hard -Iboard/$(BOARD) $(FRT_INC) -c $< -o $@

$(IMG)/$(FRT_NAME).elf: $(FRT_OBJ) $(FRT_KOBJ) $(STARTUP_OBJ) $(OUT)/libbeearm.a port/hps/hps.ld
	$(CC) $(CFLAGS) $(HPS_LDFLAGS) -Wl,-Map=$(IMG)/$(FRT_NAME).map -o $@ $(FRT_OBJ) $(FRT_KOBJ) $(STARTUP_OBJ) $(OUT)/libbeearm.a -lm
	arm-none-eabi-size $@

# Every image for the emulated board (make -C fw VARIANT=none-eabi BOARD=emu emu-images).
.PHONY: emu-images emu-fpu-test
emu-images: $(IMG)/beearm-baremetal.elf $(IMG)/beearm-baremetal-hil.elf
	$(FRT_CHECK)
	$(MAKE) VARIANT=none-eabi BOARD=$(BOARD) fw-arm
	$(MAKE) VARIANT=none-eabi BOARD=$(BOARD) fw-arm HIL=1
emu-fpu-test:
	$(MAKE) VARIANT=none-eabi BOARD=$(BOARD) fw-arm HIL=1 FPU_CLOBBER=1

clean:
	rm -rf $(OUT)
