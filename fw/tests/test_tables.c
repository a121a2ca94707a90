/* Unit tests of the table parser (fw/src/tables.c) on the compiled-in default images:
 * each parses, reads back byte-identical, every single-bit flip and every truncation is
 * rejected (all of them for the PID image, every 13th bit for the larger ones to keep
 * the qemu run short — tests/test_tables.py sweeps all bits of all images via ctypes),
 * a rejected parse leaves the staging table zeroed, and header-level reasons (with a
 * valid CRC) are reported as such. */
#include <string.h>

#include "beearm/crc.h"
#include "beearm/tables.h"
#include "check.h"

static bk_table_t work, work2;
static uint8_t buf[BK_TABLE_IMAGE_SIZE_MAX], out[BK_TABLE_IMAGE_SIZE_MAX];

static int all_zero(const void *p, size_t n)
{
    const uint8_t *b = p;
    for (size_t i = 0; i < n; i++)
        if (b[i])
            return 0;
    return 1;
}

static void reseal(uint8_t *img, size_t len)
{
    uint32_t c = bk_crc32(0u, img, len - 4);
    img[len - 4] = (uint8_t)c;
    img[len - 3] = (uint8_t)(c >> 8);
    img[len - 2] = (uint8_t)(c >> 16);
    img[len - 1] = (uint8_t)(c >> 24);
}

static void test_kind(uint32_t kind, size_t stride)
{
    size_t len = 0;
    const uint8_t *img = bk_table_default_image(kind, &len);
    CHECK(img != NULL);
    CHECK_EQ_INT(len, bk_table_image_size(kind));
    int32_t bad = 99;
    CHECK_EQ_INT(bk_table_parse(img, len, &work, &bad), BK_TABLE_OK);
    CHECK_EQ_INT(bad, -1);
    CHECK_EQ_INT(work.kind, kind);
    CHECK_EQ_INT(work.ts_ns, 1000000);
    CHECK_EQ_INT(work.rate_hz, 1000); /* derived by the parser (bk_ctrl_step's ė scale) */
    CHECK_EQ_INT(bk_table_encode(&work, out, sizeof out), len);
    CHECK(memcmp(out, img, len) == 0);
    CHECK_EQ_INT(bk_table_encode(&work, out, len - 1), 0);

    memcpy(buf, img, len);
    size_t accepted = 0, not_zeroed = 0;
    for (size_t i = 0; i < 8 * len; i += stride) {
        buf[i / 8] ^= (uint8_t)(1u << (i % 8));
        if (bk_table_parse(buf, len, &work2, NULL) == BK_TABLE_OK)
            accepted++;
        else if (!all_zero(&work2, sizeof work2))
            not_zeroed++;
        buf[i / 8] ^= (uint8_t)(1u << (i % 8));
    }
    CHECK_EQ_INT(accepted, 0);
    CHECK_EQ_INT(not_zeroed, 0);
    accepted = 0;
    for (size_t n = 0; n < len; n++)
        if (bk_table_parse(img, n, &work2, NULL) == BK_TABLE_OK)
            accepted++;
    CHECK_EQ_INT(accepted, 0);
    CHECK_EQ_INT(bk_table_parse(NULL, 0, &work2, NULL), BK_TABLE_E_TOO_SHORT);

    /* header faults behind a valid CRC */
    memcpy(buf, img, len);
    buf[BK_TABLE_H_KIND] = 9;
    reseal(buf, len);
    CHECK_EQ_INT(bk_table_parse(buf, len, &work2, &bad), BK_TABLE_E_BAD_KIND);
    CHECK_EQ_INT(bad, -1);
    memcpy(buf, img, len);
    buf[BK_TABLE_H_JOINT_COUNT] = 5;
    reseal(buf, len);
    CHECK_EQ_INT(bk_table_parse(buf, len, &work2, NULL), BK_TABLE_E_BAD_JOINT_COUNT);
    memcpy(buf, img, len);
    buf[BK_TABLE_H_RESERVED + 3] = 1;
    reseal(buf, len);
    CHECK_EQ_INT(bk_table_parse(buf, len, &work2, NULL), BK_TABLE_E_RESERVED_NONZERO);
    memcpy(buf, img, len);
    memset(buf + BK_TABLE_H_TS_NS, 0, 4);
    reseal(buf, len);
    CHECK_EQ_INT(bk_table_parse(buf, len, &work2, NULL), BK_TABLE_E_BAD_TS);
    /* a joint-level fault names its joint: joint 4's u_max (last controller field) */
    memcpy(buf, img, len);
    const size_t js = (len - 36 - BK_TABLE_GRAVITY_SIZE) / BK_TABLE_JOINTS;
    size_t rec = BK_TABLE_HEADER_SIZE + 4 * js;
    memset(buf + rec + BK_TABLE_CONTROLLER_SIZE - 4, 0x80, 4);
    reseal(buf, len);
    CHECK_EQ_INT(bk_table_parse(buf, len, &work2, &bad), BK_TABLE_E_OUTPUT_LIMITS);
    CHECK_EQ_INT(bad, 4);
    CHECK(all_zero(&work2, sizeof work2));
    /* feedforward (version 2): joint 2's ff_c_vel 0 (must be > 0), then a gravity value
     * beyond ±100 (a table-level reason: no joint) */
    memcpy(buf, img, len);
    rec = BK_TABLE_HEADER_SIZE + 2 * js + BK_TABLE_CONTROLLER_SIZE + BK_TABLE_LIMITS_SIZE;
    memset(buf + rec + 12, 0, 4);
    reseal(buf, len);
    CHECK_EQ_INT(bk_table_parse(buf, len, &work2, &bad), BK_TABLE_E_FF_RANGE);
    CHECK_EQ_INT(bad, 2);
    memcpy(buf, img, len);
    const size_t grav = BK_TABLE_HEADER_SIZE + BK_TABLE_JOINTS * js;
    buf[grav + 4 * 7 + 3] = 0x7F; /* θ[7] = 0x7Fxxxxxx > 100·2^24 */
    reseal(buf, len);
    CHECK_EQ_INT(bk_table_parse(buf, len, &work2, &bad), BK_TABLE_E_GRAVITY_RANGE);
    CHECK_EQ_INT(bad, -1);
    CHECK(all_zero(&work2, sizeof work2));
    /* the default tables carry no feedforward */
    CHECK_EQ_INT(bk_table_parse(img, len, &work2, NULL), BK_TABLE_OK);
    CHECK_EQ_INT(work2.ff_on, 0);
}

