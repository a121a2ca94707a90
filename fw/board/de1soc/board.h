/* Board layer: the Terasic DE1-SoC (Cyclone V SoC 5CSEMA5F31C6, dual Cortex-A9 MPCore).
 *
 * Everything that differs between the boards the Cortex-A9 images run on lives in one
 * header like this (fw/board/<board>/board.h, chosen by `BOARD=` in fw/Makefile); the
 * start-up code, the GIC/timer/UART drivers and the MMU set-up read only these names.
 * The other board is the emulated one, fw/board/emu/board.h (QEMU npcm750-evb).
 *
 * Sources: Cyclone V HPS Technical Reference Manual (address map, clock manager, UART),
 * Cortex-A9 MPCore TRM r4p1 (private memory region, GIC priority bits), PL310 TRM r3p3,
 * the Linux socfpga device tree (L2 latencies).  Clock figures are what the DE1-SoC's
 * preloader programs (Terasic GHRD handoff): MPU 925 MHz, l4_sp_clk 100 MHz. */
#ifndef BEEARM_BOARD_H
#define BEEARM_BOARD_H

#define BK_BOARD_NAME "de1soc"

/* Clocks (Hz).  PERIPHCLK feeds the MPCore private and global timers: mpu_clk / 4. */
#define BK_BOARD_CPU_HZ 925000000u
#define BK_BOARD_PERIPHCLK_HZ 231250000u

/* MPCore private memory region (PERIPHBASE): SCU +0x000, GIC CPU interface +0x100,
 * global timer +0x200, private timer/watchdog +0x600, GIC distributor +0x1000. */
#define BK_BOARD_PERIPHBASE 0xFFFEC000u
/* Priority bits the GIC implements: 5 on the Cortex-A9 MPCore (32 levels). */
#define BK_BOARD_GIC_PRIORITY_LEVELS 32
/* PL310 L2 cache controller (512 KiB, 8 ways); 0 = none.  Its address filtering (SDRAM
 * at 0) is set by the boot loader and left alone. */
#define BK_BOARD_L2C_BASE 0xFFFEF000u
/* PL310 TAG/DATA RAM latency registers: Linux socfpga.dtsi arm,tag-latency = <1 1 1>,
 * arm,data-latency = <2 1 1> (read, write, setup; the register holds cycles − 1). */
#define BK_BOARD_L2C_TAG_LATENCY 0x00000000u
#define BK_BOARD_L2C_DATA_LATENCY 0x00000010u

/* HPS UART0 (Synopsys DW APB UART, 16550 layout, 32-bit register stride), clocked by
 * l4_sp_clk.  This is the DE1-SoC's USB-UART (FT232R). */
#define BK_BOARD_UART_BASE 0xFFC02000u
#define BK_BOARD_UART_CLK_HZ 100000000u

/* Interrupt IDs (Cyclone V GIC map): MPCore private timer (PPI), FPGA f2h_irq0[0]. */
#define BK_BOARD_GIC_ID_PRIVATE_TIMER 29u
#define BK_BOARD_GIC_ID_FPGA_TICK 72u

/* Memory map for the MMU's flat (identity) translation table, 1 MiB sections.
 * X(first_mb, n_mb, kind): kind is NORMAL (write-back write-allocate cacheable,
 * shareable, executable), DEVICE (shareable Device, execute-never) or the default for
 * every MiB not listed: no access, so a stray pointer faults (docs/runtime.md).
 *   0x000      the first MiB: boot ROM/OCRAM remap, U-Boot's vectors; left faulting so
 *              that a NULL dereference aborts instead of reading garbage
 *   0x001–0x3FF  the DE1-SoC's 1 GiB DDR3 (the image at 0x00100000, its stacks, .bss)
 *   0xFF2–0xFF3  lightweight HPS-to-FPGA bridge: the beearm register bank (0xFF200000)
 *   0xFF4–0xFFF  HPS peripherals (UART0, clock/reset/system managers), MPCore private
 *              region, L2 controller, on-chip RAM */
#define BK_BOARD_MEMORY_MAP(X) \
    X(0x001u, 0x3FFu, NORMAL)  \
    X(0xFF2u, 0x002u, DEVICE)  \
    X(0xFF4u, 0x00Cu, DEVICE)

/* Physical address of the lightweight bridge (the register bank's window). */
#define BK_BOARD_BRIDGE_BASE 0xFF200000u

#endif
