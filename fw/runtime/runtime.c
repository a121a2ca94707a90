/* Firmware runtime: control tick + host command set (see runtime.h for the sequence and
 * the rules; docs/runtime.md for the design).  Floating point appears only in the
 * trajectory/kinematics layer (double precision on the A9's VFP); the control law it
 * feeds is integer (bk_ctrl_step). */
#include "runtime.h"

#include <math.h>
#include <string.h>

#include "beearm/crc.h"
#include "beearm/fixed.h"
#include "beearm/gen/fw_params.h"
#include "beearm/kinematics.h"
#include "hal.h"

static const double arm_vmax[BK_ARM_JOINTS] = BK_ARM_VMAX_INIT;
static const double arm_amax[BK_ARM_JOINTS] = BK_ARM_AMAX_INIT;

#define Q16 65536.0
#define NPARAMS ((int)BK_PARAM_ID_LIMIT)

/* ---- helpers --------------------------------------------------------------------- */

static int32_t rad_to_q16(double v)
{
    double s = v * Q16;
    if (!(s == s))
        return 0; /* NaN never reaches the controller */
    if (s > 2147483647.0)
        return INT32_MAX;
    if (s < -2147483648.0)
        return INT32_MIN;
    return (int32_t)lround(s);
}

static double q16_to_rad(int32_t v)
{
    return (double)v / Q16;
}

static void send(bk_rt_t *rt, uint8_t type, uint8_t flags, uint16_t seq, const uint8_t *body,
                 size_t len)
{
    uint8_t wire[BK_PROTO_MAX_WIRE];
    if (!rt->cfg.host_tx)
        return;
    size_t n = bk_frame_encode(type, flags, seq, body, len, wire, sizeof wire);
    if (n)
        rt->cfg.host_tx(rt->cfg.host_ctx, wire, n);
}

static uint16_t next_seq(bk_rt_t *rt)
{
    return rt->tx_seq++;
}

/* The image's own CRC-32 (its last four bytes, little-endian: CRC-32 of everything before
 * them, checked by bk_table_parse).  This identifies WHICH table is active; the CRC-32 of
 * a whole image would be the same residue constant for every intact image. */
static uint32_t image_crc(const uint8_t *img, size_t len)
{
    return len >= 4 ? (uint32_t)bk_get_le(img + len - 4, 4) : 0u;
}

static void reply_ack(bk_rt_t *rt, const bk_frame_t *f)
{
    if (!(f->flags & BK_FLAG_ACK_REQ))
        return;
    bk_msg_ack_t a = {.ref_type = f->type, .reserved0 = 0, .ref_seq = f->seq};
    uint8_t body[8];
    send(rt, BK_MSG_ACK, BK_FLAG_REPLY, f->seq, body, bk_msg_ack_pack(&a, body));
}

/* NAKs are sent whether or not ACK_REQ was set: a refusal must never be silent. */
static void reply_nak(bk_rt_t *rt, const bk_frame_t *f, uint8_t reason, uint32_t detail)
{
    bk_msg_nak_t n = {.ref_type = f->type, .reason = reason, .ref_seq = f->seq, .detail = detail};
    uint8_t body[8];
    send(rt, BK_MSG_NAK, BK_FLAG_REPLY, f->seq, body, bk_msg_nak_pack(&n, body));
}

static int32_t param_default(uint32_t id)
{
#define X(pid, NAME, acc, lo, hi, def, dis) \
    if (id == (pid))                        \
        return (def);
    BK_PARAM_LIST(X)
#undef X
    return 0;
}

/* Supervisor configuration from the RW parameters and the active table's limits. */
static void sup_configure(bk_rt_t *rt)
{
    const bk_table_t *t = &rt->tables[rt->active];
    bk_sup_config_t c;
    memset(&c, 0, sizeof c);
    c.period_ns = rt->cfg.tick_ns;
    c.deadline_ns = (uint32_t)((uint64_t)rt->cfg.tick_ns *
                               (uint32_t)rt->params_rw[BK_PARAM_DEADLINE_PERMILLE] / 1000u);
    c.max_consecutive_misses = (uint16_t)rt->params_rw[BK_PARAM_MAX_CONSECUTIVE_MISSES];
    c.link_timeout_ticks = (uint32_t)rt->params_rw[BK_PARAM_LINK_TIMEOUT_TICKS];
    c.host_timeout_ticks = (uint32_t)rt->params_rw[BK_PARAM_HOST_TIMEOUT_TICKS];
    for (int j = 0; j < BK_ARM_JOINTS; j++) {
        c.following_error_max[j] = t->limits[j].err_max;
        c.q_min[j] = t->limits[j].pos_min;
        c.q_max[j] = t->limits[j].pos_max;
    }
    /* A new configuration (table swap, disarmed-only parameter) restarts the
     * supervisor's state, never the tick number faults latch: that is the FPGA's. */
    uint32_t tick_no = rt->sup.tick;
    bk_sup_init(&rt->sup, &c);
    rt->sup.tick = tick_no;
}

static void configure_io(bk_rt_t *rt)
{
    uint32_t tick_cycles = (uint32_t)((uint64_t)rt->cfg.tick_ns * BEEARM_CLK_HZ / 1000000000u);
    uint32_t wdog = tick_cycles * (uint32_t)rt->params_rw[BK_PARAM_WDOG_TIMEOUT_TICKS];
    bk_io_configure(tick_cycles, wdog, BEEARM_PWM_PERIOD_RESET);
    rt->wdog_cycles = wdog;
    rt->drives_on = 0;
}

static void drives(bk_rt_t *rt, int on)
{
    if (rt->drives_on == (uint8_t)on)
        return;
    bk_io_drives(on);
    rt->drives_on = (uint8_t)on;
}

