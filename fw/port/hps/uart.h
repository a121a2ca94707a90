/* HPS UART0 (Synopsys DW 16550-compatible, 0xFFC02000): the board's USB-UART on the
 * DE1-SoC (the "UART-to-USB" mini-B connector), polled, 115200 8N1.
 * TX goes through a ring buffer drained by bk_uart_poll_tx(), so the control loop never
 * waits for the wire; a full ring drops the whole frame (counted), never half of it. */
#ifndef BEEARM_HPS_UART_H
#define BEEARM_HPS_UART_H

#include <stddef.h>
#include <stdint.h>

void bk_uart_init(uint32_t baud);
/* Queue a complete frame; returns 0, or -1 (dropped) when it does not fit. */
int bk_uart_send(const uint8_t *data, size_t len);
/* Move queued bytes into the UART FIFO while it has room. */
void bk_uart_poll_tx(void);
/* One received byte into *b: 1, or 0 when none is waiting. */
int bk_uart_getc(uint8_t *b);
uint32_t bk_uart_tx_dropped(void);

#endif
