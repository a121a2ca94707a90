/* The board's UART (board.h: BK_BOARD_UART_BASE, BK_BOARD_UART_CLK_HZ).  On the DE1-SoC:
 * HPS UART0 (Synopsys DW 16550-compatible, 0xFFC02000), the board's USB-UART (the
 * "UART-to-USB" mini-B connector, an FTDI FT232R), polled, 8N1.  The emulated board's
 * 16550 model has a 1.8432 MHz input clock (divisor 1 for any rate ≥ 115200 baud) and
 * does not pace bytes at the baud rate.
 * Baud = l4_sp_clk / (16 · divisor), l4_sp_clk = 100 MHz, integer divisor (this DW
 * APB UART has no fractional divisor): 115200 → divisor 54 → 115741 baud (+0.47 %).
 * BK_HIL_BAUD, the HIL image's rate: divisor 6 → 1 041 667 baud exactly; the FT232R
 * makes 3 MHz / 2.875 = 1 043 478 baud of it (+0.17 %, far inside the ±2 % a UART
 * tolerates).  The faster divisors miss what the FT232R can make (≤ 3 Mbaud in steps
 * of 3 MHz / (n + k/8)) by 4 % (divisor 2: 3.125 M, 3: 2.083 M, 4: 1.5625 M) or 1 %
 * (5: 1.25 M); the host opens the port at BK_HIL_BAUD (pyserial sets any rate).
 * TX goes through a ring buffer drained by bk_uart_poll_tx(), so the control loop never
 * waits for the wire; a full ring drops the whole frame (counted), never half of it. */
#ifndef BEEARM_HPS_UART_H
#define BEEARM_HPS_UART_H

#include <stddef.h>
#include <stdint.h>

#include "beearm/gen/hil_line.h" /* BK_HIL_BAUD, from host/beearm/wire/mux.py */

void bk_uart_init(uint32_t baud);
/* Queue a complete frame; returns 0, or -1 (dropped) when it does not fit. */
int bk_uart_send(const uint8_t *data, size_t len);
/* Move queued bytes into the UART FIFO while it has room. */
void bk_uart_poll_tx(void);
/* One received byte into *b: 1, or 0 when none is waiting. */
int bk_uart_getc(uint8_t *b);
uint32_t bk_uart_tx_dropped(void);
/* One byte straight to the UART, waiting for room: the fault report only (it bypasses
 * the ring, whose state is unknown after a fault). */
void bk_uart_putc_raw(uint8_t c);

#endif
