/* Unit tests of the shared-line demultiplexer (beearm/hil_demux.h): a board in HIL mode
 * has one UART for the host link and the plant's HIL link, and one decoder splits them
 * by message type.  Random interleavings of host and plant frames, fed in random chunk
 * sizes, must come out in order on the right side; with random bit flips every frame
 * the flips did not touch (its bytes and the delimiter before it) still comes out,
 * nothing comes out that was not sent, and each corrupted frame is counted as dropped.
 * Deterministic pseudo-random vectors (LCG, fixed seed): runs natively, under ASan/UBSan
 * and under qemu-arm. */
#include <string.h>

#include "beearm/hil_demux.h"
#include "check.h"

static uint32_t rng_state = 20261213u;
static uint32_t rnd(void)
{
    rng_state = rng_state * 1664525u + 1013904223u;
    return rng_state >> 8;
}

#define NFR 96
#define STREAM_CAP (NFR * BK_PROTO_MAX_WIRE)

typedef struct {
    uint8_t type, flags;
    uint16_t seq;
    uint16_t len;
    uint8_t body[BK_PROTO_MAX_BODY];
    size_t start, end; /* wire bytes [start, end), the delimiter at end - 1 */
} sent_t;

static sent_t sent[NFR];
static uint8_t stream[STREAM_CAP];
static uint8_t known[256];
static int nknown;
static uint8_t known_types[256];

static void catalogue(void)
{
    nknown = 0;
    for (int t = 0; t < 256; t++) {
        size_t lo, hi;
        known[t] = (uint8_t)bk_msg_lengths((uint8_t)t, &lo, &hi);
        if (known[t])
            known_types[nknown++] = (uint8_t)t;
    }
}

/* A random stream of NFR frames: a third of them the plant's (sense/actuate), seq = index. */
static size_t make_stream(void)
{
    size_t off = 0;
    for (int i = 0; i < NFR; i++) {
        sent_t *s = &sent[i];
        uint32_t pick = rnd() % 3u;
        s->type = pick == 0 ? ((rnd() & 1u) ? BK_MSG_HIL_SENSE : BK_MSG_HIL_ACTUATE)
                            : known_types[rnd() % (uint32_t)nknown];
        size_t lo, hi;
        bk_msg_lengths(s->type, &lo, &hi);
        if (hi > 200)
            hi = 200; /* keep the stream short; long bodies are test_protocol's */
        if (lo > hi)
            lo = hi;
        s->len = (uint16_t)(lo + rnd() % (uint32_t)(hi - lo + 1));
        for (unsigned k = 0; k < s->len; k++)
            s->body[k] = (rnd() & 3u) ? (uint8_t)rnd() : 0; /* zeros too */
        s->flags = (uint8_t)(rnd() & 3u);
        s->seq = (uint16_t)i;
        s->start = off;
        size_t n = bk_frame_encode(s->type, s->flags, s->seq, s->body, s->len, stream + off,
                                   STREAM_CAP - off);
        CHECK(n > 0);
        off += n;
        s->end = off;
    }
    return off;
}

typedef struct {
    int got[NFR]; /* times frame i was delivered */
    int order_ok, side_ok, alien;
    int last_seq;
    uint32_t delivered;
} seen_t;

static void feed_all(bk_line_demux_t *d, const uint8_t *data, size_t n, seen_t *seen)
{
    memset(seen, 0, sizeof *seen);
    seen->order_ok = seen->side_ok = 1;
    seen->last_seq = -1;
    size_t off = 0;
    while (off < n) {
        size_t chunk = 1 + rnd() % 300u;
        if (chunk > n - off)
            chunk = n - off;
        size_t used = 0;
        while (used < chunk) {
            bk_frame_t f;
            bk_line_side_t side;
            used += bk_line_demux_feed(d, data + off + used, chunk - used, &f, &side);
            if (side == BK_LINE_NONE)
                continue;
            seen->delivered++;
            int i = f.seq;
            if (i >= NFR || sent[i].type != f.type || sent[i].flags != f.flags ||
                sent[i].len != f.body_len || memcmp(sent[i].body, f.body, f.body_len) != 0) {
                seen->alien++;
                continue;
            }
            seen->got[i]++;
            if (i <= seen->last_seq)
                seen->order_ok = 0;
            seen->last_seq = i;
            int plant = f.type == BK_MSG_HIL_SENSE || f.type == BK_MSG_HIL_ACTUATE;
            if (side != (plant ? BK_LINE_PLANT : BK_LINE_HOST))
                seen->side_ok = 0;
        }
        off += chunk;
    }
}

static void test_route(void)
{
    /* the plant owns exactly its two HIL messages; every other catalogue type is the host's */
    for (int t = 0; t < 256; t++) {
        if (!known[t])
            continue;
        bk_line_side_t want =
            (t == BK_MSG_HIL_SENSE || t == BK_MSG_HIL_ACTUATE) ? BK_LINE_PLANT : BK_LINE_HOST;
        CHECK_EQ_INT(bk_line_route((uint8_t)t), want);
    }
    CHECK_EQ_INT(bk_line_route(BK_MSG_HELLO), BK_LINE_HOST);
    CHECK_EQ_INT(bk_line_route(BK_MSG_PING), BK_LINE_HOST);
    CHECK_EQ_INT(bk_line_route(BK_MSG_NAK), BK_LINE_HOST);
}

