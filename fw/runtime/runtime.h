/* The firmware runtime: one control tick and the host command set, over the HAL.
 *
 * OS-independent: the ports (fw/port/posix: fw-host; fw/port/freertos: the board)
 * create the tasks and the links and call
 *   bk_rt_tick()        from the control task, once per FPGA tick (board: the tick IRQ;
 *                       SIL: each HIL sense, or a paced timer), highest priority;
 *   bk_rt_host_frame()  from a link task, for each valid frame from the host;
 *   bk_rt_shutdown()    on exit: drives off, final telemetry.
 * Outgoing frames (replies, telemetry, fault records) go through cfg.host_tx, which
 * must not block (the ports queue them): the control task never waits on a link.
 *
 * One tick (docs/runtime.md):
 *   1. tick pending? ack it; read the coherent encoder snapshot → q_measured (rad Q16.16)
 *   2. at the tick boundary: swap in a committed table (only while DISARMED) and a newly
 *      commanded trajectory
 *   3. ARMED: advance the trajectory → q_target (synchronised trapezoid, or the IK
 *      stream of a Cartesian circle)
 *   4. supervisor checks (faults, arming) → drive or not
 *   5. drive: the six-joint controller (PID / fuzzy-PID / ABC-fuzzy FOPID) → duties;
 *      else duties 0 and drives off
 *   6. supervisor tick end (deadline, metrics) → pet the FPGA watchdog only if healthy
 *   7. telemetry every TELEMETRY_EVERY ticks; a FAULT record when a fault latches
 * Commands that move the arm are accepted only while ARMED (there is nothing to move
 * otherwise, and an armed start then always begins at the measured pose).  A target
 * that is outside the joint limits or unreachable is refused with NAK OUT_OF_RANGE;
 * while ARMED it also latches FAULT INVALID_COMMAND — the arm never moves on data that
 * failed validation, and the operator is told loudly.
 * Table download: begin/chunk/commit into a spare buffer; commit validates (length,
 * CRC-32, version, every bound) into a staging table; the swap happens at the next tick
 * boundary while DISARMED; any NAK leaves the active table as it was. */
#ifndef BEEARM_RUNTIME_H
#define BEEARM_RUNTIME_H

#include <stddef.h>
#include <stdint.h>

#include "armio.h"
#include "homing.h"
#include "beearm/ctrl.h"
#include "beearm/gen/fw_params.h"
#include "beearm/osal.h"
#include "beearm/protocol.h"
#include "beearm/supervisor.h"
#include "beearm/tables.h"
#include "beearm/trajectory.h"

typedef void (*bk_rt_tx_fn)(void *ctx, const uint8_t *wire, size_t len);

typedef struct {
    uint32_t tick_ns; /* control period */
    uint32_t boot_kind; /* compiled-in default table to start with (BK_TABLE_KIND_*) */
    uint32_t telemetry_every;
    bk_rt_tx_fn host_tx; /* never blocks */
    void *host_ctx;
    /* Incremental encoders: the pose the arm powers up in (rad Q16.16); the first arming
     * then homes every joint on its one-shot index (homing.h).  NULL: counts are already
     * absolute (SIL plant, an encoder preset). */
    const int32_t *home_boot_q;
    uint8_t home_down_mask; /* joints whose homing sweep goes downward (bit j) */
} bk_rt_config_t;

enum {
    BK_TRAJ_NONE = 0,
    BK_TRAJ_MOVE = 1,
    BK_TRAJ_PATH = 2
};

typedef struct {
    int kind; /* BK_TRAJ_* */
    bk_traj_joint move; /* MOVE, and the approach of a PATH */
    bk_path path;
    bk_path_ik stream; /* points into path */
    int64_t started; /* tick the current segment began */
    int phase; /* PATH: 0 approach move, 1 on the path */
    double seed[BK_ARM_JOINTS]; /* PATH: joints at the path's start */
} bk_rt_traj_t;

