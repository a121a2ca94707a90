/* Controller table image: bounds-checked parser, validator and encoder.
 *
 * Layout (generated from host/beearm/tables.py into beearm/gen/table_layout.h):
 *   header 32 B | joint_count × record(kind) | gravity 96 B | CRC-32
 *   record = controller block (bk_fopid_params_t) + limits block (bk_joint_limits_t)
 *            + feedforward block (bk_ff_joint_t)
 *            [+ fuzzy block (bk_fuzzy_params_t) for FUZZY_PID and FOPID]
 * Fields are little-endian and read byte-wise (no alignment or endianness assumption,
 * no type punning).  The X-macros map every schema field to its struct member, so the
 * parser, the encoder and the Python schema share one definition.
 *
 * Check order (identical in host/beearm/tables.py:parse, which the tests hold it to):
 *   len ≥ 36 · magic · version · header_size · total_length == len · CRC · kind ·
 *   joint_count · joint_size · len == size(kind) · flags/reserved · ts_ns · per joint:
 *   bk_fopid_validate (mapped) · integer orders unless FOPID · limits · feedforward ranges ·
 *   bk_fuzzy_init; then the gravity block's ranges (joint index -1). 
 */
#include "beearm/tables.h"

#include <string.h>

#include "beearm/crc.h"
#include "beearm/gen/default_tables.h"

static uint32_t rd_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static uint16_t rd_u16(const uint8_t *p)
{
    return (uint16_t)(p[0] | p[1] << 8);
}

static uint64_t rd_u64(const uint8_t *p)
{
    return (uint64_t)rd_u32(p) | (uint64_t)rd_u32(p + 4) << 32;
}

static int32_t rd_i32(const uint8_t *p)
{
    uint32_t u = rd_u32(p);
    /* two's complement without the implementation-defined unsigned→signed conversion */
    return u <= (uint32_t)INT32_MAX ? (int32_t)u : -(int32_t)(~u) - 1;
}

static void wr_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static void wr_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static void wr_u64(uint8_t *p, uint64_t v)
{
    wr_u32(p, (uint32_t)v);
    wr_u32(p + 4, (uint32_t)(v >> 32));
}

static void wr_i32(uint8_t *p, int32_t v)
{
    wr_u32(p, (uint32_t)v); /* signed→unsigned conversion is defined (modulo 2^32) */
}

/* One reader/writer per schema type; count elements, contiguous in the struct. */
static void get_I32(const uint8_t *src, void *dst, size_t count)
{
    int32_t *d = dst;
    for (size_t i = 0; i < count; i++)
        d[i] = rd_i32(src + 4 * i);
}

static void get_U64(const uint8_t *src, void *dst, size_t count)
{
    uint64_t *d = dst;
    for (size_t i = 0; i < count; i++)
        d[i] = rd_u64(src + 8 * i);
}

static void put_I32(uint8_t *dst, const void *src, size_t count)
{
    const int32_t *s = src;
    for (size_t i = 0; i < count; i++)
        wr_i32(dst + 4 * i, s[i]);
}

static void put_U64(uint8_t *dst, const void *src, size_t count)
{
    const uint64_t *s = src;
    for (size_t i = 0; i < count; i++)
        wr_u64(dst + 8 * i, s[i]);
}

