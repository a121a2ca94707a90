/* Wire-protocol framing, stream decoding and body validation (spec: docs/protocol.md,
 * API and verdict order: beearm/protocol.h).
 *
 * The decoder holds at most BK_PROTO_MAX_RAW decoded bytes; every write is bounded by
 * that check, every read of a frame is bounded by its decoded length, and body reads
 * in the validator are bounded by the generated per-type lengths, which the frame
 * decoder has already enforced — so no byte stream can make it touch memory outside
 * the decoder and the caller's buffers. */
#include "beearm/protocol.h"

#include "beearm/cobs.h"
#include "beearm/crc.h"

static void decoder_restart(bk_decoder_t *d)
{
    d->len = 0;
    d->remaining = 0;
    d->code = 0xFFu;
    d->started = 0;
    d->overflow = 0;
}

void bk_decoder_init(bk_decoder_t *d)
{
    memset(d, 0, sizeof *d);
    decoder_restart(d);
}

int bk_msg_lengths(uint8_t type, size_t *min_len, size_t *max_len)
{
    switch (type) {
#define BK_LEN_CASE(name, id, lo, hi) \
    case id:                          \
        *min_len = lo;                \
        *max_len = hi;                \
        return 1;
        BK_MSG_LIST(BK_LEN_CASE)
#undef BK_LEN_CASE
        default: return 0;
    }
}

static bk_rx_t frame_verdict(const bk_decoder_t *d, bk_frame_t *out)
{
    if (d->overflow)
        return BK_RX_OVERSIZE;
    if (d->remaining)
        return BK_RX_BAD_COBS;
    if (d->len < BK_PROTO_MIN_RAW)
        return BK_RX_RUNT;
    size_t n = d->len - BK_PROTO_CRC_SIZE;
    uint16_t want = (uint16_t)(d->buf[n] | (d->buf[n + 1] << 8));
    if (bk_crc16(BK_CRC16_INIT, d->buf, n) != want)
        return BK_RX_BAD_CRC;
    size_t lo, hi;
    if (!bk_msg_lengths(d->buf[0], &lo, &hi))
        return BK_RX_UNKNOWN_TYPE;
    size_t body_len = n - BK_PROTO_HEADER_SIZE;
    if (body_len < lo || body_len > hi)
        return BK_RX_BAD_LENGTH;
    out->type = d->buf[0];
    out->flags = d->buf[1];
    out->seq = (uint16_t)(d->buf[2] | (d->buf[3] << 8));
    out->body_len = (uint16_t)body_len;
    out->body = d->buf + BK_PROTO_HEADER_SIZE;
    return BK_RX_FRAME;
}

static void put_decoded(bk_decoder_t *d, uint8_t b)
{
    if (d->len >= BK_PROTO_MAX_RAW)
        d->overflow = 1;
    else
        d->buf[d->len++] = b;
}

bk_rx_t bk_decoder_push(bk_decoder_t *d, uint8_t byte, bk_frame_t *out)
{
    if (byte == 0) {
        if (!d->started)
            return BK_RX_NONE; /* idle fill between frames */
        bk_rx_t v = frame_verdict(d, out);
        if (v == BK_RX_FRAME)
            d->frames++;
        else
            d->dropped[v - BK_RX_DROP_FIRST]++;
        decoder_restart(d);
        return v;
    }
    d->started = 1;
    if (d->overflow)
        return BK_RX_NONE;
    if (d->remaining == 0) {
        if (d->code != 0xFFu)
            put_decoded(d, 0);
        d->code = byte;
        d->remaining = (uint8_t)(byte - 1u);
    } else {
        put_decoded(d, byte);
        d->remaining--;
    }
    return BK_RX_NONE;
}

size_t bk_decoder_feed(bk_decoder_t *d, const uint8_t *data, size_t n, bk_frame_t *out,
                       bk_rx_t *verdict)
{
    *verdict = BK_RX_NONE;
    for (size_t i = 0; i < n; i++) {
        bk_rx_t v = bk_decoder_push(d, data[i], out);
        if (v != BK_RX_NONE) {
            *verdict = v;
            return i + 1;
        }
    }
    return n;
}

size_t bk_frame_encode(uint8_t type, uint8_t flags, uint16_t seq, const uint8_t *body,
                       size_t body_len, uint8_t *out, size_t cap)
{
    size_t lo, hi;
    if (!bk_msg_lengths(type, &lo, &hi) || body_len < lo || body_len > hi)
        return 0;
    uint8_t raw[BK_PROTO_MAX_RAW];
    raw[0] = type;
    raw[1] = flags;
    raw[2] = (uint8_t)seq;
    raw[3] = (uint8_t)(seq >> 8);
    if (body_len)
        memcpy(raw + BK_PROTO_HEADER_SIZE, body, body_len);
    size_t n = BK_PROTO_HEADER_SIZE + body_len;
    uint16_t crc = bk_crc16(BK_CRC16_INIT, raw, n);
    raw[n++] = (uint8_t)crc;
    raw[n++] = (uint8_t)(crc >> 8);
    if (cap < 2)
        return 0;
    size_t enc = bk_cobs_encode(raw, n, out, cap - 1);
    if (enc == 0)
        return 0;
    out[enc] = 0;
    return enc + 1;
}

