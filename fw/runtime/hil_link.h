/* The controller's end of the HIL plant link, shared by fw-host and the board's HIL
 * image (docs/runtime.md "HIL plant link").
 *
 * The plant (sim/server.py) owns the clock: each HIL_SENSE (tick k, sim time, six
 * encoder counts, quadrature-error bits) is the FPGA tick edge of the SIL HAL
 * (bk_hal_sil_sense: snapshot latched, TICK_STATUS.PENDING set); the port then runs
 * bk_rt_tick() and answers bk_hil_link_actuate(): HIL_ACTUATE echoing k with the drive
 * state the pins would show (bk_hal_sil_actuation: Q1.15 duties, enable bits).
 *
 * Two wirings:
 *   dedicated  the plant link is its own byte stream (fw-host --plant tcp://…): every
 *              frame on it is the plant's; its HELLO is answered (role FIRMWARE, HIL),
 *              PING with PONG, other frames ignored; malformed frames are counted in
 *              the PLANT_DROPPED parameter.  bk_hil_link_hello() greets the plant.
 *   shared     one line carries the host link too (the board's UART, fw-host --plant
 *              shared): frames are routed by type (beearm/hil_demux.h): HIL_SENSE →
 *              the plant side, everything else → bk_rt_host_frame(); malformed frames
 *              are counted in HOST_DROPPED (the line is the host link).  Nothing is
 *              sent to the plant but actuations: the host-side multiplexer answers the
 *              plant server's HELLO/PING.
 * `tx` must not block and must keep whole frames in order with the port's host_tx on a
 * shared line (one FIFO), so a tick's telemetry precedes its actuation.
 * Locking: the SIL register model is fed under rt->lock; call from one task at a time. */
#ifndef BEEARM_HIL_LINK_H
#define BEEARM_HIL_LINK_H

#include <stddef.h>
#include <stdint.h>

#include "beearm/hil_demux.h"
#include "runtime.h"

typedef struct {
    bk_rt_t *rt;
    int shared;
    bk_rt_tx_fn tx; /* plant-bound frames */
    void *tx_ctx;
    bk_line_demux_t line;
    uint32_t sense_tick; /* tick of the latest accepted sense */
    uint8_t have_sense;
    uint32_t senses; /* accepted senses */
    uint32_t ignored; /* plant frames not acted on (invalid sense body, replies, others) */
} bk_hil_link_t;

void bk_hil_link_init(bk_hil_link_t *l, bk_rt_t *rt, int shared, bk_rt_tx_fn tx, void *tx_ctx);
/* Dedicated link: our HELLO to the plant (once, at connect).  Shared: nothing. */
void bk_hil_link_hello(bk_hil_link_t *l);
/* Bytes from the plant link / shared line.  Stops right after the first accepted sense
 * (*sensed = 1: run the tick, then actuate) so the caller keeps the rest for later;
 * returns the bytes consumed. */
size_t bk_hil_link_bytes(bk_hil_link_t *l, const uint8_t *data, size_t n, int *sensed);
/* HIL_ACTUATE for the latest sense: the drive state now, or all off (zero != 0). */
void bk_hil_link_actuate(bk_hil_link_t *l, int zero);

#endif
