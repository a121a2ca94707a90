/* Unit tests of the C wire protocol: CRC check values, COBS known answers (Cheshire &
 * Baker's examples), encoder refusals and buffer bounds (canaries), the stream decoder's
 * verdicts, counters and chunked feeding, and the generated pack/unpack.  The
 * cross-check against the committed vectors and the Python codec is in
 * tests/test_protocol_vectors.py (ctypes); this program runs natively, under
 * ASan/UBSan and under qemu-arm for the HPS. */
#include <string.h>

#include "beearm/cobs.h"
#include "beearm/crc.h"
#include "beearm/protocol.h"
#include "check.h"

static uint32_t rng_state = 12345u;
static uint8_t rnd8(void)
{
    rng_state = rng_state * 1664525u + 1013904223u;
    return (uint8_t)(rng_state >> 24);
}

static void test_crc(void)
{
    const uint8_t s[] = "123456789";
    CHECK_EQ_INT(bk_crc16(BK_CRC16_INIT, s, 9), BK_CRC16_CHECK);
    CHECK_EQ_INT(bk_crc32(0, s, 9), BK_CRC32_CHECK);
    CHECK_EQ_INT(bk_crc32(bk_crc32(0, s, 3), s + 3, 6), BK_CRC32_CHECK);
    CHECK_EQ_INT(bk_crc16(bk_crc16(BK_CRC16_INIT, s, 5), s + 5, 4), BK_CRC16_CHECK);
    CHECK_EQ_INT(bk_crc32(0, NULL, 0), 0);
    CHECK_EQ_INT(bk_crc16(BK_CRC16_INIT, NULL, 0), 0xFFFF);
}

static void test_cobs_examples(void)
{
    struct {
        uint8_t raw[8];
        size_t n;
        uint8_t enc[9];
        size_t m;
    } ex[] = {
        {{0x00}, 1, {0x01, 0x01}, 2},
        {{0x00, 0x00}, 2, {0x01, 0x01, 0x01}, 3},
        {{0x00, 0x11, 0x00}, 3, {0x01, 0x02, 0x11, 0x01}, 4},
        {{0x11, 0x22, 0x00, 0x33}, 4, {0x03, 0x11, 0x22, 0x02, 0x33}, 5},
        {{0x11, 0x22, 0x33, 0x44}, 4, {0x05, 0x11, 0x22, 0x33, 0x44}, 5},
        {{0x11, 0x00, 0x00, 0x00}, 4, {0x02, 0x11, 0x01, 0x01, 0x01}, 5},
    };
    for (size_t i = 0; i < sizeof ex / sizeof ex[0]; i++) {
        uint8_t out[16];
        size_t n = bk_cobs_encode(ex[i].raw, ex[i].n, out, sizeof out);
        CHECK_EQ_INT(n, ex[i].m);
        CHECK(memcmp(out, ex[i].enc, ex[i].m) == 0);
        uint8_t back[16];
        size_t bn = 0;
        CHECK_EQ_INT(bk_cobs_decode(ex[i].enc, ex[i].m, back, sizeof back, &bn), 0);
        CHECK_EQ_INT(bn, ex[i].n);
        CHECK(memcmp(back, ex[i].raw, ex[i].n) == 0);
    }
    /* 254 non-zero bytes: one full block, no trailing code byte. */
    uint8_t raw[255], enc[260], back[260];
    for (int i = 0; i < 255; i++)
        raw[i] = (uint8_t)(i + 1);
    CHECK_EQ_INT(bk_cobs_encode(raw, 254, enc, sizeof enc), 255);
    CHECK_EQ_INT(enc[0], 0xFF);
    CHECK_EQ_INT(bk_cobs_encode(raw, 255, enc, sizeof enc), 257);
    CHECK_EQ_INT(enc[255], 0x02);
    size_t bn = 0;
    CHECK_EQ_INT(bk_cobs_decode(enc, 257, back, sizeof back, &bn), 0);
    CHECK_EQ_INT(bn, 255);
    CHECK(memcmp(back, raw, 255) == 0);
    /* Malformed and too-small outputs. */
    const uint8_t bad1[] = {0x05, 0x11, 0x22}, bad2[] = {0x03, 0x11, 0x00};
    CHECK_EQ_INT(bk_cobs_decode(bad1, 3, back, sizeof back, &bn), -1);
    CHECK_EQ_INT(bk_cobs_decode(bad2, 3, back, sizeof back, &bn), -1);
    CHECK_EQ_INT(bk_cobs_decode(enc, 257, back, 100, &bn), -2);
    CHECK_EQ_INT(bk_cobs_encode(raw, 255, enc, 256), 0);
}

