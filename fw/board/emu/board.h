/* Board layer: the emulated board — QEMU's `npcm750-evb` machine (qemu-system-arm),
 * standing in for the DE1-SoC's HPS in CI (`make emu`, `beearm emulate`).
 *
 * It has what the firmware needs of the HPS: a Cortex-A9 MPCore (same private region
 * layout: SCU, GIC, global and private timers, at another PERIPHBASE), a PL310 L2
 * controller model, RAM at 0 and a 16550-compatible UART with 32-bit register stride —
 * the HPS UART's family.  It differs in the addresses and clocks below, and in what it
 * lacks: nothing sits at 0xFF200000 (no FPGA bridge: the MMIO image stops in its
 * documented no-FPGA state there; the emulated images that run are the HIL builds).
 * Both CPUs start at the ELF entry; start-up parks CPU1 (U-Boot holds it in reset on the
 * DE1-SoC).  Figures from QEMU 7.2's sources and measured here (docs/runtime.md):
 *   - the A9 global and private timers count every 10 ns at prescaler 0: 100 MHz
 *     (the HPS's PERIPHCLK is 231.25 MHz);
 *   - the UART model's input clock is 16 × 115200 Hz (baudbase 115200): divisor 1;
 *     the model does not pace bytes by the baud rate;
 *   - its GIC implements 5 priority bits like the A9 (the FreeRTOS port reads them back
 *     at scheduler start and asserts the count). */
#ifndef BEEARM_BOARD_H
#define BEEARM_BOARD_H

#define BK_BOARD_NAME "emu"

#define BK_BOARD_CPU_HZ 400000000u /* nominal; QEMU does not model CPU timing */
#define BK_BOARD_PERIPHCLK_HZ 100000000u

#define BK_BOARD_PERIPHBASE 0xF03FE000u
#define BK_BOARD_GIC_PRIORITY_LEVELS 32 /* 5 bits, as on silicon (the port checks it) */
#define BK_BOARD_L2C_BASE 0xF03FC000u
#define BK_BOARD_L2C_TAG_LATENCY 0x00000000u
#define BK_BOARD_L2C_DATA_LATENCY 0x00000010u

#define BK_BOARD_UART_BASE 0xF0001000u
#define BK_BOARD_UART_CLK_HZ 1843200u

#define BK_BOARD_GIC_ID_PRIVATE_TIMER 29u
#define BK_BOARD_GIC_ID_FPGA_TICK 72u /* nothing drives it here */

/* Same kinds as fw/board/de1soc/board.h:
 *   0x000      faulting (NULL dereferences abort), as on the DE1-SoC
 *   0x001–0x1FF  the machine's 512 MiB of RAM
 *   0xF00      the UARTs (0xF0001000 …)
 *   0xF03      the MPCore private region and the L2 controller
 *   0xFF2–0xFF3  where the DE1-SoC's lightweight bridge is: nothing is there, so a
 *              read aborts (external abort) — what the MMIO image meets */
#define BK_BOARD_MEMORY_MAP(X) \
    X(0x001u, 0x1FFu, NORMAL)  \
    X(0xF00u, 0x001u, DEVICE)  \
    X(0xF03u, 0x001u, DEVICE)  \
    X(0xFF2u, 0x002u, DEVICE)

#define BK_BOARD_BRIDGE_BASE 0xFF200000u

#endif