/* The derived rate round(1e9 / ts_ns) over the valid range's edges and beyond it (the
 * uint32 sum 1e9 + ts_ns/2 cannot wrap); 0 for ts_ns 0 (a zeroed table). */
static void test_rate_hz(void)
{
    CHECK_EQ_INT(bk_table_rate_hz(0), 0);
    CHECK_EQ_INT(bk_table_rate_hz(BK_TABLE_TS_NS_MIN), 100000);
    CHECK_EQ_INT(bk_table_rate_hz(BK_TABLE_TS_NS_MAX), 100);
    CHECK_EQ_INT(bk_table_rate_hz(1000000), 1000);
    CHECK_EQ_INT(bk_table_rate_hz(3000000), 333); /* 333.33 rounds down */
    CHECK_EQ_INT(bk_table_rate_hz(400000), 2500);
    CHECK_EQ_INT(bk_table_rate_hz(666667), 1500); /* 1499.9993 rounds up */
    CHECK_EQ_INT(bk_table_rate_hz(1), 1000000000);
    CHECK_EQ_INT(bk_table_rate_hz(UINT32_MAX), 0); /* (1e9 + 2^31 - 1) / (2^32 - 1) */
    for (uint32_t ts = BK_TABLE_TS_NS_MIN; ts <= BK_TABLE_TS_NS_MAX; ts += 9973u) {
        const uint64_t r = bk_table_rate_hz(ts); /* round half up of 1e9 / ts */
        CHECK(2u * r * ts <= 2000000000u + ts && 2u * (r + 1u) * ts > 2000000000u + ts);
    }
}

int main(void)
{
    test_rate_hz();
    test_kind(BK_TABLE_KIND_PID, 1);
    test_kind(BK_TABLE_KIND_FUZZY_PID, 13);
    test_kind(BK_TABLE_KIND_FOPID, 13);
    size_t len = 1;
    CHECK(bk_table_default_image(0, &len) == NULL);
    CHECK_EQ_INT(len, 0);
    CHECK_EQ_INT(bk_table_image_size(4), 0);
    return check_summary();
}