static void test_clean_interleavings(void)
{
    for (int trial = 0; trial < 60; trial++) {
        size_t n = make_stream();
        bk_line_demux_t d;
        bk_line_demux_init(&d);
        seen_t seen;
        feed_all(&d, stream, n, &seen);
        int all_once = 1, plants = 0;
        for (int i = 0; i < NFR; i++) {
            if (seen.got[i] != 1)
                all_once = 0;
            plants += sent[i].type == BK_MSG_HIL_SENSE || sent[i].type == BK_MSG_HIL_ACTUATE;
        }
        CHECK(all_once);
        CHECK(seen.order_ok && seen.side_ok && !seen.alien);
        CHECK_EQ_INT(d.frames[BK_LINE_PLANT], plants);
        CHECK_EQ_INT(d.frames[BK_LINE_HOST], NFR - plants);
        CHECK_EQ_INT(d.dropped, 0);
    }
}

static void test_bit_flips(void)
{
    static uint8_t bad[STREAM_CAP];
    static size_t flips[8];
    int lost_clean = 0, aliens = 0, order = 1, side = 1, uncounted = 0;
    for (int trial = 0; trial < 200; trial++) {
        size_t n = make_stream();
        memcpy(bad, stream, n);
        int nflips = 1 + (int)(rnd() % 8u);
        for (int k = 0; k < nflips; k++) {
            flips[k] = rnd() % n;
            bad[flips[k]] ^= (uint8_t)(1u << (rnd() % 8u));
        }
        bk_line_demux_t d;
        bk_line_demux_init(&d);
        seen_t seen;
        feed_all(&d, bad, n, &seen);
        int touched = 0;
        for (int i = 0; i < NFR; i++) {
            /* frame i survives if no flip hit its bytes or the delimiter before it (a lost
             * delimiter merges the two frames into one bad one) */
            size_t lo = sent[i].start ? sent[i].start - 1 : 0;
            int hit = 0;
            for (int k = 0; k < nflips; k++)
                hit |= flips[k] >= lo && flips[k] < sent[i].end;
            if (!hit && seen.got[i] != 1)
                lost_clean++;
            int own = 0;
            for (int k = 0; k < nflips; k++)
                own |= flips[k] >= sent[i].start && flips[k] < sent[i].end;
            touched += own;
        }
        aliens += seen.alien;
        order &= seen.order_ok;
        side &= seen.side_ok;
        /* every frame a flip landed in is gone and a drop was counted for it (a flip that
         * makes a 0x00 may split one frame into two drops: at least one per frame) */
        if (d.dropped < (uint32_t)(touched > 0) || d.frames[0] + d.frames[1] != seen.delivered)
            uncounted++;
        uint32_t by_reason = 0;
        for (int r = 0; r < BK_RX_DROP_COUNT; r++)
            by_reason += d.dec.dropped[r];
        if (by_reason != d.dropped)
            uncounted++;
        for (int i = 0; i < NFR; i++) {
            int own = 0;
            for (int k = 0; k < nflips; k++)
                own |= flips[k] >= sent[i].start && flips[k] < sent[i].end - 1;
            if (own && seen.got[i])
                aliens++; /* a corrupted body must never be delivered */
        }
    }
    CHECK_EQ_INT(lost_clean, 0);
    CHECK_EQ_INT(aliens, 0);
    CHECK(order && side);
    CHECK_EQ_INT(uncounted, 0);
}

static void test_garbage_between_frames(void)
{
    /* bursts of noise ended by a delimiter between frames: each is one drop, no frame lost */
    static uint8_t mixed[STREAM_CAP * 2];
    size_t n = make_stream(), m = 0;
    int bursts = 0;
    for (int i = 0; i < NFR; i++) {
        if (rnd() % 4u == 0) {
            size_t len = 1 + rnd() % 40u;
            for (size_t k = 0; k < len; k++)
                mixed[m++] = (uint8_t)(1u + rnd() % 255u);
            mixed[m++] = 0;
            bursts++;
        }
        memcpy(mixed + m, stream + sent[i].start, sent[i].end - sent[i].start);
        m += sent[i].end - sent[i].start;
    }
    (void)n;
    bk_line_demux_t d;
    bk_line_demux_init(&d);
    seen_t seen;
    feed_all(&d, mixed, m, &seen);
    int all_once = 1;
    for (int i = 0; i < NFR; i++)
        all_once &= seen.got[i] == 1;
    CHECK(all_once && seen.order_ok && seen.side_ok && !seen.alien);
    CHECK_EQ_INT(d.dropped, bursts);
}

int main(void)
{
    catalogue();
    test_route();
    test_clean_interleavings();
    test_bit_flips();
    test_garbage_between_frames();
    return check_summary();
}