/* ---- init ------------------------------------------------------------------------ */

int bk_rt_init(bk_rt_t *rt, const bk_rt_config_t *cfg)
{
    memset(rt, 0, sizeof *rt);
    rt->cfg = *cfg;
    if (bk_osal_mutex_init(&rt->lock) || bk_osal_mutex_init(&rt->cmd_lock))
        return -1;
    for (int id = 0; id < NPARAMS; id++)
        rt->params_rw[id] = param_default((uint32_t)id);
    rt->params_rw[BK_PARAM_TELEMETRY_EVERY] = (int32_t)cfg->telemetry_every;

    size_t len = 0;
    const uint8_t *img = bk_table_default_image(cfg->boot_kind, &len);
    if (!img || bk_table_parse(img, len, &rt->tables[0], NULL) != BK_TABLE_OK)
        return -2;
    if (rt->tables[0].ts_ns != cfg->tick_ns)
        return -3; /* operators designed for another Ts */
    rt->active = 0;
    rt->active_len = (uint32_t)len;
    rt->active_crc = image_crc(img, len);

    int io = bk_io_probe();
    if (io != BK_IO_OK)
        return -10 + io;
    configure_io(rt);
    sup_configure(rt);
    bk_ctrl_reset(&rt->ctrl);
    return 0;
}

/* ---- trajectory ------------------------------------------------------------------ */

static void traj_cancel(bk_rt_t *rt)
{
    rt->traj[rt->traj_active].kind = BK_TRAJ_NONE;
    rt->traj_pending = 0;
}

/* Advance the active trajectory one tick: writes q_target, qd_target, qdd_target (the
 * profile's q, q̇, q̈: bk_traj_joint_eval's analytic ones for a move or an approach, the
 * IK stream's central differences on a path); returns a BK_TRAJ_E* code on an unexpected
 * failure (the path was dry-run before it was accepted).  The caller zeroed qd/qdd. */
static int traj_advance(bk_rt_t *rt)
{
    bk_rt_traj_t *tr = &rt->traj[rt->traj_active];
    double q[BK_ARM_JOINTS], qd[BK_ARM_JOINTS], qdd[BK_ARM_JOINTS], t;
    if (tr->kind == BK_TRAJ_NONE)
        return 0;
    double ts = (double)rt->cfg.tick_ns * 1e-9;
    if (tr->kind == BK_TRAJ_MOVE || (tr->kind == BK_TRAJ_PATH && tr->phase == 0)) {
        t = (double)((int64_t)rt->tick - tr->started) * ts;
        bk_traj_joint_eval(&tr->move, t, q, qd, qdd);
        if (t >= tr->move.T) {
            if (tr->kind == BK_TRAJ_MOVE) {
                tr->kind = BK_TRAJ_NONE;
            } else {
                int rc = bk_path_ik_init(&tr->stream, &tr->path, tr->seed, arm_vmax, arm_amax, 0.0);
                if (rc < 0)
                    return rc;
                tr->phase = 1;
            }
        }
    } else {
        int rc = bk_path_ik_next(&tr->stream, &t, q, qd, qdd);
        if (rc < 0)
            return rc;
        if (rc == 0) {
            tr->kind = BK_TRAJ_NONE;
            return 0;
        }
    }
    for (int j = 0; j < BK_ARM_JOINTS; j++) {
        rt->q_target[j] = rad_to_q16(q[j]);
        rt->qd_target[j] = rad_to_q16(qd[j]);
        rt->qdd_target[j] = rad_to_q16(qdd[j]);
    }
    return 0;
}

/* ---- the control tick ------------------------------------------------------------ */

static void send_telemetry(bk_rt_t *rt)
{
    bk_msg_telemetry_t m;
    bk_sup_metrics_t met;
    memset(&m, 0, sizeof m);
    bk_sup_metrics(&rt->sup, &met);
    /* The FPGA's tick count at the snapshot (in SIL: the plant's tick), so telemetry
     * joins plant logs and board traces tick for tick. */
    m.tick = rt->snap.tick_seq;
    m.state = rt->sup.state;
    m.fault = rt->sup.fault.code;
    m.status = (uint8_t)(1u | (rt->have_snapshot && rt->sup.ticks_since_plant == 0 ? 2u : 0u) | 4u |
                         (rt->traj[rt->traj_active].kind != BK_TRAJ_NONE ? 8u : 0u));
    for (int j = 0; j < BK_ARM_JOINTS; j++) {
        m.q_target[j] = rt->q_target[j];
        m.q_measured[j] = rt->snap.q[j];
        /* Q16.16 (±1.0 = full) → the protocol's Q1.15, symmetric ±32767 */
        m.duty[j] =
            (int16_t)bk_clamp64(bk_round_shr64((int64_t)rt->duty[j] * 32767, 16), -32767, 32767);
        m.kp[j] = rt->ctrl.gains[j][BK_GAIN_KP];
        m.ki[j] = rt->ctrl.gains[j][BK_GAIN_KI];
        m.kd[j] = rt->ctrl.gains[j][BK_GAIN_KD];
    }
    m.exec_min_ns = met.exec_min_ns;
    m.exec_mean_ns = met.exec_mean_ns;
    m.exec_max_ns = met.exec_max_ns;
    m.jitter_max_ns = met.jitter_max_ns;
    m.deadline_misses = met.deadline_misses;
    uint8_t body[BK_MSG_TELEMETRY_MAX_LEN];
    send(rt, BK_MSG_TELEMETRY, 0, next_seq(rt), body, bk_msg_telemetry_pack(&m, body));
}