static void test_cobs_random_round_trip_with_canary(void)
{
    for (int iter = 0; iter < 2000; iter++) {
        uint8_t raw[600], enc[700], back[700];
        size_t n = (size_t)(rnd8() | (rnd8() & 1u) << 8);
        for (size_t i = 0; i < n; i++)
            raw[i] = (rnd8() & 3u) ? rnd8() : 0;
        size_t want = BK_COBS_MAX_ENCODED(n);
        memset(enc, 0xA5, sizeof enc);
        size_t m = bk_cobs_encode(raw, n, enc, want);
        CHECK(m >= 1 && m <= want);
        CHECK(memchr(enc, 0, m) == NULL);
        CHECK_EQ_INT(enc[want], 0xA5); /* nothing written past cap */
        size_t bn = 0;
        CHECK_EQ_INT(bk_cobs_decode(enc, m, back, sizeof back, &bn), 0);
        CHECK_EQ_INT(bn, n);
        CHECK(memcmp(back, raw, n) == 0);
    }
}

static void test_encoder(void)
{
    uint8_t body[BK_PROTO_MAX_BODY] = {0}, out[BK_PROTO_MAX_WIRE + 4];
    /* Unknown type, wrong length and too-small buffers are refused. */
    CHECK_EQ_INT(bk_frame_encode(0xEE, 0, 0, body, 0, out, sizeof out), 0);
    CHECK_EQ_INT(bk_frame_encode(BK_MSG_PING, 0, 0, body, 11, out, sizeof out), 0);
    CHECK_EQ_INT(bk_frame_encode(BK_MSG_TABLE_CHUNK, 0, 0, body, 4, out, sizeof out), 0);
    CHECK_EQ_INT(
        bk_frame_encode(BK_MSG_TABLE_CHUNK, 0, 0, body, BK_PROTO_MAX_BODY + 1, out, sizeof out), 0);
    /* The largest frame takes exactly BK_PROTO_MAX_WIRE bytes and fits that cap only. */
    for (size_t i = 0; i < BK_PROTO_MAX_BODY; i++)
        body[i] = (uint8_t)(i + 1);
    memset(out, 0xA5, sizeof out);
    size_t n = bk_frame_encode(BK_MSG_TABLE_CHUNK, 0xFF, 0xFFFF, body, BK_PROTO_MAX_BODY, out,
                               BK_PROTO_MAX_WIRE);
    CHECK_EQ_INT(n, BK_PROTO_MAX_WIRE);
    CHECK_EQ_INT(out[n - 1], 0);
    CHECK_EQ_INT(out[BK_PROTO_MAX_WIRE], 0xA5);
    memset(out, 0xA5, sizeof out);
    CHECK_EQ_INT(bk_frame_encode(BK_MSG_TABLE_CHUNK, 0, 0, body, BK_PROTO_MAX_BODY, out,
                                 BK_PROTO_MAX_WIRE - 1),
                 0);
    CHECK_EQ_INT(out[BK_PROTO_MAX_WIRE - 1], 0xA5);
    CHECK_EQ_INT(bk_frame_encode(BK_MSG_ARM, 0, 0, NULL, 0, out, 1), 0);
}

