/* beearm wire protocol: frame encoder, incremental stream decoder, body validator.
 *
 * Frame before COBS (little-endian): type u8 | flags u8 | seq u16 | body | crc16 u16,
 * CRC-16/CCITT-FALSE over type..body; on the wire COBS(frame) followed by 0x00.  The
 * message catalogue (ids, lengths, layouts, ranges, units) is generated into
 * beearm/gen/protocol_ids.h from host/beearm/wire/spec.py; docs/protocol.md is the spec.
 *
 * Decoder: one byte at a time (bk_decoder_push) or in chunks (bk_decoder_feed); COBS is
 * undone on the fly into a fixed BK_PROTO_MAX_RAW buffer.  Each 0x00 that ends a
 * non-empty frame yields one verdict, the first that applies: OVERSIZE, BAD_COBS, RUNT,
 * BAD_CRC, UNKNOWN_TYPE, BAD_LENGTH, else FRAME.  Drops are counted per reason and
 * never delivered; decoding restarts after the delimiter.  Memory safety holds for any
 * byte stream (fuzzed: fw/fuzz/fuzz_protocol.c).  No allocation, no I/O.
 *
 * A delivered frame's body points into the decoder's buffer and stays valid until the
 * next byte is pushed. */
#ifndef BEEARM_PROTOCOL_H
#define BEEARM_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#include "beearm/gen/protocol_ids.h"

typedef enum {
    BK_RX_NONE = 0, /* byte absorbed, no frame ended (or idle 0x00) */
    BK_RX_FRAME, /* valid frame in *out */
    BK_RX_OVERSIZE, /* dropped: more than BK_PROTO_MAX_RAW decoded bytes */
    BK_RX_BAD_COBS, /* dropped: delimiter inside a COBS block */
    BK_RX_RUNT, /* dropped: shorter than header + CRC */
    BK_RX_BAD_CRC, /* dropped: CRC-16 mismatch */
    BK_RX_UNKNOWN_TYPE, /* dropped: type not in the catalogue */
    BK_RX_BAD_LENGTH, /* dropped: body length not allowed for the type */
} bk_rx_t;

#define BK_RX_DROP_FIRST BK_RX_OVERSIZE
#define BK_RX_DROP_COUNT 6

typedef struct {
    uint8_t type;
    uint8_t flags;
    uint16_t seq;
    uint16_t body_len;
    const uint8_t *body;
} bk_frame_t;

typedef struct {
    uint8_t buf[BK_PROTO_MAX_RAW];
    uint16_t len; /* decoded bytes in buf */
    uint8_t remaining; /* data bytes left in the current COBS block */
    uint8_t code; /* current block's code byte (0xFF: no implied zero) */
    uint8_t started; /* a non-zero byte arrived since the last delimiter */
    uint8_t overflow; /* frame exceeded buf: skip to the delimiter */
    uint32_t frames; /* valid frames delivered */
    uint32_t dropped[BK_RX_DROP_COUNT]; /* by reason, index = verdict - FIRST */
} bk_decoder_t;

void bk_decoder_init(bk_decoder_t *d);

/* Push one byte.  Returns BK_RX_FRAME with *out filled, a drop verdict, or BK_RX_NONE. */
bk_rx_t bk_decoder_push(bk_decoder_t *d, uint8_t byte, bk_frame_t *out);

/* Push bytes until one frame ends (valid or dropped) or all n are used.  Returns the
 * number of bytes consumed; *verdict is the verdict of the frame that ended, or
 * BK_RX_NONE.  Call again with the rest. */
size_t bk_decoder_feed(bk_decoder_t *d, const uint8_t *data, size_t n, bk_frame_t *out,
                       bk_rx_t *verdict);

/* Encode one frame into out (COBS + 0x00).  Returns the wire length, or 0 if the type
 * is unknown, the body length is not allowed for it, or cap is too small.
 * cap >= BK_PROTO_MAX_WIRE always suffices. */
size_t bk_frame_encode(uint8_t type, uint8_t flags, uint16_t seq, const uint8_t *body,
                       size_t body_len, uint8_t *out, size_t cap);

/* Catalogue lookup: 1 and the allowed body length range if `type` is known, else 0. */
int bk_msg_lengths(uint8_t type, size_t *min_len, size_t *max_len);

/* NAK reason for a body: BK_NAK_NONE if acceptable, else UNKNOWN_TYPE, BAD_LENGTH or
 * OUT_OF_RANGE (a field outside its range, an enum value not listed, a reserved field
 * not zero).  *field_offset (may be NULL) gets the offending field's byte offset. */
uint8_t bk_msg_validate(uint8_t type, const uint8_t *body, size_t len, uint32_t *field_offset);

/* Words for codes (never NULL; "unknown" for values outside the enumerations). */
const char *bk_rx_text(bk_rx_t verdict);
const char *bk_nak_text(uint8_t reason);
const char *bk_fault_text(uint8_t code);

/* Whole-stream decode for tests and tools: a fresh decoder over stream[0..n); each
 * verdict (one per ended frame) goes to verdicts[] (up to max_verdicts), each valid
 * frame to frames[] as type, flags, seq(le16), body_len(le16), body (up to frames_cap
 * bytes; *frames_len gets the bytes used); counters[0] = frames, counters[1..6] = the
 * drops in bk_rx_t order.  Returns the number of verdicts (may exceed max_verdicts). */
size_t bk_proto_decode_all(const uint8_t *stream, size_t n, uint8_t *verdicts, size_t max_verdicts,
                           uint8_t *frames, size_t frames_cap, size_t *frames_len,
                           uint32_t counters[1 + BK_RX_DROP_COUNT]);

/* Flat int64 views of bodies via the generated structs (fw/include/beearm/gen/protocol_values.c):
 * returns the number of values / the body length, or -1. */
int bk_msg_values_unpack(uint8_t type, const uint8_t *body, size_t len, int64_t *vals, size_t cap);
int bk_msg_values_pack(uint8_t type, const int64_t *vals, size_t nvals, uint8_t *body, size_t cap);

#endif