static void send_fault(bk_rt_t *rt)
{
    bk_msg_fault_t m = {.code = rt->sup.fault.code,
                        .joint = rt->sup.fault.joint,
                        .reserved0 = 0,
                        .tick = rt->sup.fault.tick,
                        .detail = rt->sup.fault.detail};
    uint8_t body[BK_MSG_FAULT_MAX_LEN];
    send(rt, BK_MSG_FAULT, 0, next_seq(rt), body, bk_msg_fault_pack(&m, body));
}

void bk_rt_tick(bk_rt_t *rt, uint64_t t_sched_ns)
{
    uint64_t t0 = bk_osal_now_ns();
    bk_osal_mutex_lock(&rt->lock);

    int fresh = 0;
    if (bk_io_tick_pending()) {
        if (bk_io_tick_ack())
            rt->overruns++;
        bk_io_read_snapshot(&rt->snap);
        fresh = rt->snap.coherent && (!rt->have_snapshot || rt->snap.tick_seq != rt->last_seq);
        rt->last_seq = rt->snap.tick_seq;
        rt->have_snapshot = 1;
    }
    if (rt->home.active) {
        /* joints referenced now: counts become absolute; target moves with the measurement */
        uint8_t now = bk_home_poll(&rt->home);
        for (unsigned j = 0; j < BK_ARM_JOINTS; j++) {
            if (!(now & (1u << j)))
                continue;
            bk_io_set_count_offset(j, rt->home.offset[j]);
            rt->snap.counts[j] =
                (int32_t)((uint32_t)rt->snap.counts[j] + (uint32_t)rt->home.offset[j]);
            int32_t q = bk_io_counts_to_q16(rt->snap.counts[j], j);
            rt->q_target[j] += q - rt->snap.q[j];
            rt->snap.q[j] = q;
        }
        if (!rt->home.active)
            rt->homed = 1;
    }

    /* Tick boundary: committed table (disarmed only) and a new trajectory. */
    if (rt->swap_pending && bk_sup_may_swap_tables(&rt->sup)) {
        rt->active ^= 1;
        rt->active_crc = rt->staged_crc;
        rt->active_len = rt->staged_len;
        rt->swaps++;
        rt->swap_pending = 0;
        bk_ctrl_reset(&rt->ctrl);
        sup_configure(rt);
    }
    if (rt->traj_pending) {
        rt->traj_active ^= 1;
        rt->traj[rt->traj_active].started = (int64_t)rt->tick;
        rt->traj_pending = 0;
    }

    /* at rest unless a profile is running this tick (hold, homing, a direct target) */
    memset(rt->qd_target, 0, sizeof rt->qd_target);
    memset(rt->qdd_target, 0, sizeof rt->qdd_target);
    int traj_rc = 0;
    if (rt->sup.state == BK_STATE_ARMED)
        traj_rc = traj_advance(rt);

    bk_sup_inputs_t in;
    memset(&in, 0, sizeof in);
    in.t_sched_ns = t_sched_ns ? t_sched_ns : t0;
    in.t_start_ns = t0;
    in.tick = rt->snap.tick_seq; /* the number telemetry reports: faults latch the same */
    in.plant_fresh = (uint8_t)fresh;
    in.host_fresh = rt->host_fresh;
    rt->host_fresh = 0;
    /* Only tables that passed bk_table_parse are ever made active; a zero kind would mean
     * the active slot was never filled. */
    in.tables_valid = rt->tables[rt->active].kind != 0;
    /* Read back what the FPGA holds, not what we meant to write. */
    in.watchdog_configured =
        rt->wdog_cycles != 0 && bk_hal_read(BEEARM_WDOG_TIMEOUT_OFFSET) == rt->wdog_cycles;
    in.watchdog_bitten = (uint8_t)bk_io_bitten();
    in.qerr_mask = rt->snap.qerr_mask;
    memcpy(in.enc_count, rt->snap.counts, sizeof in.enc_count); /* stuck-phase detector */
    in.same_dir_mask = rt->snap.same_dir_mask;
    memcpy(in.duty_prev, rt->duty, sizeof in.duty_prev); /* still last tick's duties */
    memcpy(in.q_target, rt->q_target, sizeof in.q_target);
    memcpy(in.q_measured, rt->snap.q, sizeof in.q_measured);

    bk_sup_out_t out;
    bk_sup_tick_begin(&rt->sup, &in, &out);
    if (traj_rc < 0 && rt->sup.state == BK_STATE_ARMED) {
        bk_sup_raise(&rt->sup, BK_FAULT_INVALID_COMMAND, 255, traj_rc);
        out.drive = 0;
        out.fault_now = 1;
    }
    if (out.watchdog_rearm) {
        bk_io_watchdog_clear();
        bk_io_clear_qerr();
    }
    if (out.just_armed) {
        /* Bumpless start: hold where the arm is. */
        memcpy(rt->q_target, rt->snap.q, sizeof rt->q_target);
        traj_cancel(rt);
        bk_ctrl_reset(&rt->ctrl);
        if (rt->cfg.home_boot_q && !rt->homed && !rt->home.active)
            bk_home_start(&rt->home, rt->snap.counts, rt->cfg.home_boot_q, rt->q_target,
                          rt->cfg.home_down_mask);
    }
    if (rt->home.active && rt->sup.state == BK_STATE_ARMED)
        for (unsigned j = 0; j < BK_ARM_JOINTS; j++)
            if (!(rt->home.done & (1u << j)))
                rt->q_target[j] = bk_home_target(&rt->home, j);

    if (out.drive) {
        /* Feedforward of the set-point (gravity at q_target, q̇/q̈ of the profile; 0 at rest).
         * At arming q_target = the measured pose, so the first tick already holds the arm
         * against gravity: the duty steps from 0 to the holding duty while the position
         * does not move (bumpless in position; the integrator starts at 0 and only has to
         * take the model error).  During homing the gravity uses the boot-pose angles. */
        const bk_table_t *t = &rt->tables[rt->active];
        memcpy(rt->ff.dq_ref, rt->qd_target, sizeof rt->ff.dq_ref);
        if (t->ff_on)
            bk_ff_step(t->ff, t->gravity, rt->q_target, rt->qd_target, rt->qdd_target, rt->ff.u);
        else
            memset(rt->ff.u, 0, sizeof rt->ff.u);
        bk_ctrl_step(&rt->ctrl, t, rt->q_target, rt->snap.q, &rt->ff, rt->duty);
        drives(rt, 1);
    } else {
        memset(rt->duty, 0, sizeof rt->duty);
        drives(rt, 0);
        if (rt->sup.state != BK_STATE_ARMED) {
            bk_ctrl_reset(&rt->ctrl);
            memcpy(rt->q_target, rt->snap.q, sizeof rt->q_target); /* track while idle */
        }
    }
    bk_io_write_duties(rt->duty);

    if (out.fault_now) {
        traj_cancel(rt);
        send_fault(rt);
    }

    uint64_t t1 = bk_osal_now_ns();
    uint64_t exec = t1 - t0;
    if (bk_sup_tick_end(&rt->sup, exec > UINT32_MAX ? UINT32_MAX : (uint32_t)exec))
        bk_io_pet();

    rt->tick++;
    /* telemetry when tick % every == 0, the remainder counted up instead of divided each
     * tick (a 32-bit division is a library call on the Cortex-A9): recomputed, with one
     * division, only when every changed (PARAM_SET; telem_every = 0 while off) or tick
     * wrapped to 0, so the ticks that send are exactly those of the division */
    int32_t every = rt->params_rw[BK_PARAM_TELEMETRY_EVERY];
    if (every <= 0) {
        rt->telem_every = 0;
    } else {
        if ((uint32_t)every != rt->telem_every || rt->tick == 0) {
            rt->telem_every = (uint32_t)every;
            rt->telem_phase = rt->tick % (uint32_t)every;
        } else if (++rt->telem_phase == (uint32_t)every) {
            rt->telem_phase = 0;
        }
        if (rt->telem_phase == 0)
            send_telemetry(rt);
    }
    bk_osal_mutex_unlock(&rt->lock);
}