static size_t encode_ping(uint16_t seq, uint8_t *out)
{
    bk_msg_ping_t p = {.nonce = 0xDEADBEEFu, .t_send_ns = 0x0102030405060708ull};
    uint8_t body[BK_MSG_PING_MAX_LEN];
    size_t blen = bk_msg_ping_pack(&p, body);
    return bk_frame_encode(BK_MSG_PING, BK_FLAG_ACK_REQ, seq, body, blen, out, BK_PROTO_MAX_WIRE);
}

static void test_decoder_chunked(void)
{
    uint8_t stream[4 * BK_PROTO_MAX_WIRE + 64];
    size_t n = 0;
    stream[n++] = 0; /* idle */
    n += encode_ping(1, stream + n);
    for (int i = 0; i < 20; i++) /* garbage, then a delimiter */
        stream[n++] = (uint8_t)(0x10 + i);
    stream[n++] = 0;
    n += encode_ping(2, stream + n);
    size_t cut = n;
    n += encode_ping(3, stream + n);
    stream[cut + 5] ^= 0x01; /* corrupt frame 3's payload: bad CRC */
    n += encode_ping(4, stream + n);

    for (size_t chunk = 1; chunk <= 64; chunk *= 2) {
        bk_decoder_t d;
        bk_decoder_init(&d);
        uint16_t seqs[8];
        int nseq = 0, drops = 0;
        size_t i = 0;
        while (i < n) {
            size_t len = n - i < chunk ? n - i : chunk;
            while (len) {
                bk_frame_t f;
                bk_rx_t v;
                size_t used = bk_decoder_feed(&d, stream + i, len, &f, &v);
                CHECK(used >= 1 && used <= len);
                i += used;
                len -= used;
                if (v == BK_RX_FRAME) {
                    CHECK_EQ_INT(f.type, BK_MSG_PING);
                    CHECK_EQ_INT(f.flags, BK_FLAG_ACK_REQ);
                    bk_msg_ping_t p;
                    bk_msg_ping_unpack(&p, f.body, f.body_len);
                    CHECK_EQ_INT(p.nonce, 0xDEADBEEFu);
                    CHECK(p.t_send_ns == 0x0102030405060708ull);
                    if (nseq < 8)
                        seqs[nseq++] = f.seq;
                } else if (v != BK_RX_NONE) {
                    drops++;
                }
            }
        }
        CHECK_EQ_INT(nseq, 3);
        CHECK_EQ_INT(seqs[0], 1);
        CHECK_EQ_INT(seqs[1], 2);
        CHECK_EQ_INT(seqs[2], 4);
        CHECK_EQ_INT(drops, 2);
        CHECK_EQ_INT(d.frames, 3);
        CHECK_EQ_INT(d.dropped[BK_RX_BAD_CRC - BK_RX_DROP_FIRST], 1);
        CHECK_EQ_INT(d.dropped[BK_RX_BAD_COBS - BK_RX_DROP_FIRST] +
                         d.dropped[BK_RX_OVERSIZE - BK_RX_DROP_FIRST] +
                         d.dropped[BK_RX_RUNT - BK_RX_DROP_FIRST],
                     1);
    }
}

static void test_decoder_oversize_and_random(void)
{
    bk_decoder_t d;
    bk_decoder_init(&d);
    bk_frame_t f;
    int any = 0;
    for (int i = 0; i < 100000; i++)
        any |= bk_decoder_push(&d, 0x01, &f) != BK_RX_NONE;
    CHECK(!any);
    CHECK(d.len <= BK_PROTO_MAX_RAW);
    CHECK_EQ_INT(bk_decoder_push(&d, 0x00, &f), BK_RX_OVERSIZE);
    uint8_t w[BK_PROTO_MAX_WIRE];
    size_t n = encode_ping(9, w);
    bk_rx_t last = BK_RX_NONE;
    for (size_t i = 0; i < n; i++)
        last = bk_decoder_push(&d, w[i], &f);
    CHECK_EQ_INT(last, BK_RX_FRAME);
    CHECK_EQ_INT(f.seq, 9);
    /* Random bytes: every ended frame is counted exactly once, never more. */
    bk_decoder_init(&d);
    uint32_t ended = 0;
    for (int i = 0; i < 200000; i++) {
        uint8_t b = (rnd8() & 15u) ? rnd8() : 0;
        if (bk_decoder_push(&d, b, &f) != BK_RX_NONE)
            ended++;
    }
    uint32_t total = d.frames;
    for (int r = 0; r < BK_RX_DROP_COUNT; r++)
        total += d.dropped[r];
    CHECK_EQ_INT(total, ended);
    CHECK(ended > 1000);
}