/* --------------------------------------------------------------------- validation */

static int64_t read_kind(const uint8_t *p, unsigned kind)
{
    switch (kind) {
        case BK_KIND_U8: return (int64_t)bk_get_le(p, 1);
        case BK_KIND_I8: return bk_get_sle(p, 1);
        case BK_KIND_U16: return (int64_t)bk_get_le(p, 2);
        case BK_KIND_I16: return bk_get_sle(p, 2);
        case BK_KIND_U32: return (int64_t)bk_get_le(p, 4);
        case BK_KIND_I32: return bk_get_sle(p, 4);
        default: return 0; /* 64-bit fields carry no ranges (generator skips them) */
    }
}

static unsigned kind_size(unsigned kind)
{
    switch (kind) {
        case BK_KIND_U8:
        case BK_KIND_I8: return 1;
        case BK_KIND_U16:
        case BK_KIND_I16: return 2;
        case BK_KIND_U32:
        case BK_KIND_I32: return 4;
        default: return 8;
    }
}

typedef struct {
    uint8_t type;
    uint16_t offset;
    uint8_t kind;
    uint8_t count;
    long long lo, hi;
} field_range_t;

static const field_range_t field_ranges[] = {
#define BK_RANGE_ROW(t, off, k, cnt, l, h) {t, off, k, cnt, l, h},
    BK_FIELD_RANGES(BK_RANGE_ROW)
#undef BK_RANGE_ROW
};

uint8_t bk_msg_validate(uint8_t type, const uint8_t *body, size_t len, uint32_t *field_offset)
{
    size_t lo, hi;
    if (!bk_msg_lengths(type, &lo, &hi))
        return BK_NAK_UNKNOWN_TYPE;
    if (len < lo || len > hi)
        return BK_NAK_BAD_LENGTH;
    for (size_t r = 0; r < sizeof field_ranges / sizeof field_ranges[0]; r++) {
        const field_range_t *f = &field_ranges[r];
        if (f->type != type)
            continue;
        unsigned sz = kind_size(f->kind);
        for (unsigned i = 0; i < f->count; i++) {
            size_t at = f->offset + (size_t)i * sz;
            if (at + sz > len) /* cannot happen for generated rows; keeps reads in bounds */
                return BK_NAK_BAD_LENGTH;
            int64_t v = read_kind(body + at, f->kind);
            if (v < f->lo || v > f->hi) {
                if (field_offset)
                    *field_offset = (uint32_t)at;
                return BK_NAK_OUT_OF_RANGE;
            }
        }
    }
    return BK_NAK_NONE;
}

/* --------------------------------------------------------------------- words */

const char *bk_rx_text(bk_rx_t verdict)
{
    switch (verdict) {
        case BK_RX_NONE: return "none";
        case BK_RX_FRAME: return "ok";
        case BK_RX_OVERSIZE: return "oversize";
        case BK_RX_BAD_COBS: return "bad_cobs";
        case BK_RX_RUNT: return "runt";
        case BK_RX_BAD_CRC: return "bad_crc";
        case BK_RX_UNKNOWN_TYPE: return "unknown_type";
        case BK_RX_BAD_LENGTH: return "bad_length";
    }
    return "unknown";
}

const char *bk_nak_text(uint8_t reason)
{
    switch (reason) {
#define BK_TEXT_CASE(name, v, words) \
    case v: return words;
        BK_NAK_LIST(BK_TEXT_CASE)
        default: return "unknown";
    }
}

const char *bk_fault_text(uint8_t code)
{
    switch (code) {
        BK_FAULT_LIST(BK_TEXT_CASE)
#undef BK_TEXT_CASE
        default: return "unknown";
    }
}

/* --------------------------------------------------------------------- batch */

size_t bk_proto_decode_all(const uint8_t *stream, size_t n, uint8_t *verdicts, size_t max_verdicts,
                           uint8_t *frames, size_t frames_cap, size_t *frames_len,
                           uint32_t counters[1 + BK_RX_DROP_COUNT])
{
    bk_decoder_t d;
    bk_decoder_init(&d);
    size_t nv = 0, used = 0;
    for (size_t i = 0; i < n; i++) {
        bk_frame_t f;
        bk_rx_t v = bk_decoder_push(&d, stream[i], &f);
        if (v == BK_RX_NONE)
            continue;
        if (nv < max_verdicts)
            verdicts[nv] = (uint8_t)v;
        nv++;
        if (v == BK_RX_FRAME && used + 6u + f.body_len <= frames_cap) {
            uint8_t *p = frames + used;
            p[0] = f.type;
            p[1] = f.flags;
            p[2] = (uint8_t)f.seq;
            p[3] = (uint8_t)(f.seq >> 8);
            p[4] = (uint8_t)f.body_len;
            p[5] = (uint8_t)(f.body_len >> 8);
            if (f.body_len)
                memcpy(p + 6, f.body, f.body_len);
            used += 6u + f.body_len;
        }
    }
    *frames_len = used;
    counters[0] = d.frames;
    for (unsigned r = 0; r < BK_RX_DROP_COUNT; r++)
        counters[1 + r] = d.dropped[r];
    return nv;
}