void bk_rt_duties(const bk_rt_t *rt, int32_t duty[BK_ARM_JOINTS])
{
    memcpy(duty, rt->duty, sizeof rt->duty);
}

void bk_rt_shutdown(bk_rt_t *rt)
{
    bk_osal_mutex_lock(&rt->lock);
    if (rt->sup.state == BK_STATE_ARMED)
        bk_sup_disarm(&rt->sup);
    memset(rt->duty, 0, sizeof rt->duty);
    bk_io_write_duties(rt->duty);
    bk_io_drives(0);
    rt->drives_on = 0;
    send_telemetry(rt);
    bk_osal_mutex_unlock(&rt->lock);
}

/* ---- commands -------------------------------------------------------------------- */

static void pose_from(const int32_t pos[3], const int32_t rpy[3], double T[16])
{
    double r = q16_to_rad(rpy[0]), p = q16_to_rad(rpy[1]), y = q16_to_rad(rpy[2]);
    double cr = cos(r), sr = sin(r), cp = cos(p), sp = sin(p), cy = cos(y), sy = sin(y);
    /* R = Rz(yaw) Ry(pitch) Rx(roll) (docs/protocol.md "Units") */
    double R[9] = {cy * cp,
                   cy * sp * sr - sy * cr,
                   cy * sp * cr + sy * sr,
                   sy * cp,
                   sy * sp * sr + cy * cr,
                   sy * sp * cr - cy * sr,
                   -sp,
                   cp * sr,
                   cp * cr};
    for (int i = 0; i < 3; i++) {
        for (int k = 0; k < 3; k++)
            T[4 * i + k] = R[3 * i + k];
        T[4 * i + 3] = (double)pos[i] / Q16;
    }
    T[12] = T[13] = T[14] = 0.0;
    T[15] = 1.0;
}

static void current_target_rad(bk_rt_t *rt, double q[BK_ARM_JOINTS])
{
    bk_osal_mutex_lock(&rt->lock);
    for (int j = 0; j < BK_ARM_JOINTS; j++)
        q[j] = q16_to_rad(rt->q_target[j]);
    bk_osal_mutex_unlock(&rt->lock);
}

/* Refuse a motion command: NAK, and while ARMED latch INVALID_COMMAND (drives off). */
static void refuse_motion(bk_rt_t *rt, const bk_frame_t *f, uint8_t reason, int32_t detail)
{
    reply_nak(rt, f, reason, (uint32_t)detail);
    if (reason == BK_NAK_OUT_OF_RANGE) {
        bk_osal_mutex_lock(&rt->lock);
        if (rt->sup.state == BK_STATE_ARMED &&
            bk_sup_raise(&rt->sup, BK_FAULT_INVALID_COMMAND, 255, detail)) {
            traj_cancel(rt);
            send_fault(rt);
        }
        bk_osal_mutex_unlock(&rt->lock);
    }
}

static int armed(bk_rt_t *rt)
{
    bk_osal_mutex_lock(&rt->lock);
    int a = rt->sup.state == BK_STATE_ARMED;
    bk_osal_mutex_unlock(&rt->lock);
    return a;
}

