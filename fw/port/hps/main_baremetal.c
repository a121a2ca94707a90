/* The kernel-less image of the control path on the HPS: the same runtime as fw-host
 * and the FreeRTOS image, in a super-loop.  Two builds of this file (fw/Makefile):
 *
 * `make -C fw VARIANT=none-eabi image` — the board on its FPGA (MMIO HAL), UART0 at
 * 115200 baud carrying the host link:
 *   tick pending in the FPGA bank?  → bk_rt_tick() (the control law, supervisor, PWM)
 *   bytes on UART0?                 → protocol decoder → bk_rt_host_frame()
 *   queued frames                   → UART0
 * It exists so CI can prove that everything except the kernel cross-compiles and links
 * for the Cortex-A9 (-Werror) and can report its size; it is also a usable minimal
 * controller for bring-up (no IRQ set-up needed: the tick is polled).
 *
 * `make -C fw VARIANT=none-eabi image-hil` (-DBK_HIL_BOARD) — the board in HIL mode
 * against the MuJoCo plant (`beearm hil --port DEV --baud BK_HIL_BAUD`): SIL HAL
 * instead of MMIO, so nothing writes the FPGA bank and its outputs stay inert from
 * reset; UART0 at BK_HIL_BAUD carries the host link AND the plant's HIL link
 * (fw/runtime/hil_link.c, shared wiring; host/beearm/wire/mux.py on the PC splits them):
 *   bytes on UART0 → routed by type; host frames → bk_rt_host_frame()
 *   a HIL sense    → the tick edge: bk_rt_tick(), then the actuation queued on UART0
 *                    behind the tick's telemetry
 *   no sense for HIL_LOCKSTEP_TIMEOUT_NS → a tick without a snapshot, so a vanished
 *                    plant becomes FAULT LINK_LOSS after LINK_TIMEOUT_TICKS of them.
 * Lockstep: the tick is the sense frame, not the FPGA timer, so any baud rate works,
 * only slower than real time (docs/runtime.md has bytes per tick and ticks/s).
 *
 * The FreeRTOS image (fw/port/freertos) is the production build. */
#include "beearm/protocol.h"
#include "beearm/gen/table_layout.h"
#include "cpu.h"
#include "runtime.h"
#include "uart.h"
#ifdef BK_HIL_BOARD
#include "beearm/osal.h"
#include "hal_sil.h"
#include "hil_link.h"
#endif

int main(void);

static bk_rt_t rt;

static void host_tx(void *ctx, const uint8_t *wire, size_t len)
{
    (void)ctx;
    (void)bk_uart_send(wire, len);
}

#ifdef BK_HIL_BOARD
/* How long the super-loop waits for a sense before ticking without one (the plant's
 * own timeout is 2 s; hil.LOCKSTEP_TIMEOUT_MS is the same 1 s for fw-host). */
#define HIL_LOCKSTEP_TIMEOUT_NS 1000000000u

int main(void)
{
    static bk_hil_link_t hil;
    bk_uart_init(BK_HIL_BAUD);
    bk_hal_sil_reset();
    /* 20 Hz telemetry until the host asks for more (the HIL runner sets 1 per tick). */
    bk_rt_config_t cfg = {.tick_ns = 1000000u,
                          .boot_kind = BK_TABLE_KIND_FOPID,
                          .telemetry_every = 50,
                          .host_tx = host_tx,
                          .host_ctx = 0};
    int rc = bk_rt_init(&rt, &cfg);
    if (rc != 0) {
        bk_cpu_report_inert(rc);
        for (;;) { /* a bad compiled-in table: stay inert */
        }
    }
    /* One FIFO (the UART ring) for host frames and actuations: whole frames, in order. */
    bk_hil_link_init(&hil, &rt, 1, host_tx, 0);
    uint64_t last = bk_osal_now_ns();
    for (;;) {
        uint8_t b;
        int sensed = 0;
        while (!sensed && bk_uart_getc(&b))
            (void)bk_hil_link_bytes(&hil, &b, 1, &sensed);
        uint64_t now = bk_osal_now_ns();
        if (sensed) {
            bk_rt_tick(&rt, 0);
            bk_hil_link_actuate(&hil, 0);
            last = now;
        } else if (now - last > HIL_LOCKSTEP_TIMEOUT_NS) {
            bk_rt_tick(&rt, 0); /* no snapshot: counts towards LINK_LOSS */
            last = now;
        }
        bk_uart_poll_tx();
    }
}
#else
int main(void)
{
    static bk_decoder_t dec;
    bk_uart_init(115200u);
    /* 20 Hz telemetry: 160-byte records fit 115200 baud with room for replies. */
    bk_rt_config_t cfg = {.tick_ns = 1000000u,
                          .boot_kind = BK_TABLE_KIND_FOPID,
                          .telemetry_every = 50,
                          .host_tx = host_tx,
                          .host_ctx = 0};
    int rc = bk_rt_init(&rt, &cfg);
    if (rc != 0) {
        /* No bank, a wrong bitstream or a bad compiled-in table: say so once on the UART
         * and stay inert.  The FPGA outputs are inactive from reset and nothing here arms
         * them.  (Where nothing answers at the bridge at all, the probe's load aborts
         * instead: the fault report, then parked — the same drives-off outcome.) */
        bk_cpu_report_inert(rc);
        for (;;) {
        }
    }
    bk_decoder_init(&dec);
    for (;;) {
        if (bk_io_tick_pending())
            bk_rt_tick(&rt, 0);
        uint8_t b;
        while (bk_uart_getc(&b))
            bk_rt_host_bytes(&rt, &dec, &b, 1);
        bk_uart_poll_tx();
    }
}
#endif
