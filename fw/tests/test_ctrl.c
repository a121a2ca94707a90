/* Six-joint tick: a zeroed (rejected) table gives the safe state (zero duty); the
 * compiled-in default tables of every kind run full-range, adversarial inputs with every
 * duty inside its limits (and, under the sanitize build, without undefined behaviour);
 * scheduled kinds really change gains.  C vs Python: tests/test_ctrl_loop.py. */
#include <stdint.h>
#include <string.h>

#include "beearm/ctrl.h"
#include "check.h"

static uint64_t rng = 0x243f6a8885a308d3u;
static int32_t rnd_i32(void)
{
    rng = rng * 6364136223846793005u + 1442695040888963407u;
    uint32_t u = (uint32_t)(rng >> 32);
    if ((u & 15u) == 0)
        return (u & 16u) ? INT32_MAX : INT32_MIN;
    return (int32_t)(u % 2000000u) - 1000000; /* ±15 rad */
}

static bk_table_t table;
static bk_ctrl_state_t st;

static void test_zeroed_table_is_safe(void)
{
    memset(&table, 0, sizeof table);
    bk_ctrl_reset(&st);
    int32_t tgt[BK_CTRL_JOINTS] = {1 << 16, -(1 << 16), 5, 6, 7, 8}, meas[BK_CTRL_JOINTS] = {0};
    int32_t duty[BK_CTRL_JOINTS] = {1, 1, 1, 1, 1, 1};
    bk_ctrl_step(&st, &table, tgt, meas, NULL, duty);
    for (int j = 0; j < BK_CTRL_JOINTS; j++)
        CHECK_EQ_INT(duty[j], 0);
}

static void test_defaults_full_range(uint32_t kind)
{
    size_t len = 0;
    const uint8_t *img = bk_table_default_image(kind, &len);
    CHECK(img != NULL);
    if (!img)
        return;
    CHECK_EQ_INT(bk_table_parse(img, len, &table, NULL), BK_TABLE_OK);
    bk_ctrl_reset(&st);
    int32_t tgt[BK_CTRL_JOINTS], meas[BK_CTRL_JOINTS], duty[BK_CTRL_JOINTS];
    int out_of_range = 0, gain_changes = 0;
    int32_t last_kp = 0;
    for (int k = 0; k < 20000; k++) {
        for (int j = 0; j < BK_CTRL_JOINTS; j++) {
            tgt[j] = rnd_i32();
            meas[j] = (k & 64) ? rnd_i32() : bk_sat32((int64_t)tgt[j] - rnd_i32() / 64);
        }
        bk_ctrl_step(&st, &table, tgt, meas, NULL, duty);
        for (int j = 0; j < BK_CTRL_JOINTS; j++)
            out_of_range += duty[j] < table.ctrl[j].u_min || duty[j] > table.ctrl[j].u_max;
        gain_changes += st.gains[0][BK_GAIN_KP] != last_kp;
        last_kp = st.gains[0][BK_GAIN_KP];
    }
    CHECK_EQ_INT(out_of_range, 0);
    if (kind == BK_TABLE_KIND_PID)
        CHECK(gain_changes <= 1); /* fixed gains: set once */
    else
        CHECK(gain_changes > 100); /* scheduled every tick */
}

int main(void)
{
    test_zeroed_table_is_safe();
    test_defaults_full_range(BK_TABLE_KIND_PID);
    test_defaults_full_range(BK_TABLE_KIND_FUZZY_PID);
    test_defaults_full_range(BK_TABLE_KIND_FOPID);
    return check_summary();
}