/* Claim the spare trajectory slot (NULL if a new one is already waiting). */
static bk_rt_traj_t *traj_claim(bk_rt_t *rt)
{
    bk_osal_mutex_lock(&rt->lock);
    bk_rt_traj_t *tr = rt->traj_pending || rt->home.active ? NULL : &rt->traj[rt->traj_active ^ 1];
    bk_osal_mutex_unlock(&rt->lock);
    return tr;
}

static void traj_commit(bk_rt_t *rt)
{
    bk_osal_mutex_lock(&rt->lock);
    rt->traj_pending = 1;
    bk_osal_mutex_unlock(&rt->lock);
}

static int plan_move(bk_rt_t *rt, bk_traj_joint *plan, const double q0[BK_ARM_JOINTS],
                     const double q1[BK_ARM_JOINTS], uint32_t duration_ms)
{
    double ts = (double)rt->cfg.tick_ns * 1e-9;
    int rc = bk_traj_joint_plan(plan, q0, q1, arm_vmax, arm_amax, ts, BK_TRAJ_SYNC_PHASE);
    if (rc < 0 || duration_ms == 0)
        return rc;
    double want = duration_ms * 1e-3;
    if (want + ts < plan->T)
        return BK_TRAJ_ELIMIT; /* faster than the motors allow */
    /* Time-scale the profile: velocities / s, accelerations / s^2 stretch it to `want`. */
    double s = want / (plan->T > 0 ? plan->T : want), v[BK_ARM_JOINTS], a[BK_ARM_JOINTS];
    for (int j = 0; j < BK_ARM_JOINTS; j++) {
        v[j] = arm_vmax[j] / s;
        a[j] = arm_amax[j] / (s * s);
    }
    return bk_traj_joint_plan(plan, q0, q1, v, a, ts, BK_TRAJ_SYNC_PHASE);
}

static int in_limits(bk_rt_t *rt, const int32_t q[BK_ARM_JOINTS])
{
    const bk_table_t *t = &rt->tables[rt->active];
    for (int j = 0; j < BK_ARM_JOINTS; j++)
        if (q[j] < t->limits[j].pos_min || q[j] > t->limits[j].pos_max)
            return j + 1;
    return 0;
}

static void cmd_target_joint(bk_rt_t *rt, const bk_frame_t *f)
{
    bk_msg_target_joint_t m;
    bk_msg_target_joint_unpack(&m, f->body, f->body_len);
    if (!armed(rt))
        return reply_nak(rt, f, BK_NAK_BAD_STATE, 0);
    int bad = in_limits(rt, m.q);
    if (bad)
        return refuse_motion(rt, f, BK_NAK_OUT_OF_RANGE, bad - 1);
    bk_osal_mutex_lock(&rt->lock);
    if (rt->home.active) { /* homing sweeps the targets itself */
        bk_osal_mutex_unlock(&rt->lock);
        return reply_nak(rt, f, BK_NAK_BUSY, 0);
    }
    traj_cancel(rt);
    memcpy(rt->q_target, m.q, sizeof rt->q_target);
    bk_osal_mutex_unlock(&rt->lock);
    reply_ack(rt, f);
}

static void cmd_target_pose(bk_rt_t *rt, const bk_frame_t *f)
{
    bk_msg_target_pose_t m;
    double T[16], q0[BK_ARM_JOINTS], q1[BK_ARM_JOINTS];
    bk_msg_target_pose_unpack(&m, f->body, f->body_len);
    if (!armed(rt))
        return reply_nak(rt, f, BK_NAK_BAD_STATE, 0);
    pose_from(m.pos, m.rpy, T);
    current_target_rad(rt, q0);
    if (m.branch == 0) {
        int rc = bk_ik_nearest(T, q0, q1);
        if (rc != BK_OK)
            return refuse_motion(rt, f, BK_NAK_OUT_OF_RANGE, rc);
    } else {
        double sols[BK_IK_MAX_SOLS][6];
        int n = bk_ik(T, q0, sols, BK_IK_MAX_SOLS);
        if (n < (int)m.branch)
            return refuse_motion(rt, f, BK_NAK_OUT_OF_RANGE, n < 0 ? n : 0);
        memcpy(q1, sols[m.branch - 1], sizeof q1);
    }
    int32_t q1q[BK_ARM_JOINTS];
    for (int j = 0; j < BK_ARM_JOINTS; j++)
        q1q[j] = rad_to_q16(q1[j]);
    int bad = in_limits(rt, q1q);
    if (bad)
        return refuse_motion(rt, f, BK_NAK_OUT_OF_RANGE, bad - 1);
    bk_rt_traj_t *tr = traj_claim(rt);
    if (!tr)
        return reply_nak(rt, f, BK_NAK_BUSY, 0);
    if (plan_move(rt, &tr->move, q0, q1, 0) < 0)
        return refuse_motion(rt, f, BK_NAK_OUT_OF_RANGE, 0);
    tr->kind = BK_TRAJ_MOVE;
    traj_commit(rt);
    reply_ack(rt, f);
}

static void cmd_traj_joint_move(bk_rt_t *rt, const bk_frame_t *f)
{
    bk_msg_traj_joint_move_t m;
    double q0[BK_ARM_JOINTS], q1[BK_ARM_JOINTS];
    bk_msg_traj_joint_move_unpack(&m, f->body, f->body_len);
    if (!armed(rt))
        return reply_nak(rt, f, BK_NAK_BAD_STATE, 0);
    int bad = in_limits(rt, m.q_goal);
    if (bad)
        return refuse_motion(rt, f, BK_NAK_OUT_OF_RANGE, bad - 1);
    bk_rt_traj_t *tr = traj_claim(rt);
    if (!tr)
        return reply_nak(rt, f, BK_NAK_BUSY, 0);
    current_target_rad(rt, q0);
    for (int j = 0; j < BK_ARM_JOINTS; j++)
        q1[j] = q16_to_rad(m.q_goal[j]);
    int rc = plan_move(rt, &tr->move, q0, q1, m.duration_ms);
    if (rc < 0)
        return refuse_motion(rt, f, BK_NAK_OUT_OF_RANGE, rc);
    tr->kind = BK_TRAJ_MOVE;
    traj_commit(rt);
    reply_ack(rt, f);
}

