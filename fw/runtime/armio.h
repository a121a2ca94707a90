/* The arm's I/O through the FPGA register bank (over the HAL, so the same on the board
 * and in SIL): probe, configure, coherent encoder snapshot, duties, arming, watchdog.
 *
 * Units: joint angles rad in Q16.16 (counts converted with the generated
 * beearm/gen/arm_config.h constants), duties Q16.16 with ±1.0 = full scale (the
 * controller's unit; written as DUTY = u·PERIOD/2^16 counts, clamped to ±PERIOD).
 * Timing: tick and watchdog periods in 50 MHz FPGA clock cycles (BEEARM_CLK_HZ). */
#ifndef BEEARM_ARMIO_H
#define BEEARM_ARMIO_H

#include <stdint.h>

#include "beearm/gen/arm_config.h"

enum {
    BK_IO_OK = 0,
    BK_IO_E_ID = -1, /* ID register is not the beearm magic: no bank / wrong bitstream */
    BK_IO_E_VERSION = -2, /* register-map major version differs from the header's */
    BK_IO_E_CAPS = -3, /* fewer PWM/QEP channels than joints, or no tick/watchdog */
};

typedef struct {
    uint32_t tick_seq; /* SNAP_SEQ of this snapshot */
    int32_t counts[BK_ARM_JOINTS];
    int32_t q[BK_ARM_JOINTS]; /* rad Q16.16 */
    uint8_t qerr_mask; /* sticky quadrature errors (bit j) */
    uint8_t same_dir_mask; /* QEPn_STATUS.SAME_DIR (bit j): last two edges one way */
    uint8_t coherent; /* SNAP_SEQ equal before and after reading the counts */
} bk_io_snapshot_t;

int bk_io_probe(void);
/* Drives off (CONTROL.ARM = 0, every PWM disabled with duty 0), PWM period, tick timer
 * (period, IRQ), watchdog timeout; clears stale tick/overrun/quadrature flags. */
void bk_io_configure(uint32_t tick_cycles, uint32_t wdog_timeout_cycles, uint32_t pwm_period);
void bk_io_read_snapshot(bk_io_snapshot_t *s);
/* Acknowledge the tick (drops the IRQ level). Returns 1 if the timer flagged an overrun
 * (a tick arrived before the previous one was acknowledged), and clears it. */
int bk_io_tick_ack(void);
int bk_io_tick_pending(void);
/* All six duties change together (PWM_HOLD around the writes). */
void bk_io_write_duties(const int32_t u_q16[BK_ARM_JOINTS]);
void bk_io_drives(int on); /* CONTROL.ARM and every channel's ENABLE */
void bk_io_pet(void);
int bk_io_bitten(void);
/* The documented re-arm rule after a bite: W1C BITTEN (drives stay off until
 * bk_io_drives(1)). */
void bk_io_watchdog_clear(void);
void bk_io_clear_qerr(void);
int32_t bk_io_counts_to_q16(int32_t counts, unsigned joint);
/* Homing (homing.h): from now on joint j's counts are the QEP count + off (0 at boot). */
void bk_io_set_count_offset(unsigned joint, int32_t off);

#endif
