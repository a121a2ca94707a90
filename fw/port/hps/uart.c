/* Polled driver for the board's UART (see uart.h).  Register offsets per the Cyclone V
 * HPS TRM (UART chapter; 16550 layout with 32-bit spacing); base and input clock from
 * board.h (the DE1-SoC's UART0 at l4_sp_clk = 100 MHz, the emulated board's 16550). */
#include "uart.h"

#include "board.h"

#define UART_BASE BK_BOARD_UART_BASE
#define REG(off) (*(volatile uint32_t *)(UART_BASE + (off)))
#define RBR_THR_DLL 0x00u
#define IER_DLH 0x04u
#define FCR 0x08u
#define LCR 0x0Cu
#define LSR 0x14u
#define LSR_DR 0x01u
#define LSR_THRE 0x20u

#define BK_UART_CLK_HZ BK_BOARD_UART_CLK_HZ

#define TX_RING 4096u
static uint8_t ring[TX_RING];
static uint32_t head, tail, dropped;

void bk_uart_init(uint32_t baud)
{
    /* nearest integer divisor, at least 1 (a slow input clock cannot go faster) */
    uint32_t div = (BK_UART_CLK_HZ + 8u * baud) / (16u * baud);
    if (div == 0u)
        div = 1u;
    if (div > 0xFFFFu)
        div = 0xFFFFu;
    REG(LCR) = 0x80u; /* DLAB */
    REG(RBR_THR_DLL) = div & 0xFFu;
    REG(IER_DLH) = (div >> 8) & 0xFFu;
    REG(LCR) = 0x03u; /* 8N1, DLAB off */
    REG(FCR) = 0x07u; /* FIFOs on and cleared */
    REG(IER_DLH) = 0; /* polled */
}

int bk_uart_send(const uint8_t *data, size_t len)
{
    uint32_t used = head - tail;
    if (len > TX_RING - used) {
        dropped++;
        return -1;
    }
    for (size_t i = 0; i < len; i++)
        ring[(head + i) % TX_RING] = data[i];
    head += (uint32_t)len;
    return 0;
}

void bk_uart_poll_tx(void)
{
    while (tail != head && (REG(LSR) & LSR_THRE)) {
        REG(RBR_THR_DLL) = ring[tail % TX_RING];
        tail++;
    }
}

int bk_uart_getc(uint8_t *b)
{
    if (!(REG(LSR) & LSR_DR))
        return 0;
    *b = (uint8_t)REG(RBR_THR_DLL);
    return 1;
}

uint32_t bk_uart_tx_dropped(void)
{
    return dropped;
}

void bk_uart_putc_raw(uint8_t c)
{
    while (!(REG(LSR) & LSR_THRE)) {
    }
    REG(RBR_THR_DLL) = c;
}