static void cmd_traj_circle(bk_rt_t *rt, const bk_frame_t *f)
{
    bk_msg_traj_circle_t m;
    double q0[BK_ARM_JOINTS], T0[16];
    bk_msg_traj_circle_unpack(&m, f->body, f->body_len);
    if (!armed(rt))
        return reply_nak(rt, f, BK_NAK_BAD_STATE, 0);
    if (m.turns == 0)
        return reply_nak(rt, f, BK_NAK_UNSUPPORTED, 0); /* endless circles: not in this firmware */
    bk_rt_traj_t *tr = traj_claim(rt);
    if (!tr)
        return reply_nak(rt, f, BK_NAK_BUSY, 0);

    bk_circle_spec spec;
    memset(&spec, 0, sizeof spec);
    for (int i = 0; i < 3; i++)
        spec.centre[i] = (double)m.centre[i] / Q16;
    spec.radius = (double)m.radius / Q16;
    spec.normal[m.plane == BK_PLANE_XY ? 2 : m.plane == BK_PLANE_YZ ? 0 : 1] = 1.0;
    spec.period = m.period_ms * 1e-3;
    /* Tangential ramp: reach the cruise speed in 0.5 s (or a quarter period if shorter). */
    double ramp = spec.period / 4 < 0.5 ? spec.period / 4 : 0.5;
    spec.accel = (2.0 * 3.14159265358979323846 * spec.radius / spec.period) / ramp;
    spec.turns = m.turns;
    pose_from(m.centre, m.rpy, T0);
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < 3; k++)
            spec.R[3 * i + k] = T0[4 * i + k];
    spec.ts = (double)rt->cfg.tick_ns * 1e-9;
    int rc = bk_path_circle_init(&tr->path, &spec);
    if (rc < 0)
        return refuse_motion(rt, f, BK_NAK_OUT_OF_RANGE, rc);

    /* Approach: a joint move from the current target to the IK of the circle's start. */
    current_target_rad(rt, q0);
    if (bk_path_eval(&tr->path, 0.0, T0) < 0 || bk_ik_nearest(T0, q0, tr->seed) != BK_OK)
        return refuse_motion(rt, f, BK_NAK_OUT_OF_RANGE, BK_TRAJ_EIK);
    int32_t sq[BK_ARM_JOINTS];
    for (int j = 0; j < BK_ARM_JOINTS; j++)
        sq[j] = rad_to_q16(tr->seed[j]);
    if (in_limits(rt, sq))
        return refuse_motion(rt, f, BK_NAK_OUT_OF_RANGE, BK_TRAJ_EIK);
    int64_t err_index = -1;
    int err_joint = -1;
    rc = bk_path_ik_check(&tr->path, tr->seed, arm_vmax, arm_amax, 0.0, &err_index, &err_joint);
    if (rc < 0)
        return refuse_motion(rt, f, BK_NAK_OUT_OF_RANGE, (int32_t)err_index);
    if (plan_move(rt, &tr->move, q0, tr->seed, 0) < 0)
        return refuse_motion(rt, f, BK_NAK_OUT_OF_RANGE, 0);
    tr->kind = BK_TRAJ_PATH;
    tr->phase = 0;
    traj_commit(rt);
    reply_ack(rt, f);
}