/* The struct members must have exactly the schema's sizes. */
#define SZ_I32 4
#define SZ_U64 8
#define ASSERT_FIELD(S, member, off, count, T) \
    _Static_assert(sizeof(((S *)0)->member) == (count)*SZ_##T, "schema/struct: " #member);
#define ASSERT_CTRL(m, o, c, T) ASSERT_FIELD(bk_fopid_params_t, m, o, c, T)
#define ASSERT_LIM(m, o, c, T) ASSERT_FIELD(bk_joint_limits_t, m, o, c, T)
#define ASSERT_FUZ(m, o, c, T) ASSERT_FIELD(bk_fuzzy_params_t, m, o, c, T)
#define ASSERT_FF(m, o, c, T) ASSERT_FIELD(bk_ff_joint_t, m, o, c, T)
BK_TABLE_CONTROLLER_FIELDS(ASSERT_CTRL)
BK_TABLE_LIMITS_FIELDS(ASSERT_LIM)
BK_TABLE_FEEDFORWARD_FIELDS(ASSERT_FF)
_Static_assert(sizeof(bk_ff_joint_t) == BK_TABLE_FEEDFORWARD_SIZE, "schema/struct: feedforward");
_Static_assert(BK_TABLE_GRAVITY_SIZE == 4 * BK_TABLE_GRAVITY_COUNT, "schema: gravity");
BK_TABLE_FUZZY_FIELDS(ASSERT_FUZ)
_Static_assert(BK_I_BAND_MAX == BK_TABLE_I_BAND_MAX, "schema/fopid.h: i_band range");

#define GET(m, o, c, T) get_##T(rec + (o), &dst->m, (c));
#define PUT(m, o, c, T) put_##T(rec + (o), &src->m, (c));

static void get_ctrl(const uint8_t *rec, bk_fopid_params_t *dst)
{
    BK_TABLE_CONTROLLER_FIELDS(GET)
}
static void get_lim(const uint8_t *rec, bk_joint_limits_t *dst)
{
    BK_TABLE_LIMITS_FIELDS(GET)
}
static void get_fuz(const uint8_t *rec, bk_fuzzy_params_t *dst)
{
    BK_TABLE_FUZZY_FIELDS(GET)
}
static void get_ff(const uint8_t *rec, bk_ff_joint_t *dst)
{
    BK_TABLE_FEEDFORWARD_FIELDS(GET)
}
static void put_ff(uint8_t *rec, const bk_ff_joint_t *src)
{
    BK_TABLE_FEEDFORWARD_FIELDS(PUT)
}
static void put_ctrl(uint8_t *rec, const bk_fopid_params_t *src)
{
    BK_TABLE_CONTROLLER_FIELDS(PUT)
}
static void put_lim(uint8_t *rec, const bk_joint_limits_t *src)
{
    BK_TABLE_LIMITS_FIELDS(PUT)
}
static void put_fuz(uint8_t *rec, const bk_fuzzy_params_t *src)
{
    BK_TABLE_FUZZY_FIELDS(PUT)
}

static int is_fuzzy_kind(uint32_t kind)
{
    return kind == BK_TABLE_KIND_FUZZY_PID || kind == BK_TABLE_KIND_FOPID;
}

static size_t joint_size(uint32_t kind)
{
    switch (kind) {
        case BK_TABLE_KIND_PID: return BK_TABLE_JOINT_SIZE_PID;
        case BK_TABLE_KIND_FUZZY_PID: return BK_TABLE_JOINT_SIZE_FUZZY_PID;
        case BK_TABLE_KIND_FOPID: return BK_TABLE_JOINT_SIZE_FOPID;
        default: return 0;
    }
}

size_t bk_table_image_size(uint32_t kind)
{
    size_t js = joint_size(kind);
    return js ? BK_TABLE_HEADER_SIZE + BK_TABLE_JOINTS * js + BK_TABLE_GRAVITY_SIZE +
                    BK_TABLE_CRC_SIZE
              : 0;
}

static bk_table_status_t map_fopid(bk_fopid_status_t st)
{
    switch (st) {
        case BK_FOPID_OK: return BK_TABLE_OK;
        case BK_FOPID_E_KIND: return BK_TABLE_E_FRAC_KIND;
        case BK_FOPID_E_ORDER: return BK_TABLE_E_FRAC_ORDER;
        case BK_FOPID_E_SECTIONS: return BK_TABLE_E_FRAC_SECTIONS;
        case BK_FOPID_E_COEF: return BK_TABLE_E_FRAC_COEF;
        case BK_FOPID_E_UNSTABLE: return BK_TABLE_E_FRAC_UNSTABLE;
        case BK_FOPID_E_GAIN: return BK_TABLE_E_FRAC_GAIN;
        case BK_FOPID_E_ALPHA: return BK_TABLE_E_D_ALPHA;
        case BK_FOPID_E_FLAG: return BK_TABLE_E_D_SOURCE;
        case BK_FOPID_E_LIMITS: return BK_TABLE_E_OUTPUT_LIMITS;
        case BK_FOPID_E_FIXED_GAIN: return BK_TABLE_E_GAIN_RANGE;
        case BK_FOPID_E_I_BAND: return BK_TABLE_E_I_BAND;
    }
    return BK_TABLE_E_FRAC_KIND; /* unreachable for a valid enum value */
}

/* The feedforward block's fields in schema order (host/beearm/tables.py _check_ff). */
static bk_table_status_t check_ff(const bk_ff_joint_t *f)
{
#define IN(v, name) ((v) >= BK_TABLE_##name##_MIN && (v) <= BK_TABLE_##name##_MAX)
    if (!IN(f->ff_tau, FF_TAU) || !IN(f->ff_v, FF_V) || !IN(f->ff_c, FF_C) ||
        !IN(f->ff_c_vel, FF_C_VEL) || !IN(f->ff_a, FF_A))
        return BK_TABLE_E_FF_RANGE;
#undef IN
    return BK_TABLE_OK;
}

static bk_table_status_t parse_joint(const uint8_t *rec, uint32_t kind, bk_table_t *t, int j)
{
    bk_fopid_params_t *c = &t->ctrl[j];
    bk_joint_limits_t *l = &t->limits[j];
    get_ctrl(rec, c);
    bk_table_status_t st = map_fopid(bk_fopid_validate(c));
    if (st != BK_TABLE_OK)
        return st;
    if (kind != BK_TABLE_KIND_FOPID &&
        (c->integral.order != BK_ONE_SIG || c->derivative.order != BK_ONE_SIG))
        return BK_TABLE_E_KIND_ORDER;
    get_lim(rec + BK_TABLE_CONTROLLER_SIZE, l);
    if (!(l->pos_min < l->pos_max && l->vel_max > 0 && l->err_max > 0))
        return BK_TABLE_E_JOINT_LIMITS;
    bk_ff_joint_t *ff = &t->ff[j];
    get_ff(rec + BK_TABLE_CONTROLLER_SIZE + BK_TABLE_LIMITS_SIZE, ff);
    if (check_ff(ff) != BK_TABLE_OK)
        return BK_TABLE_E_FF_RANGE;
    if (ff->ff_tau || ff->ff_v || ff->ff_c || ff->ff_a)
        t->ff_on = 1;
    if (is_fuzzy_kind(kind)) {
        bk_fuzzy_params_t fp;
        memset(&fp, 0, sizeof fp);
        get_fuz(rec + BK_TABLE_CONTROLLER_SIZE + BK_TABLE_LIMITS_SIZE + BK_TABLE_FEEDFORWARD_SIZE,
                &fp);
        fp.fallback[BK_GAIN_KP] = c->kp;
        fp.fallback[BK_GAIN_KI] = c->ki;
        fp.fallback[BK_GAIN_KD] = c->kd;
        st = bk_fuzzy_init(&t->fuzzy[j], &fp);
        if (st != BK_TABLE_OK)
            return st;
    }
    return BK_TABLE_OK;
}

static bk_table_status_t parse(const uint8_t *buf, size_t len, bk_table_t *out, int32_t *bad)
{
    *bad = -1;
    if (buf == NULL || len < BK_TABLE_HEADER_SIZE + BK_TABLE_CRC_SIZE)
        return BK_TABLE_E_TOO_SHORT;
    if (rd_u32(buf + BK_TABLE_H_MAGIC) != BK_TABLE_MAGIC)
        return BK_TABLE_E_BAD_MAGIC;
    if (rd_u16(buf + BK_TABLE_H_VERSION) != BK_TABLE_VERSION)
        return BK_TABLE_E_BAD_VERSION;
    if (rd_u16(buf + BK_TABLE_H_HEADER_SIZE) != BK_TABLE_HEADER_SIZE)
        return BK_TABLE_E_BAD_HEADER_SIZE;
    if (rd_u32(buf + BK_TABLE_H_TOTAL_LENGTH) != len)
        return BK_TABLE_E_BAD_LENGTH;
    if (bk_crc32(0u, buf, len - BK_TABLE_CRC_SIZE) != rd_u32(buf + len - BK_TABLE_CRC_SIZE))
        return BK_TABLE_E_BAD_CRC;
    uint32_t kind = rd_u16(buf + BK_TABLE_H_KIND);
    if (joint_size(kind) == 0)
        return BK_TABLE_E_BAD_KIND;
    if (rd_u16(buf + BK_TABLE_H_JOINT_COUNT) != BK_TABLE_JOINTS)
        return BK_TABLE_E_BAD_JOINT_COUNT;
    if (rd_u32(buf + BK_TABLE_H_JOINT_SIZE) != joint_size(kind))
        return BK_TABLE_E_BAD_JOINT_SIZE;
    if (len != bk_table_image_size(kind))
        return BK_TABLE_E_BAD_LENGTH;
    if (rd_u32(buf + BK_TABLE_H_FLAGS) != 0 || rd_u32(buf + BK_TABLE_H_RESERVED) != 0)
        return BK_TABLE_E_RESERVED_NONZERO;
    uint32_t ts = rd_u32(buf + BK_TABLE_H_TS_NS);
    if (ts < BK_TABLE_TS_NS_MIN || ts > BK_TABLE_TS_NS_MAX)
        return BK_TABLE_E_BAD_TS;
    out->kind = kind;
    out->ts_ns = ts;
    out->rate_hz = bk_table_rate_hz(ts); /* once per table, not per tick */
    /* len == 32 + 6·joint_size(kind) + 4 was proven above: every record is in bounds */
    for (int j = 0; j < BK_TABLE_JOINTS; j++) {
        const uint8_t *rec = buf + BK_TABLE_HEADER_SIZE + (size_t)j * joint_size(kind);
        bk_table_status_t st = parse_joint(rec, kind, out, j);
        if (st != BK_TABLE_OK) {
            *bad = j;
            return st;
        }
    }
    const uint8_t *grav = buf + BK_TABLE_HEADER_SIZE + (size_t)BK_TABLE_JOINTS * joint_size(kind);
    get_I32(grav, out->gravity, BK_TABLE_GRAVITY_COUNT);
    for (int k = 0; k < BK_TABLE_GRAVITY_COUNT; k++) {
        if (out->gravity[k] < -BK_TABLE_GRAVITY_MAX || out->gravity[k] > BK_TABLE_GRAVITY_MAX)
            return BK_TABLE_E_GRAVITY_RANGE;
        if (out->gravity[k])
            out->ff_on = 1;
    }
    return BK_TABLE_OK;
}

bk_table_status_t bk_table_parse(const uint8_t *buf, size_t len, bk_table_t *out,
                                 int32_t *bad_joint)
{
    int32_t bad;
    memset(out, 0, sizeof *out);
    bk_table_status_t st = parse(buf, len, out, &bad);
    if (st != BK_TABLE_OK)
        memset(out, 0, sizeof *out);
    if (bad_joint)
        *bad_joint = bad;
    return st;
}

size_t bk_table_encode(const bk_table_t *t, uint8_t *buf, size_t cap)
{
    size_t js = joint_size(t->kind), n = bk_table_image_size(t->kind);
    if (js == 0 || cap < n)
        return 0;
    memset(buf, 0, n);
    wr_u32(buf + BK_TABLE_H_MAGIC, BK_TABLE_MAGIC);
    wr_u16(buf + BK_TABLE_H_VERSION, BK_TABLE_VERSION);
    wr_u16(buf + BK_TABLE_H_HEADER_SIZE, BK_TABLE_HEADER_SIZE);
    wr_u32(buf + BK_TABLE_H_TOTAL_LENGTH, (uint32_t)n);
    wr_u16(buf + BK_TABLE_H_JOINT_COUNT, BK_TABLE_JOINTS);
    wr_u16(buf + BK_TABLE_H_KIND, (uint16_t)t->kind);
    wr_u32(buf + BK_TABLE_H_JOINT_SIZE, (uint32_t)js);
    wr_u32(buf + BK_TABLE_H_TS_NS, t->ts_ns);
    for (int j = 0; j < BK_TABLE_JOINTS; j++) {
        uint8_t *rec = buf + BK_TABLE_HEADER_SIZE + (size_t)j * js;
        put_ctrl(rec, &t->ctrl[j]);
        put_lim(rec + BK_TABLE_CONTROLLER_SIZE, &t->limits[j]);
        put_ff(rec + BK_TABLE_CONTROLLER_SIZE + BK_TABLE_LIMITS_SIZE, &t->ff[j]);
        if (is_fuzzy_kind(t->kind))
            put_fuz(rec + BK_TABLE_CONTROLLER_SIZE + BK_TABLE_LIMITS_SIZE +
                        BK_TABLE_FEEDFORWARD_SIZE,
                    &t->fuzzy[j].p);
    }
    put_I32(buf + BK_TABLE_HEADER_SIZE + (size_t)BK_TABLE_JOINTS * js, t->gravity,
            BK_TABLE_GRAVITY_COUNT);
    wr_u32(buf + n - BK_TABLE_CRC_SIZE, bk_crc32(0u, buf, n - BK_TABLE_CRC_SIZE));
    return n;
}

const uint8_t *bk_table_default_image(uint32_t kind, size_t *len)
{
    switch (kind) {
        case BK_TABLE_KIND_PID: *len = sizeof bk_default_table_pid; return bk_default_table_pid;
        case BK_TABLE_KIND_FUZZY_PID:
            *len = sizeof bk_default_table_fuzzy_pid;
            return bk_default_table_fuzzy_pid;
        case BK_TABLE_KIND_FOPID:
            *len = sizeof bk_default_table_fopid;
            return bk_default_table_fopid;
        default: *len = 0; return NULL;
    }
}

void bk_table_sweep_flips(const uint8_t *img, size_t len, uint8_t *scratch, bk_table_t *work,
                          uint8_t *status)
{
    memcpy(scratch, img, len);
    for (size_t i = 0; i < 8 * len; i++) {
        uint8_t bit = (uint8_t)(1u << (i % 8));
        scratch[i / 8] ^= bit;
        status[i] = (uint8_t)bk_table_parse(scratch, len, work, NULL);
        scratch[i / 8] ^= bit;
    }
}

void bk_table_sweep_truncations(const uint8_t *img, size_t len, bk_table_t *work, uint8_t *status)
{
    for (size_t n = 0; n < len; n++)
        status[n] = (uint8_t)bk_table_parse(img, n, work, NULL);
}

const bk_fuzzy_t *bk_table_fuzzy(const bk_table_t *t, int32_t j)
{
    if (j < 0 || j >= BK_TABLE_JOINTS || !is_fuzzy_kind(t->kind))
        return NULL;
    return &t->fuzzy[j];
}

uint32_t bk_table_rate_hz(uint32_t ts_ns)
{
    return ts_ns ? (1000000000u + ts_ns / 2u) / ts_ns : 0u;
}

size_t bk_table_sizeof(void)
{
    return sizeof(bk_table_t);
}