static void test_pack_validate(void)
{
    bk_msg_hil_actuate_t a = {.tick = 77, .duty = {32767, -32767, 0, 1, -1, 500}, .enable = 0x3F};
    uint8_t body[BK_PROTO_MAX_BODY];
    size_t n = bk_msg_hil_actuate_pack(&a, body);
    CHECK_EQ_INT(n, BK_MSG_HIL_ACTUATE_MAX_LEN);
    CHECK_EQ_INT(bk_msg_validate(BK_MSG_HIL_ACTUATE, body, n, NULL), BK_NAK_NONE);
    bk_msg_hil_actuate_t b;
    bk_msg_hil_actuate_unpack(&b, body, n);
    CHECK(memcmp(a.duty, b.duty, sizeof a.duty) == 0);
    CHECK_EQ_INT(b.tick, 77);
    CHECK_EQ_INT(b.enable, 0x3F);
    uint32_t off = 0;
    body[BK_MSG_HIL_ACTUATE_OFF_DUTY + 2] = 0x00;
    body[BK_MSG_HIL_ACTUATE_OFF_DUTY + 3] = 0x80; /* duty[1] = -32768 */
    CHECK_EQ_INT(bk_msg_validate(BK_MSG_HIL_ACTUATE, body, n, &off), BK_NAK_OUT_OF_RANGE);
    CHECK_EQ_INT(off, BK_MSG_HIL_ACTUATE_OFF_DUTY + 2);
    CHECK_EQ_INT(bk_msg_validate(BK_MSG_HIL_ACTUATE, body, n - 1, NULL), BK_NAK_BAD_LENGTH);
    CHECK_EQ_INT(bk_msg_validate(0xEE, body, 0, NULL), BK_NAK_UNKNOWN_TYPE);

    bk_msg_table_chunk_t c = {.offset = 1024, .data_len = 3, .data = {1, 2, 3}};
    n = bk_msg_table_chunk_pack(&c, body);
    CHECK_EQ_INT(n, 7);
    bk_msg_table_chunk_t c2;
    bk_msg_table_chunk_unpack(&c2, body, n);
    CHECK_EQ_INT(c2.offset, 1024);
    CHECK_EQ_INT(c2.data_len, 3);
    CHECK_EQ_INT(c2.data[2], 3);

    bk_msg_hil_sense_t s = {
        .tick = 5, .sim_time_ns = 1, .counts = {-1, INT32_MIN, INT32_MAX, 0, 2, 3}};
    n = bk_msg_hil_sense_pack(&s, body);
    bk_msg_hil_sense_t s2;
    bk_msg_hil_sense_unpack(&s2, body, n);
    CHECK(memcmp(s.counts, s2.counts, sizeof s.counts) == 0);
    CHECK_EQ_INT(bk_msg_validate(BK_MSG_HIL_SENSE, body, n, NULL), BK_NAK_NONE);
    CHECK(strcmp(bk_nak_text(BK_NAK_TABLE_CRC), "image CRC-32 does not match") == 0);
    CHECK(strcmp(bk_rx_text(BK_RX_BAD_CRC), "bad_crc") == 0);
}

int main(void)
{
    test_crc();
    test_cobs_examples();
    test_cobs_random_round_trip_with_canary();
    test_encoder();
    test_decoder_chunked();
    test_decoder_oversize_and_random();
    test_pack_validate();
    return check_summary();
}
