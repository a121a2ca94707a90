/* Homing with the one-shot index (see homing.h). */
#include "homing.h"

#include <math.h>
#include <string.h>

#include "hal.h"

static const double counts_per_rev[BK_ARM_JOINTS] = BK_ARM_COUNTS_PER_REV_INIT;
static const int32_t motor_counts[BK_ARM_JOINTS] = BK_ARM_MOTOR_COUNTS_INIT;

int32_t bk_home_offset(int32_t index_pos, int32_t estimate, int32_t m_counts)
{
    int64_t abs_est = (int64_t)index_pos + estimate;
    int64_t m = abs_est >= 0 ? (abs_est + m_counts / 2) / m_counts
                             : -((-abs_est + m_counts / 2) / m_counts);
    return (int32_t)(m * m_counts - index_pos);
}

void bk_home_start(bk_home_t *h, const int32_t raw_now[BK_ARM_JOINTS],
                   const int32_t boot_q[BK_ARM_JOINTS], const int32_t q_target[BK_ARM_JOINTS],
                   uint8_t down_mask)
{
    memset(h, 0, sizeof *h);
    h->active = 1;
    h->down = (uint8_t)(down_mask & ((1u << BK_ARM_JOINTS) - 1u));
    for (unsigned j = 0; j < BK_ARM_JOINTS; j++) {
        double c = (double)boot_q[j] / 65536.0 * counts_per_rev[j] / (2.0 * 3.14159265358979323846);
        h->estimate[j] = (int32_t)lround(c) - raw_now[j];
        h->q_start[j] = q_target[j];
        bk_hal_write(BEEARM_QEP_STATUS(j), BEEARM_QEP_STATUS_INDEX_MASK);
        bk_hal_write(BEEARM_QEP_INDEX_CTRL(j),
                     BEEARM_QEP_INDEX_CTRL_LATCH_MASK | BEEARM_QEP_INDEX_CTRL_ONESHOT_MASK);
    }
}

uint8_t bk_home_poll(bk_home_t *h)
{
    uint8_t now = 0;
    if (!h->active)
        return 0;
    h->ticks++;
    for (unsigned j = 0; j < BK_ARM_JOINTS; j++) {
        if (h->done & (1u << j))
            continue;
        if (bk_hal_read(BEEARM_QEP_INDEX_CTRL(j)) & BEEARM_QEP_INDEX_CTRL_ONESHOT_MASK)
            continue;
        /* latched with the count before the edge into the index state: index − 1 moving
         * up, index + 1 moving down; STATUS.INDEX_DIR says which (1 = down) */
        int down = (bk_hal_read(BEEARM_QEP_STATUS(j)) & BEEARM_QEP_STATUS_INDEX_DIR_MASK) != 0;
        h->index_pos[j] = (int32_t)bk_hal_read(BEEARM_QEP_INDEX_COUNT(j)) + (down ? -1 : 1);
        h->offset[j] = bk_home_offset(h->index_pos[j], h->estimate[j], motor_counts[j]);
        h->done = (uint8_t)(h->done | (1u << j));
        now = (uint8_t)(now | (1u << j));
    }
    if (h->done == (1u << BK_ARM_JOINTS) - 1u) {
        h->active = 0;
    } else if (h->ticks > BK_HOME_SWEEP_TICKS + 100u) {
        h->failed = (uint8_t)(((1u << BK_ARM_JOINTS) - 1u) & ~h->done);
        h->active = 0;
        for (unsigned j = 0; j < BK_ARM_JOINTS; j++)
            if (h->failed & (1u << j))
                bk_hal_write(BEEARM_QEP_INDEX_CTRL(j), 0);
    }
    return now;
}

int32_t bk_home_target(const bk_home_t *h, unsigned j)
{
    double frac = h->ticks >= BK_HOME_SWEEP_TICKS ? 1.0 : (double)h->ticks / BK_HOME_SWEEP_TICKS;
    double rev_rad = 2.0 * 3.14159265358979323846 * motor_counts[j] / counts_per_rev[j];
    double sweep = frac * BK_HOME_SWEEP_REV_X4 / 4.0 * rev_rad * 65536.0;
    return h->q_start[j] + (int32_t)lround((h->down & (1u << j)) ? -sweep : sweep);
}
