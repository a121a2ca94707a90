/* The production image: the firmware runtime on FreeRTOS on the Cyclone V HPS.
 *
 * Tasks (priorities from beearm/osal.h, rate-monotonic):
 *   control  BK_PRIO_CONTROL  woken by the FPGA tick IRQ (f2h_irq0 → GIC 72 →
 *                             hps_irq.c → task notification); runs bk_rt_tick(), then
 *                             re-enables the (level) IRQ it masked in the ISR.  A
 *                             wait that times out (no FPGA tick for 10 periods) still
 *                             runs the tick, so the supervisor sees the silence and
 *                             faults LINK_LOSS instead of the loop hanging.
 *   link     BK_PRIO_LINK     UART0: bytes → decoder → bk_rt_host_frame(); drains the
 *                             TX ring (telemetry, replies) every kernel tick.
 * Built by `make -C fw fw-arm FREERTOS_KERNEL_PATH=…` (README "Board build").
 *
 * HIL mode (`make -C fw fw-arm HIL=1 …`, -DBK_HIL_BOARD): the board against the MuJoCo
 * plant over its one UART (fw/runtime/hil_link.c, shared wiring; host/beearm/wire/mux.py on the
 * PC), as the kernel-less image-hil does: SIL HAL instead of MMIO (nothing writes the
 * FPGA bank), UART0 at BK_HIL_BAUD, no FPGA tick IRQ — the link task signals the
 * control task for each HIL sense and the control task answers the actuation; it
 * busy-polls the UART (taskYIELD, below the control task's priority) because at
 * 1 Mbaud a 1 ms vTaskDelay could overrun the 128-byte RX FIFO with a table chunk.
 * Not built here: no FreeRTOS kernel sources in CI (the kernel-less image-hil is). */
#include "FreeRTOS.h"
#include "task.h"

#include "beearm/gen/table_layout.h"
#include "beearm/osal.h"
#include "beearm/protocol.h"
#include "cpu.h"
#include "runtime.h"
#include "uart.h"
#ifdef BK_HIL_BOARD
#include "hal_sil.h"
#include "hil_link.h"
static bk_hil_link_t hil;
#define UART_BAUD BK_HIL_BAUD
#else
#define UART_BAUD 115200u
#endif

int main(void);
uint32_t bk_port_os_ticks(void);
void bk_hps_tick_irq_init(bk_osal_event_t *control_tick);
void bk_hps_tick_irq_rearm(void);

#define TICK_NS 1000000u

static bk_rt_t rt;
static bk_osal_event_t tick_event;
static bk_osal_task_t control_task, link_task;
static StackType_t control_stack[8192], link_stack[4096];
static bk_osal_mutex_t uart_lock;

static void host_tx(void *ctx, const uint8_t *wire, size_t len)
{
    (void)ctx;
    bk_osal_mutex_lock(&uart_lock);
    (void)bk_uart_send(wire, len);
    bk_osal_mutex_unlock(&uart_lock);
}

/* OS_TICKS (hps_params.c): the kernel's tick count, which the emulator tests hold against
 * the global timer to prove the kernel tick arrives at configTICK_RATE_HZ. */
uint32_t bk_port_os_ticks(void)
{
    return (uint32_t)xTaskGetTickCount();
}

static void control(void *arg)
{
    (void)arg;
    for (;;) {
#ifdef BK_HIL_BOARD
        /* lockstep: a sense is the tick; a 1 s silence ticks without one (→ LINK_LOSS) */
        int got = bk_osal_event_wait(&tick_event, 1000u * TICK_NS) > 0;
        bk_rt_tick(&rt, 0);
        if (got)
            bk_hil_link_actuate(&hil, 0);
#else
        (void)bk_osal_event_wait(&tick_event, 10u * TICK_NS);
        bk_rt_tick(&rt, 0);
        bk_hps_tick_irq_rearm();
#endif
    }
}

static void link(void *arg)
{
    (void)arg;
    static bk_decoder_t dec;
    bk_decoder_init(&dec);
    for (;;) {
        uint8_t b;
#ifdef BK_HIL_BOARD
        (void)dec;
        while (bk_uart_getc(&b)) {
            int sensed;
            (void)bk_hil_link_bytes(&hil, &b, 1, &sensed);
            if (sensed)
                bk_osal_event_signal(&tick_event);
        }
#else
        while (bk_uart_getc(&b))
            bk_rt_host_bytes(&rt, &dec, &b, 1);
#endif
        bk_osal_mutex_lock(&uart_lock);
        bk_uart_poll_tx();
        bk_osal_mutex_unlock(&uart_lock);
#ifdef BK_HIL_BOARD
        taskYIELD();
#else
        vTaskDelay(1);
#endif
    }
}

int main(void)
{
    bk_uart_init(UART_BAUD);
    bk_osal_mutex_init(&uart_lock);
    bk_osal_event_init(&tick_event);
#ifdef BK_HIL_BOARD
    bk_hal_sil_reset(); /* the register model, before the runtime configures it */
#endif
    bk_rt_config_t cfg = {.tick_ns = TICK_NS,
                          .boot_kind = BK_TABLE_KIND_FOPID,
                          .telemetry_every = 50,
                          .host_tx = host_tx,
                          .host_ctx = 0};
    int rc = bk_rt_init(&rt, &cfg);
    if (rc != 0) {
        bk_cpu_report_inert(rc);
        for (;;) { /* inert: FPGA outputs stay inactive from reset */
        }
    }
#ifdef BK_HIL_BOARD
    bk_hil_link_init(&hil, &rt, 1, host_tx, 0); /* one FIFO: the UART ring */
#else
    bk_hps_tick_irq_init(&tick_event);
#endif
    bk_osal_task_start(&control_task, "control", control, 0, BK_PRIO_CONTROL, control_stack,
                       sizeof control_stack);
    bk_osal_task_start(&link_task, "link", link, 0, BK_PRIO_LINK, link_stack, sizeof link_stack);
    vTaskStartScheduler(); /* never returns */
    for (;;) {
    }
}
