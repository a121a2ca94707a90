/* libFuzzer driver for the wire protocol's parsers (fw/src/protocol.c, cobs.c).
 *
 * On arbitrary input it checks memory safety (ASan/UBSan) and these invariants, any
 * violation of which aborts and is reported as a crash:
 *   1. the stream decoder, fed in data-chosen chunk sizes, ends exactly one verdict per
 *      counted frame (frames + drops == verdicts) and never reports a body longer than
 *      BK_PROTO_MAX_BODY or outside its buffer;
 *   2. every delivered frame re-encodes (bk_frame_encode) and decodes back to itself,
 *      and its body survives the generated struct unpack → pack unchanged;
 *   3. the body validator and the generated struct unpackers accept any (type, length)
 *      and read only inside the body they are given (the input is copied to an exactly
 *      sized heap buffer so ASan sees any over-read);
 *   4. one-shot COBS decode/encode round-trips whatever decodes.
 * Run: make -C fw fuzz && build/fw/fuzz/fuzz_protocol [corpus...]  (tests/fw/test_fuzz.py). */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "beearm/cobs.h"
#include "beearm/protocol.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void check_frame(const bk_frame_t *f, const bk_decoder_t *d)
{
    if (f->body_len > BK_PROTO_MAX_BODY)
        abort();
    if (f->body < d->buf + BK_PROTO_HEADER_SIZE ||
        f->body + f->body_len > d->buf + BK_PROTO_MAX_RAW)
        abort();
    uint8_t wire[BK_PROTO_MAX_WIRE];
    size_t n = bk_frame_encode(f->type, f->flags, f->seq, f->body, f->body_len, wire, sizeof wire);
    if (n == 0) /* a delivered frame is one the encoder would send */
        abort();
    bk_decoder_t d2;
    bk_decoder_init(&d2);
    bk_frame_t g;
    bk_rx_t v = BK_RX_NONE;
    for (size_t i = 0; i < n; i++)
        v = bk_decoder_push(&d2, wire[i], &g);
    if (v != BK_RX_FRAME || g.type != f->type || g.flags != f->flags || g.seq != f->seq ||
        g.body_len != f->body_len || memcmp(g.body, f->body, f->body_len) != 0)
        abort();
    uint32_t off = 0;
    uint8_t reason = bk_msg_validate(f->type, f->body, f->body_len, &off);
    if (reason != BK_NAK_NONE && reason != BK_NAK_OUT_OF_RANGE)
        abort(); /* type and length were already checked by the decoder */
    if (reason == BK_NAK_OUT_OF_RANGE && off >= f->body_len)
        abort();
    /* The generated struct unpack/pack pair is lossless on every delivered body. */
    int64_t vals[BK_PROTO_MAX_BODY + 64];
    int nv =
        bk_msg_values_unpack(f->type, f->body, f->body_len, vals, sizeof vals / sizeof vals[0]);
    if (nv < 0)
        abort();
    uint8_t repacked[BK_PROTO_MAX_BODY];
    int rn = bk_msg_values_pack(f->type, vals, (size_t)nv, repacked, sizeof repacked);
    if (rn != (int)f->body_len || memcmp(repacked, f->body, f->body_len) != 0)
        abort();
    if (!bk_nak_text(reason) || !bk_rx_text(BK_RX_FRAME))
        abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    /* 1 + 2: stream decoding in chunks whose sizes come from the data itself. */
    bk_decoder_t d;
    bk_decoder_init(&d);
    size_t chunk = size ? (size_t)(data[0] % 17u) + 1u : 1u;
    uint32_t verdicts = 0;
    for (size_t i = 0; i < size;) {
        size_t len = size - i < chunk ? size - i : chunk;
        bk_frame_t f;
        bk_rx_t v;
        size_t used = bk_decoder_feed(&d, data + i, len, &f, &v);
        if (used == 0 || used > len)
            abort();
        i += used;
        if (v != BK_RX_NONE)
            verdicts++;
        if (v == BK_RX_FRAME)
            check_frame(&f, &d);
        if (d.len > BK_PROTO_MAX_RAW)
            abort();
    }
    uint32_t total = d.frames;
    for (unsigned r = 0; r < BK_RX_DROP_COUNT; r++)
        total += d.dropped[r];
    if (total != verdicts)
        abort();

    /* 3: validators and unpackers on (type = data[0], body = the rest), exact-size copy. */
    if (size >= 1) {
        size_t blen = size - 1;
        uint8_t *body = malloc(blen ? blen : 1);
        if (!body)
            return 0;
        memcpy(body, data + 1, blen);
        (void)bk_msg_validate(data[0], body, blen, NULL);
        int64_t vals[BK_PROTO_MAX_BODY + 64];
        (void)bk_msg_values_unpack(data[0], body, blen, vals, sizeof vals / sizeof vals[0]);
        free(body);
    }

    /* 4: one-shot COBS. */
    if (size <= 2048) {
        uint8_t dec[2048], enc[2048 + 16], back[2048];
        size_t dn = 0, bn = 0;
        if (bk_cobs_decode(data, size, dec, sizeof dec, &dn) == 0) {
            size_t en = bk_cobs_encode(dec, dn, enc, sizeof enc);
            if (en == 0 || memchr(enc, 0, en) != NULL)
                abort();
            if (bk_cobs_decode(enc, en, back, sizeof back, &bn) != 0 || bn != dn ||
                memcmp(back, dec, dn) != 0)
                abort();
        }
    }
    return 0;
}
