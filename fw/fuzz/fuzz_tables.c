/* libFuzzer driver for the controller table parser (fw/src/tables.c, fuzzy.c).
 *
 * Input byte 0 selects how the rest becomes an image (so the fuzzer gets past the CRC
 * into the payload checks, not only the framing):
 *   bit 0 = 0, bit 1 = 0  raw: data[1..] is the image, parsed as is;
 *   bit 0 = 1, bit 1 = 0  sealed: data[1..] with total_length and CRC-32 fixed up;
 *   bit 1 = 1             patched: the compiled-in default image of kind
 *                         1 + (byte0 >> 2) % 3, overwritten by (u16 offset, u8 value)
 *                         triples from data[1..], then sealed.
 * The image is copied to an exactly sized heap buffer so ASan sees any over-read.
 * Invariants (violations abort, reported as crashes):
 *   1. a rejection returns a known reason and leaves the staging table all zero;
 *   2. an accepted image encodes back to exactly the same bytes (so it parses again);
 *   3. every accepted fuzzy scheduler, driven with signals taken from the input, yields
 *      gains in [0, largest consequent] or exactly its fallback (UBSan watches the
 *      arithmetic).
 * Run: make -C fw fuzz && build/fw/fuzz/fuzz_tables [corpus...]  (tests/fw/test_fuzz.py;
 * >= 10^6 inputs: make bench BENCH=tables_fuzz). */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "beearm/crc.h"
#include "beearm/tables.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static bk_table_t table;
static uint8_t out[BK_TABLE_IMAGE_SIZE_MAX];

static void seal(uint8_t *img, size_t len)
{
    if (len < BK_TABLE_HEADER_SIZE + BK_TABLE_CRC_SIZE)
        return;
    uint32_t n = (uint32_t)len;
    img[BK_TABLE_H_TOTAL_LENGTH] = (uint8_t)n;
    img[BK_TABLE_H_TOTAL_LENGTH + 1] = (uint8_t)(n >> 8);
    img[BK_TABLE_H_TOTAL_LENGTH + 2] = (uint8_t)(n >> 16);
    img[BK_TABLE_H_TOTAL_LENGTH + 3] = (uint8_t)(n >> 24);
    uint32_t c = bk_crc32(0u, img, len - BK_TABLE_CRC_SIZE);
    for (int i = 0; i < 4; i++)
        img[len - 4 + (size_t)i] = (uint8_t)(c >> (8 * i));
}

static int all_zero(const void *p, size_t n)
{
    const uint8_t *b = p;
    for (size_t i = 0; i < n; i++)
        if (b[i])
            return 0;
    return 1;
}

static int32_t sig(const uint8_t *data, size_t size, size_t k)
{
    uint32_t u = 0;
    for (size_t i = 0; i < 4; i++)
        u = u << 8 | (size ? data[(k * 4 + i) % size] : 0u);
    return u <= (uint32_t)INT32_MAX ? (int32_t)u : -(int32_t)(~u) - 1;
}

static void check_schedulers(const uint8_t *data, size_t size)
{
    if (table.kind == BK_TABLE_KIND_PID)
        return;
    for (int j = 0; j < BK_TABLE_JOINTS; j++) {
        const bk_fuzzy_t *f = &table.fuzzy[j];
        int32_t kmax[3] = {0, 0, 0};
        for (int k = 0; k < BK_FUZZY_CELLS; k++)
            for (int g = 0; g < 3; g++)
                if (f->p.rule_k[k][g] > kmax[g])
                    kmax[g] = f->p.rule_k[k][g];
        for (size_t n = 0; n < 8; n++) {
            int32_t g3[3];
            int32_t e = sig(data, size, 2 * n), de = sig(data, size, 2 * n + 1);
            if (n & 1) { /* small signals reach the inner sets */
                e >>= 12;
                de >>= 10;
            }
            bk_fuzzy_schedule(f, e, de, g3);
            int fb = memcmp(g3, f->p.fallback, sizeof g3) == 0;
            for (int g = 0; g < 3; g++)
                if (!fb && (g3[g] < 0 || g3[g] > kmax[g]))
                    abort();
        }
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    uint8_t mode = data[0];
    const uint8_t *rest = data + 1;
    size_t n = size - 1, len;
    uint8_t *img;
    if (mode & 2) {
        const uint8_t *def = bk_table_default_image(1u + (uint32_t)(mode >> 2) % 3u, &len);
        img = malloc(len);
        if (!img)
            return 0;
        memcpy(img, def, len);
        for (size_t i = 0; i + 3 <= n; i += 3) {
            size_t off = (size_t)(rest[i] | rest[i + 1] << 8) % len;
            img[off] = rest[i + 2];
        }
        seal(img, len);
    } else {
        len = n;
        img = malloc(len ? len : 1);
        if (!img)
            return 0;
        memcpy(img, rest, len);
        if (mode & 1)
            seal(img, len);
    }
    int32_t bad = -2;
    bk_table_status_t st = bk_table_parse(img, len, &table, &bad);
    if (st != BK_TABLE_OK) {
        if ((int)st <= 0 || (int)st >= BK_TABLE_N_STATUS || bad < -1 || bad >= BK_TABLE_JOINTS ||
            !all_zero(&table, sizeof table))
            abort();
    } else {
        if (bad != -1)
            abort();
        size_t m = bk_table_encode(&table, out, sizeof out);
        if (m != len || memcmp(out, img, len) != 0) /* so it parses again, identically */
            abort();
        check_schedulers(data, size);
    }
    free(img);
    return 0;
}