typedef struct {
    bk_osal_mutex_t lock; /* control tick vs command handling */
    bk_osal_mutex_t cmd_lock; /* serialises command handlers of several links */
    bk_rt_config_t cfg;
    int32_t params_rw[BK_PARAM_ID_LIMIT]; /* RW parameter values by id (fw_params.h) */

    bk_sup_t sup;
    bk_ctrl_state_t ctrl;
    bk_table_t tables[2];
    int active; /* index of the running table */
    uint8_t swap_pending;
    uint32_t active_crc, active_len;
    uint32_t staged_crc, staged_len;
    uint32_t swaps; /* tables swapped in since boot (parameter TABLE_SWAPS) */

    /* table download (link side) */
    uint8_t dl_buf[BK_TABLE_IMAGE_SIZE_MAX];
    uint8_t dl_open;
    uint32_t dl_total, dl_crc, dl_received, dl_last_offset, dl_last_len;

    bk_rt_traj_t traj[2];
    int traj_active;
    uint8_t traj_pending;

    bk_home_t home; /* homing (cfg.home_boot_q) */
    uint8_t homed;
    bk_io_snapshot_t snap;
    uint32_t last_seq;
    uint8_t have_snapshot;
    int32_t q_target[BK_ARM_JOINTS];
    int32_t qd_target[BK_ARM_JOINTS]; /* the profile's velocity (Q16.16 rad/s), 0 at rest */
    int32_t qdd_target[BK_ARM_JOINTS]; /* and acceleration (Q16.16 rad/s²) */
    bk_ctrl_ff_t ff; /* the tick's feedforward input (feedforward.h) */
    int32_t duty[BK_ARM_JOINTS];
    uint8_t drives_on;
    uint32_t wdog_cycles; /* watchdog timeout written to the FPGA (read back each tick) */
    uint8_t host_fresh;
    uint32_t tick;
    uint32_t telem_every, telem_phase; /* telem_phase = tick % telem_every (bk_rt_tick) */
    uint32_t overruns;
    uint32_t host_dropped; /* malformed host frames, all links (bk_rt_host_bytes) */
    uint32_t plant_dropped; /* malformed plant frames (reported by the SIL port) */
    uint16_t tx_seq;
} bk_rt_t;

int bk_rt_init(bk_rt_t *rt, const bk_rt_config_t *cfg);
/* t_sched_ns: when this tick was due (paced/board), or 0 in lockstep (not late by
 * construction). */
void bk_rt_tick(bk_rt_t *rt, uint64_t t_sched_ns);
void bk_rt_host_frame(bk_rt_t *rt, const bk_frame_t *f);
/* Bytes from a host link (one decoder per link): valid frames go to bk_rt_host_frame,
 * malformed ones are dropped and counted in host_dropped (parameter HOST_DROPPED). */
void bk_rt_host_bytes(bk_rt_t *rt, bk_decoder_t *dec, const uint8_t *data, size_t n);
/* The firmware's own (unsolicited) HELLO as a wire frame for one new host connection
 * (flags 0, the next outgoing sequence number); returns its length, 0 if cap is too
 * small.  For links with a connect event (TCP accept); a UART has none (docs/protocol.md
 * "Conversation rules"). */
size_t bk_rt_hello_wire(bk_rt_t *rt, uint8_t *wire, size_t cap);
/* A host link went quiet/away or came up: counts as host silence for the supervisor. */
void bk_rt_shutdown(bk_rt_t *rt);
/* Provided by each port (main): the live value of a platform parameter (OS_TICKS,
 * TIMER_CYCLES, TIMER_HZ, CPU_SCTLR, CPU_TTBR0, CPU_L2, PEEK_DATA; host/beearm/wire/params.py).
 * Returns 1 and sets *v for the ids the port answers, 0 otherwise.  `params_rw` holds the
 * RW parameters (PEEK_ADDR).  Called with the runtime's lock held. */
int bk_port_param(uint32_t id, const int32_t *params_rw, int32_t *v);
/* Duties as the drives see them (after supervisor), Q16.16. */
void bk_rt_duties(const bk_rt_t *rt, int32_t duty[BK_ARM_JOINTS]);

#endif
