/* The kernel-less image of the control path on the HPS: the same runtime as fw-host
 * and the FreeRTOS image, over the MMIO HAL, in a super-loop:
 *   tick pending in the FPGA bank?  → bk_rt_tick() (the control law, supervisor, PWM)
 *   bytes on UART0?                 → protocol decoder → bk_rt_host_frame()
 *   queued frames                   → UART0
 * It exists so CI can prove that everything except the kernel cross-compiles and links
 * for the Cortex-A9 (-Werror) and can report its size; it is also a usable minimal
 * controller for bring-up (no IRQ set-up needed: the tick is polled).  The FreeRTOS
 * image (fw/port/freertos) is the production build. */
#include "beearm/protocol.h"
#include "beearm/gen/table_layout.h"
#include "runtime.h"
#include "uart.h"

int main(void);

static bk_rt_t rt;
static bk_decoder_t dec;

static void host_tx(void *ctx, const uint8_t *wire, size_t len)
{
    (void)ctx;
    (void)bk_uart_send(wire, len);
}

int main(void)
{
    bk_uart_init(115200u);
    /* 20 Hz telemetry: 160-byte records fit 115200 baud with room for replies. */
    bk_rt_config_t cfg = {.tick_ns = 1000000u, .boot_kind = BK_TABLE_KIND_FOPID,
                          .telemetry_every = 50, .host_tx = host_tx, .host_ctx = 0};
    if (bk_rt_init(&rt, &cfg) != 0) {
        /* No bank, a wrong bitstream or a bad compiled-in table: stay inert.  The FPGA
         * outputs are inactive from reset and nothing here arms them. */
        for (;;) {
        }
    }
    bk_decoder_init(&dec);
    for (;;) {
        if (bk_io_tick_pending()) bk_rt_tick(&rt, 0);
        uint8_t b;
        while (bk_uart_getc(&b)) bk_rt_host_bytes(&rt, &dec, &b, 1);
        bk_uart_poll_tx();
    }
}
