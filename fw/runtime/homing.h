/* Homing with the encoders' one-shot index (QEPn_INDEX_CTRL.ONESHOT, docs/cosim.md).
 *
 * Incremental encoders count from 0 at power-up.  Each motor has one index pulse per
 * revolution (BK_ARM_MOTOR_COUNTS_INIT counts apart), and the index of revolution m sits
 * at the absolute count m·M (the joint's zero is on an index).  The arm powers up parked
 * at a known pose, to better than half a motor revolution (±1.15° at a 156:1 joint):
 * that picks m, the index fixes the count exactly.
 *
 * Procedure (the runtime runs it at the first arming when the port gave a boot pose,
 * bk_rt_config_t.home_boot_q): every joint's INDEX_CTRL := LATCH | ONESHOT; each
 * unreferenced joint sweeps by 1.25 motor revolutions in BK_HOME_SWEEP_TICKS, upward or,
 * for the joints of down_mask, downward (closed loop, relative counts); the first index a joint meets latches its count and
 * clears LATCH/ONESHOT in hardware at that very edge, so exactly one index acts however
 * many pass before the firmware looks; ONESHOT reading 0 is completion.  The index
 * position is INDEX_COUNT + 1 moving up, INDEX_COUNT − 1 moving down (the count before
 * the edge into the index state is latched), QEPn_STATUS.INDEX_DIR says which way the
 * latching edge went (register map 1.2; a joint that sags or overshoots onto its index
 * the other way is referenced exactly too);
 * offset = m·M − index position with m = round((index position + boot estimate) / M);
 * from then on absolute count = QEP count + offset (armio's count offset, so the
 * count is never rewritten under a moving joint).  A joint that meets no index in the
 * sweep stays unreferenced (failed mask). */
#ifndef BEEARM_HOMING_H
#define BEEARM_HOMING_H

#include <stdint.h>

#include "beearm/gen/arm_config.h"

#define BK_HOME_SWEEP_TICKS 300u /* ticks for the 1.25-revolution sweep */
#define BK_HOME_SWEEP_REV_X4 5 /* sweep length in quarter motor revolutions */

typedef struct {
    uint8_t active; /* sweep in progress */
    uint8_t done; /* joints referenced (bit j) */
    uint8_t failed; /* joints that met no index in the sweep */
    uint8_t down; /* joints that sweep downward (bit j) */
    uint32_t ticks; /* since the start */
    int32_t estimate[BK_ARM_JOINTS]; /* boot estimate: absolute ≈ raw + estimate */
    int32_t offset[BK_ARM_JOINTS]; /* absolute = raw + offset (done joints) */
    int32_t index_pos[BK_ARM_JOINTS]; /* raw count of the index that acted */
    int32_t q_start[BK_ARM_JOINTS]; /* Q16.16 target at the start */
} bk_home_t;

/* The offset that makes the index at raw count `index_pos` an exact multiple of M, the
 * multiple nearest to index_pos + estimate. */
int32_t bk_home_offset(int32_t index_pos, int32_t estimate, int32_t motor_counts);
/* Arm the one-shot index on every joint; raw_now: the current raw counts, boot_q: the
 * pose the arm is believed to be in now (rad Q16.16), q_target: the current targets,
 * down_mask: joints that sweep downward (bit j; e.g. a joint parked near its upper limit). */
void bk_home_start(bk_home_t *h, const int32_t raw_now[BK_ARM_JOINTS],
                   const int32_t boot_q[BK_ARM_JOINTS], const int32_t q_target[BK_ARM_JOINTS],
                   uint8_t down_mask);
/* Once per tick while active: returns the joints referenced at this call. */
uint8_t bk_home_poll(bk_home_t *h);
/* The sweep set-point of an unreferenced joint j at the current tick (rad Q16.16). */
int32_t bk_home_target(const bk_home_t *h, unsigned j);

#endif
