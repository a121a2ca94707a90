/* One serial line carrying two peers: the host link and the plant's HIL link.
 *
 * A board in HIL mode has one UART.  On it travel, in both directions, the host's
 * frames (commands, replies, telemetry) and the plant's (HIL_SENSE in, HIL_ACTUATE
 * out), framed alike (docs/protocol.md).  The two are told apart by message TYPE alone
 * (no protocol change): HIL_SENSE and HIL_ACTUATE belong to the plant, every other type
 * to the host.  Types both peers use (HELLO, PING/PONG, NAK) are therefore the host's on
 * a shared line; the host-side multiplexer (host/beearm/wire/mux.py) answers the plant server's
 * HELLO and PING itself and never forwards plant NAKs, so the firmware sees one peer
 * per type.  docs/runtime.md ("HIL over one serial line") has the whole contract.
 *
 * This is the decoding half, portable core (no OS, no I/O): one decoder for the line,
 * each valid frame classified; malformed frames are dropped and counted (they cannot be
 * attributed to either peer).  The serialising half is the port's: actuations and host
 * frames go through ONE transmit FIFO, whole frames at a time. */
#ifndef BEEARM_HIL_DEMUX_H
#define BEEARM_HIL_DEMUX_H

#include <stddef.h>
#include <stdint.h>

#include "beearm/protocol.h"

typedef enum {
    BK_LINE_NONE = -1, /* no frame ended, or a malformed one was dropped */
    BK_LINE_HOST = 0,
    BK_LINE_PLANT = 1,
} bk_line_side_t;

/* Which peer a message type belongs to on a shared line. */
bk_line_side_t bk_line_route(uint8_t type);

typedef struct {
    bk_decoder_t dec;
    uint32_t frames[2]; /* valid frames routed to the host / the plant */
    uint32_t dropped; /* malformed frames, all reasons (per reason: dec.dropped) */
} bk_line_demux_t;

void bk_line_demux_init(bk_line_demux_t *d);

/* Push bytes until one frame ends (valid or dropped) or all n are used; returns the
 * bytes consumed.  *side says where a valid frame (in *out, valid until the next push)
 * goes, or BK_LINE_NONE.  Call again with the rest. */
size_t bk_line_demux_feed(bk_line_demux_t *d, const uint8_t *data, size_t n, bk_frame_t *out,
                          bk_line_side_t *side);

#endif