static void cmd_table(bk_rt_t *rt, const bk_frame_t *f)
{
    if (f->type == BK_MSG_TABLE_BEGIN) {
        bk_msg_table_begin_t m;
        bk_msg_table_begin_unpack(&m, f->body, f->body_len);
        rt->dl_open = 0;
        if (m.schema_version != BK_TABLE_VERSION)
            return reply_nak(rt, f, BK_NAK_TABLE_VERSION, BK_TABLE_VERSION);
        if (m.total_len > sizeof rt->dl_buf)
            return reply_nak(rt, f, BK_NAK_TABLE_SIZE, (uint32_t)sizeof rt->dl_buf);
        rt->dl_open = 1;
        rt->dl_total = m.total_len;
        rt->dl_crc = m.crc32;
        rt->dl_received = 0;
        rt->dl_last_offset = UINT32_MAX;
        rt->dl_last_len = 0;
        return reply_ack(rt, f);
    }
    if (f->type == BK_MSG_TABLE_ABORT) {
        rt->dl_open = 0;
        return reply_ack(rt, f);
    }
    if (!rt->dl_open)
        return reply_nak(rt, f, BK_NAK_TABLE_NO_BEGIN, 0);
    if (f->type == BK_MSG_TABLE_CHUNK) {
        uint32_t off = (uint32_t)bk_get_le(f->body, 4);
        uint32_t n = (uint32_t)f->body_len - 4u;
        if (off == rt->dl_last_offset && n == rt->dl_last_len)
            return reply_ack(rt, f); /* a retry */
        if (off != rt->dl_received)
            return reply_nak(rt, f, BK_NAK_TABLE_OFFSET, rt->dl_received);
        if (n > rt->dl_total - rt->dl_received)
            return reply_nak(rt, f, BK_NAK_TABLE_SIZE, rt->dl_total);
        memcpy(rt->dl_buf + off, f->body + 4, n);
        rt->dl_received += n;
        rt->dl_last_offset = off;
        rt->dl_last_len = n;
        return reply_ack(rt, f);
    }
    /* commit */
    bk_msg_table_commit_t m;
    bk_msg_table_commit_unpack(&m, f->body, f->body_len);
    rt->dl_open = 0; /* one commit per download, whatever its outcome */
    /* detail: TABLE_SIZE the bytes received, TABLE_CRC the CRC-32 of what was received */
    if (m.total_len != rt->dl_total || rt->dl_received != rt->dl_total)
        return reply_nak(rt, f, BK_NAK_TABLE_SIZE, rt->dl_received);
    uint32_t got = bk_crc32(0, rt->dl_buf, rt->dl_total);
    if (m.crc32 != rt->dl_crc || got != rt->dl_crc)
        return reply_nak(rt, f, BK_NAK_TABLE_CRC, got);

    bk_osal_mutex_lock(&rt->lock);
    int busy = rt->swap_pending, may = bk_sup_may_swap_tables(&rt->sup);
    bk_osal_mutex_unlock(&rt->lock);
    if (busy)
        return reply_nak(rt, f, BK_NAK_BUSY, 0);
    if (!may)
        return reply_nak(rt, f, BK_NAK_BAD_STATE, rt->sup.state);

    /* The staging slot is not read by the control task until swap_pending is set. */
    bk_table_t *staging = &rt->tables[rt->active ^ 1];
    int32_t bad_joint = -1;
    bk_table_status_t st = bk_table_parse(rt->dl_buf, rt->dl_total, staging, &bad_joint);
    if (st != BK_TABLE_OK)
        return reply_nak(rt, f, BK_NAK_TABLE_INVALID,
                         (uint32_t)st | ((uint32_t)(uint8_t)bad_joint << 8));
    if (staging->ts_ns != rt->cfg.tick_ns) /* not joint-specific: joint byte 0xFF, as above */
        return reply_nak(rt, f, BK_NAK_TABLE_INVALID, (uint32_t)BK_TABLE_E_BAD_TS | (0xFFu << 8));
    bk_osal_mutex_lock(&rt->lock);
    if (!bk_sup_may_swap_tables(&rt->sup)) {
        bk_osal_mutex_unlock(&rt->lock);
        return reply_nak(rt, f, BK_NAK_BAD_STATE, rt->sup.state);
    }
    rt->staged_crc = image_crc(rt->dl_buf, rt->dl_total);
    rt->staged_len = rt->dl_total;
    rt->swap_pending = 1;
    bk_osal_mutex_unlock(&rt->lock);
    reply_ack(rt, f);
}

static int param_info(uint32_t id, int *access, int32_t *lo, int32_t *hi, int *disarmed_only)
{
#define X(pid, NAME, acc, l, h, def, dis) \
    if (id == (pid)) {                    \
        *access = (acc);                  \
        *lo = (l);                        \
        *hi = (h);                        \
        *disarmed_only = (dis);           \
        return 1;                         \
    }
    BK_PARAM_LIST(X)
#undef X
    return 0;
}

static int32_t param_live(bk_rt_t *rt, uint32_t id)
{
    switch (id) {
        case BK_PARAM_FW_VERSION: return (int32_t)BK_FW_VERSION;
        case BK_PARAM_TICK_PERIOD_NS: return (int32_t)rt->cfg.tick_ns;
        case BK_PARAM_STATE: return rt->sup.state;
        case BK_PARAM_FAULT: return rt->sup.fault.code;
        case BK_PARAM_TABLE_KIND: return (int32_t)rt->tables[rt->active].kind;
        case BK_PARAM_TABLE_CRC: return (int32_t)rt->active_crc;
        case BK_PARAM_TABLE_LEN: return (int32_t)rt->active_len;
        case BK_PARAM_TABLE_SWAPS: return (int32_t)(rt->swaps & 0x7FFFFFFFu);
        case BK_PARAM_HOST_DROPPED: return (int32_t)rt->host_dropped;
        case BK_PARAM_PLANT_DROPPED: return (int32_t)rt->plant_dropped;
        default: {
            int32_t v; /* the platform's own (OS_TICKS, CPU_SCTLR, PEEK_DATA, …): the port's */
            if (bk_port_param(id, rt->params_rw, &v))
                return v;
            return id < (uint32_t)NPARAMS ? rt->params_rw[id] : 0;
        }
    }
}

static void cmd_param(bk_rt_t *rt, const bk_frame_t *f)
{
    uint32_t id = (uint32_t)bk_get_le(f->body, 2);
    int access, dis;
    int32_t lo, hi;
    if (!param_info(id, &access, &lo, &hi, &dis))
        return reply_nak(rt, f, BK_NAK_UNKNOWN_PARAM, id);
    bk_osal_mutex_lock(&rt->lock);
    uint8_t nak = BK_NAK_NONE;
    if (f->type == BK_MSG_SET_PARAM) {
        int32_t v = (int32_t)bk_get_sle(f->body + 4, 4);
        if (access != BK_PARAM_RW)
            nak = BK_NAK_READ_ONLY;
        else if (v < lo || v > hi)
            nak = BK_NAK_OUT_OF_RANGE;
        else if (dis && rt->sup.state != BK_STATE_DISARMED)
            nak = BK_NAK_BAD_STATE;
        else {
            rt->params_rw[id] = v;
            if (dis) {
                sup_configure(rt);
                if (id == BK_PARAM_WDOG_TIMEOUT_TICKS)
                    configure_io(rt);
            }
        }
    }
    /* PEEK_DATA loads from an arbitrary address, which may abort: never while the arm moves */
    if (id == BK_PARAM_PEEK_DATA && rt->sup.state != BK_STATE_DISARMED)
        nak = BK_NAK_BAD_STATE;
    bk_msg_param_value_t pv = {
        .param_id = (uint16_t)id, .reserved0 = 0, .value = nak ? 0 : param_live(rt, id)};
    bk_osal_mutex_unlock(&rt->lock);
    if (nak)
        return reply_nak(rt, f, nak, id);
    uint8_t body[8];
    send(rt, BK_MSG_PARAM_VALUE, BK_FLAG_REPLY, f->seq, body, bk_msg_param_value_pack(&pv, body));
}

