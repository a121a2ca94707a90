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
# API; include/beearm/gen/*.h is generated from the Python single sources of truth
# (`make generate` at the top); tests/test_*.c are unit-test programs, one per concept.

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
TEST_SRC  := $(sort $(wildcard tests/test_*.c))
TEST_BIN  := $(patsubst tests/%.c,$(OUT)/tests/%,$(TEST_SRC))
TEST_LIB  := $(patsubst tests/%.c,$(OUT)/obj/tests/%.o,$(wildcard tests/lib_*.c))
HEADERS   := $(wildcard include/beearm/*.h include/beearm/gen/*.h tests/*.h)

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

# Every fw/fuzz/fuzz_<name>.c -> build/fw/fuzz/fuzz_<name> (tests/test_fuzz.py runs them).
fuzz:
	$(MAKE) VARIANT=fuzz all

$(OUT)/fuzz_%: fuzz/fuzz_%.c $(OUT)/libbeearm.a $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(LDFLAGS) -o $@ $< $(OUT)/libbeearm.a $(LDLIBS)

$(OUT)/obj/%.o: src/%.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -c $< -o $@

$(OUT)/obj/tests/%.o: tests/%.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -c $< -o $@

$(OUT)/libbeearm.a: $(CORE_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@
	$(if $(filter none-eabi,$(VARIANT)),arm-none-eabi-ar,$(if $(filter armhf,$(VARIANT)),arm-linux-gnueabihf-ar,ar)) rcs $@ $^

$(OUT)/libbeearm.so: $(CORE_OBJ)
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
#   fw-arm         the FreeRTOS image (needs FREERTOS_KERNEL_PATH)        make fw-arm
RT_SRC     := runtime/runtime.c runtime/armio.c
RT_HEADERS := $(wildcard runtime/*.h port/*/*.h)
POSIX_SRC  := $(RT_SRC) runtime/hal_sil.c runtime/hil_link.c $(sort $(wildcard port/posix/*.c))
POSIX_OBJ  := $(patsubst %.c,$(OUT)/obj/posix/%.o,$(POSIX_SRC))

.PHONY: fw-host image image-hil fw-arm osal-test hal-sil-test
fw-host: $(OUT)/fw-host

# Unit test of the POSIX OSAL backend (tests/test_fw_host.py runs it natively and under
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

# The kernel-less HPS image (VARIANT=none-eabi): control path + MMIO HAL + UART0, super-
# loop, linked with newlib at 0x00100000 (port/hps/hps.ld).  CI builds it with -Werror.
HPS_LDFLAGS := -nostartfiles -T port/hps/hps.ld --specs=nosys.specs -Wl,--gc-sections
IMAGE_SRC   := $(RT_SRC) runtime/hal_mmio.c port/baremetal/osal_baremetal.c port/hps/uart.c port/hps/main_baremetal.c
IMAGE_OBJ   := $(patsubst %.c,$(OUT)/obj/bm/%.o,$(IMAGE_SRC)) $(OUT)/obj/bm/startup.o

image: $(OUT)/beearm-baremetal.elf
	arm-none-eabi-size $<

$(OUT)/obj/bm/%.o: %.c $(HEADERS) $(RT_HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -Iruntime -Iport/baremetal -Iport/hps -c $< -o $@

$(OUT)/obj/bm/startup.o: port/hps/startup.S
	@mkdir -p $(dir $@)
	$(CC) $(filter -mcpu=% -mfpu=% -mfloat-abi=%,$(CFLAGS)) -c $< -o $@

$(OUT)/beearm-baremetal.elf: $(IMAGE_OBJ) $(OUT)/libbeearm.a port/hps/hps.ld
	$(CC) $(CFLAGS) $(HPS_LDFLAGS) -o $@ $(IMAGE_OBJ) $(OUT)/libbeearm.a -lm

# The board in HIL mode (VARIANT=none-eabi): the same super-loop built with -DBK_HIL_BOARD
# over the SIL HAL (nothing writes the FPGA bank: its outputs stay inert) and the HIL
# plant link sharing UART0 with the host link at BK_HIL_BAUD (docs/runtime.md).  The
# link map lists every object linked (tests/test_hil_board.py checks hal_mmio is not).
HIL_IMAGE_SRC := $(RT_SRC) runtime/hal_sil.c runtime/hil_link.c port/baremetal/osal_baremetal.c port/hps/uart.c port/hps/main_baremetal.c
HIL_IMAGE_OBJ := $(patsubst %.c,$(OUT)/obj/bmhil/%.o,$(HIL_IMAGE_SRC)) $(OUT)/obj/bm/startup.o

image-hil: $(OUT)/beearm-baremetal-hil.elf
	arm-none-eabi-size $<

$(OUT)/obj/bmhil/%.o: %.c $(HEADERS) $(RT_HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -DBK_HIL_BOARD -Iruntime -Iport/baremetal -Iport/hps -c $< -o $@

$(OUT)/beearm-baremetal-hil.elf: $(HIL_IMAGE_OBJ) $(OUT)/libbeearm.a port/hps/hps.ld
	$(CC) $(CFLAGS) $(HPS_LDFLAGS) -Wl,-Map=$(OUT)/beearm-baremetal-hil.map -o $@ $(HIL_IMAGE_OBJ) $(OUT)/libbeearm.a -lm

# The FreeRTOS image: make -C fw fw-arm FREERTOS_KERNEL_PATH=/path/to/FreeRTOS-Kernel
# (a checkout of the FreeRTOS kernel; its GCC/ARM_CA9 port) [HIL=1 for HIL mode; use
# a clean build dir when switching, the objects share names].  Not built in CI: the
# kernel cannot be fetched there.
fw-arm:
	@test -n "$(FREERTOS_KERNEL_PATH)" || { echo "set FREERTOS_KERNEL_PATH to a FreeRTOS-Kernel checkout"; exit 2; }
	$(MAKE) VARIANT=none-eabi $(ROOT)/build/fw/none-eabi/beearm-freertos.elf

FREERTOS_KERNEL_PATH ?=
FRT        := $(FREERTOS_KERNEL_PATH)
FRT_PORT   := $(FRT)/portable/GCC/ARM_CA9
FRT_INC    := -I$(FRT)/include -I$(FRT_PORT) -Iport/freertos
# HIL=1: the board in HIL mode (main_freertos.c BK_HIL_BOARD: SIL HAL, plant on UART0).
ifeq ($(HIL),1)
  FRT_SRC  := $(RT_SRC) runtime/hal_sil.c runtime/hil_link.c port/hps/uart.c $(sort $(wildcard port/freertos/*.c))
  FRT_DEFS := -DBK_HIL_BOARD
else
  FRT_SRC  := $(RT_SRC) runtime/hal_mmio.c port/hps/uart.c $(sort $(wildcard port/freertos/*.c))
  FRT_DEFS :=
endif
FRT_OBJ    := $(patsubst %.c,$(OUT)/obj/frt/%.o,$(FRT_SRC))
FRT_KOBJ   := $(patsubst $(FRT)/%.c,$(OUT)/obj/frt/kernel/%.o,$(FRT)/tasks.c $(FRT)/queue.c $(FRT)/list.c $(FRT_PORT)/port.c)

$(OUT)/obj/frt/port/freertos/hps_irq.o: port/freertos/hps_irq.c $(HEADERS) $(RT_HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -mgeneral-regs-only -Iruntime -Iport/hps $(FRT_INC) -c $< -o $@

$(OUT)/obj/frt/%.o: %.c $(HEADERS) $(RT_HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(FRT_DEFS) -Iruntime -Iport/hps $(FRT_INC) -c $< -o $@

# The kernel is third-party code: our warning set is not applied to it.
$(OUT)/obj/frt/kernel/%.o: $(FRT)/%.c
	@mkdir -p $(dir $@)
	$(CC) -std=c11 -O2 -mcpu=cortex-a9 -mfpu=neon -mfloat-abi=hard -ffreestanding $(FRT_INC) -c $< -o $@

$(OUT)/obj/frt/portASM.o: $(FRT_PORT)/portASM.S
	@mkdir -p $(dir $@)
	$(CC) -mcpu=cortex-a9 -mfpu=neon -mfloat-abi=hard $(FRT_INC) -c $< -o $@

$(OUT)/beearm-freertos.elf: $(FRT_OBJ) $(FRT_KOBJ) $(OUT)/obj/frt/portASM.o $(OUT)/obj/bm/startup.o $(OUT)/libbeearm.a
	$(CC) $(CFLAGS) $(HPS_LDFLAGS) -o $@ $^ -lm
	arm-none-eabi-size $@

clean:
	rm -rf $(OUT)