static void cmd_state(bk_rt_t *rt, const bk_frame_t *f)
{
    uint8_t missing = 0, nak;
    bk_osal_mutex_lock(&rt->lock);
    if (f->type == BK_MSG_ARM) {
        nak = rt->swap_pending ? BK_NAK_BUSY : bk_sup_arm(&rt->sup, &missing);
    } else if (f->type == BK_MSG_DISARM) {
        nak = bk_sup_disarm(&rt->sup);
        traj_cancel(rt);
    } else {
        nak = bk_sup_clear_fault(&rt->sup);
    }
    bk_osal_mutex_unlock(&rt->lock);
    if (nak)
        return reply_nak(rt, f, nak, missing);
    reply_ack(rt, f);
}

static size_t hello_body(const bk_rt_t *rt, uint8_t *body)
{
    bk_msg_hello_t h = {.proto_version = BK_PROTO_VERSION,
                        .role = BK_ROLE_FIRMWARE,
                        .sw_version = BK_FW_VERSION,
                        .capabilities = BK_CAP_HIL | BK_CAP_TABLES | BK_CAP_CARTESIAN |
                                        BK_CAP_TRAJECTORY | BK_CAP_TELEMETRY | BK_CAP_PARAMS,
                        .tick_hz = 1000000000u / rt->cfg.tick_ns,
                        .max_body = BK_PROTO_MAX_BODY};
    return bk_msg_hello_pack(&h, body);
}

size_t bk_rt_hello_wire(bk_rt_t *rt, uint8_t *wire, size_t cap)
{
    uint8_t body[BK_MSG_HELLO_MAX_LEN];
    size_t n = hello_body(rt, body);
    bk_osal_mutex_lock(&rt->lock);
    uint16_t seq = next_seq(rt);
    bk_osal_mutex_unlock(&rt->lock);
    return bk_frame_encode(BK_MSG_HELLO, 0, seq, body, n, wire, cap);
}

void bk_rt_host_bytes(bk_rt_t *rt, bk_decoder_t *dec, const uint8_t *data, size_t n)
{
    size_t off = 0;
    while (off < n) {
        bk_frame_t f;
        bk_rx_t v;
        off += bk_decoder_feed(dec, data + off, n - off, &f, &v);
        if (v == BK_RX_FRAME) {
            bk_rt_host_frame(rt, &f);
        } else if (v != BK_RX_NONE) {
            bk_osal_mutex_lock(&rt->lock);
            rt->host_dropped++;
            bk_osal_mutex_unlock(&rt->lock);
        }
    }
}

void bk_rt_host_frame(bk_rt_t *rt, const bk_frame_t *f)
{
    bk_osal_mutex_lock(&rt->cmd_lock);
    bk_osal_mutex_lock(&rt->lock);
    rt->host_fresh = 1;
    bk_osal_mutex_unlock(&rt->lock);

    uint32_t field = 0;
    uint8_t why = bk_msg_validate(f->type, f->body, f->body_len, &field);
    if (f->flags & BK_FLAG_REPLY) {
        /* answers to our own frames (e.g. the host's HELLO reply): nothing to do */
    } else if (why != BK_NAK_NONE) {
        reply_nak(rt, f, why, field);
    } else {
        switch (f->type) {
            case BK_MSG_HELLO: {
                uint16_t peer = (uint16_t)bk_get_le(f->body, 2);
                if (peer != BK_PROTO_VERSION) {
                    reply_nak(rt, f, BK_NAK_UNSUPPORTED, BK_PROTO_VERSION);
                    break;
                }
                uint8_t body[BK_MSG_HELLO_MAX_LEN];
                send(rt, BK_MSG_HELLO, BK_FLAG_REPLY, f->seq, body, hello_body(rt, body));
                break;
            }
            case BK_MSG_PING:
                send(rt, BK_MSG_PONG, BK_FLAG_REPLY, f->seq, f->body, f->body_len);
                break;
            case BK_MSG_ARM:
            case BK_MSG_DISARM:
            case BK_MSG_CLEAR_FAULT: cmd_state(rt, f); break;
            case BK_MSG_GET_PARAM:
            case BK_MSG_SET_PARAM: cmd_param(rt, f); break;
            case BK_MSG_TARGET_JOINT: cmd_target_joint(rt, f); break;
            case BK_MSG_TARGET_POSE: cmd_target_pose(rt, f); break;
            case BK_MSG_TRAJ_JOINT_MOVE: cmd_traj_joint_move(rt, f); break;
            case BK_MSG_TRAJ_CIRCLE: cmd_traj_circle(rt, f); break;
            case BK_MSG_TABLE_BEGIN:
            case BK_MSG_TABLE_CHUNK:
            case BK_MSG_TABLE_COMMIT:
            case BK_MSG_TABLE_ABORT: cmd_table(rt, f); break;
            default:
                /* fw→host or plant messages arriving from the host are not commands */
                reply_nak(rt, f, BK_NAK_UNKNOWN_TYPE, f->type);
                break;
        }
    }
    bk_osal_mutex_unlock(&rt->cmd_lock);
}
