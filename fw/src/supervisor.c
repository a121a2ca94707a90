/* Supervisor state machine and loop metrics (contract, fault list and order of checks
 * in beearm/supervisor.h; transitions documented in docs/supervisor.md).
 *
 * Everything is integer: angles in rad Q16.16 compared in 64 bits (a difference of two
 * int32 cannot overflow there), times in ns (u64 clock, u32 durations saturated).  No
 * OS calls: the control task supplies times and sensor status. */
#include "beearm/supervisor.h"

#include <string.h>

#define NO_JOINT 255u

static uint32_t sat_u32(uint64_t v)
{
    return v > UINT32_MAX ? UINT32_MAX : (uint32_t)v;
}

static int32_t sat_i32(uint64_t v)
{
    return v > INT32_MAX ? INT32_MAX : (int32_t)v;
}

void bk_sup_metrics_reset(bk_sup_t *s)
{
    s->exec_sum_ns = 0;
    s->exec_min_ns = UINT32_MAX;
    s->exec_max_ns = 0;
    s->jitter_max_ns = 0;
    s->misses = 0;
    s->metric_ticks = 0;
}

static int config_ok(const bk_sup_config_t *c)
{
    if (c->period_ns == 0 || c->deadline_ns == 0 || c->deadline_ns > c->period_ns)
        return 0;
    if (c->link_timeout_ticks == 0)
        return 0;
    for (int j = 0; j < BK_SUP_JOINTS; j++)
        if (c->following_error_max[j] <= 0 || c->q_min[j] > c->q_max[j])
            return 0;
    return 1;
}

int bk_sup_init(bk_sup_t *s, const bk_sup_config_t *cfg)
{
    memset(s, 0, sizeof *s);
    s->cfg = *cfg;
    s->cfg_ok = (uint8_t)config_ok(cfg);
    s->state = BK_STATE_DISARMED;
    s->fault.code = BK_FAULT_NONE;
    s->fault.joint = NO_JOINT;
    s->last_cleared = s->fault;
    bk_sup_metrics_reset(s);
    return s->cfg_ok ? 0 : -1;
}

int bk_sup_raise(bk_sup_t *s, uint8_t code, uint8_t joint, int32_t detail)
{
    if (code == BK_FAULT_NONE || code >= BK_FAULT_COUNT || s->state == BK_STATE_FAULT)
        return 0;
    s->state = BK_STATE_FAULT;
    s->fault.code = code;
    s->fault.joint = joint;
    s->fault.tick = s->tick;
    s->fault.detail = detail;
    s->arm_pending = 0;
    return 1;
}

static int lowest_bit(uint8_t mask)
{
    for (int j = 0; j < 8; j++)
        if (mask & (1u << j))
            return j;
    return -1;
}

static int in_limits(const bk_sup_t *s, const int32_t *q, int *joint)
{
    for (int j = 0; j < BK_SUP_JOINTS; j++) {
        if (q[j] < s->cfg.q_min[j] || q[j] > s->cfg.q_max[j]) {
            *joint = j;
            return 0;
        }
    }
    return 1;
}

static unsigned popcount32(uint32_t v)
{
    unsigned n = 0;
    for (; v; v &= v - 1u)
        n++;
    return n;
}

/* Stuck-phase detector bookkeeping, once per fresh snapshot (supervisor.h, ENCODER):
 * a joint's window grows while the drive pushes (|duty| >= BK_SUP_ENC_DUTY) and no two
 * successive edges went the same way (SAME_DIR 0); a count leaving the window's
 * one-count range starts a new window there. */
static void enc_track(bk_sup_t *s, const bk_sup_inputs_t *in)
{
    for (int j = 0; j < BK_SUP_JOINTS; j++) {
        int32_t c = in->enc_count[j];
        uint32_t changed = s->enc_have && c != s->enc_last[j];
        s->enc_changed[j] = (s->enc_changed[j] << 1) | changed;
        s->enc_last[j] = c;
        int64_t d = in->duty_prev[j];
        int64_t e = (int64_t)in->q_target[j] - (int64_t)in->q_measured[j];
        int64_t ae = e < 0 ? -e : e;
        int32_t ae32 = ae > INT32_MAX ? INT32_MAX : (int32_t)ae;
        int push = (d < 0 ? -d : d) >= BK_SUP_ENC_DUTY && !(in->same_dir_mask & (1u << j));
        int32_t lo = c < s->enc_lo[j] ? c : s->enc_lo[j];
        int32_t hi = c > s->enc_hi[j] ? c : s->enc_hi[j];
        if (!push) {
            s->enc_run[j] = 0;
        } else if (s->enc_run[j] == 0 || (int64_t)hi - lo > 1) {
            s->enc_run[j] = 1; /* a new window from here; its changes count from here */
            s->enc_lo[j] = s->enc_hi[j] = c;
            s->enc_changed[j] = 0;
            s->enc_e0[j] = ae32;
            s->enc_grow[j] = 0;
        } else {
            s->enc_grow[j] = (int32_t)((int64_t)ae32 - s->enc_e0[j]);
            s->enc_lo[j] = lo;
            s->enc_hi[j] = hi;
            if (s->enc_run[j] < UINT8_MAX)
                s->enc_run[j]++;
        }
    }
    s->enc_have = 1;
}

static int enc_stuck(const bk_sup_t *s, int j)
{
    uint32_t window = BK_SUP_ENC_TICKS >= 32u ? UINT32_MAX : (1u << BK_SUP_ENC_TICKS) - 1u;
    return s->enc_run[j] >= BK_SUP_ENC_TICKS &&
           popcount32(s->enc_changed[j] & window) >= BK_SUP_ENC_CHANGES &&
           s->enc_grow[j] >= BK_SUP_ENC_ERR; /* the target runs away from a stuck measurement */
}

/* The sensor-side checks, in the documented order; returns 1 if one latched. */
static int check_faults(bk_sup_t *s, const bk_sup_inputs_t *in)
{
    if (in->watchdog_bitten)
        return bk_sup_raise(s, BK_FAULT_WATCHDOG_BITE, NO_JOINT, 0);
    if (in->qerr_mask & 0x3Fu) {
        int j = lowest_bit(in->qerr_mask);
        return bk_sup_raise(s, BK_FAULT_QUADRATURE, (uint8_t)j, in->qerr_mask);
    }
    if (s->ticks_since_plant > s->cfg.link_timeout_ticks)
        return bk_sup_raise(s, BK_FAULT_LINK_LOSS, NO_JOINT, sat_i32(s->ticks_since_plant));
    if (s->cfg.host_timeout_ticks && s->ticks_since_host > s->cfg.host_timeout_ticks)
        return bk_sup_raise(s, BK_FAULT_LINK_LOSS, NO_JOINT, -sat_i32(s->ticks_since_host));
    int j;
    if (!in_limits(s, in->q_measured, &j))
        return bk_sup_raise(s, BK_FAULT_JOINT_LIMIT, (uint8_t)j, in->q_measured[j]);
    for (j = 0; j < BK_SUP_JOINTS; j++) {
        int64_t e = (int64_t)in->q_target[j] - (int64_t)in->q_measured[j];
        int64_t ae = e < 0 ? -e : e;
        if (ae > s->cfg.following_error_max[j]) {
            int32_t detail = e > INT32_MAX ? INT32_MAX : e < INT32_MIN ? INT32_MIN : (int32_t)e;
            return bk_sup_raise(s, BK_FAULT_FOLLOWING_ERROR, (uint8_t)j, detail);
        }
    }
    for (j = 0; j < BK_SUP_JOINTS; j++)
        if (enc_stuck(s, j))
            return bk_sup_raise(s, BK_FAULT_ENCODER, (uint8_t)j, in->duty_prev[j]);
    return 0;
}

void bk_sup_tick_begin(bk_sup_t *s, const bk_sup_inputs_t *in, bk_sup_out_t *out)
{
    memset(out, 0, sizeof *out);
    s->tick = in->tick; /* the caller's (FPGA) tick number, not a count of our own */
    s->in_tick = 1;
    s->last = *in;

    /* Liveness counters: a fresh sample resets, silence counts up (saturating). */
    if (in->plant_fresh) {
        s->ticks_since_plant = 0;
        s->plant_seen = 1;
        enc_track(s, in);
    } else if (s->ticks_since_plant < UINT32_MAX) {
        s->ticks_since_plant++;
    }
    if (in->host_fresh)
        s->ticks_since_host = 0;
    else if (s->ticks_since_host < UINT32_MAX)
        s->ticks_since_host++;

    /* Start jitter; a start later than one whole period means a tick was skipped. */
    uint64_t d = in->t_start_ns >= in->t_sched_ns ? in->t_start_ns - in->t_sched_ns
                                                  : in->t_sched_ns - in->t_start_ns;
    uint32_t jit = sat_u32(d);
    if (jit > s->jitter_max_ns)
        s->jitter_max_ns = jit;
    s->tick_late = in->t_start_ns > in->t_sched_ns && d > s->cfg.period_ns;

    if (s->state == BK_STATE_ARMED)
        out->fault_now = (uint8_t)check_faults(s, in);

    out->drive = s->state == BK_STATE_ARMED;
    out->just_armed = (uint8_t)(s->arm_pending && out->drive);
    s->arm_pending = 0;
    out->watchdog_rearm = s->rearm_pending;
    s->rearm_pending = 0;
}

int bk_sup_tick_end(bk_sup_t *s, uint32_t exec_ns)
{
    if (!s->in_tick) /* end without begin: the loop is not running as it should */
        return 0;
    s->in_tick = 0;

    s->metric_ticks++;
    s->exec_sum_ns += exec_ns;
    if (exec_ns < s->exec_min_ns)
        s->exec_min_ns = exec_ns;
    if (exec_ns > s->exec_max_ns)
        s->exec_max_ns = exec_ns;

    int missed = exec_ns > s->cfg.deadline_ns || s->tick_late;
    if (missed) {
        s->misses++;
        if (s->consecutive_misses < UINT16_MAX)
            s->consecutive_misses++;
        if (s->state == BK_STATE_ARMED && s->consecutive_misses > s->cfg.max_consecutive_misses)
            bk_sup_raise(s, BK_FAULT_DEADLINE_MISS, NO_JOINT, sat_i32(exec_ns));
    } else {
        s->consecutive_misses = 0;
    }
    return !missed && s->state != BK_STATE_FAULT;
}

uint8_t bk_sup_arm(bk_sup_t *s, uint8_t *missing)
{
    uint8_t need = 0;
    if (missing)
        *missing = 0;
    if (s->state == BK_STATE_FAULT)
        return BK_NAK_FAULT_ACTIVE;
    if (s->state == BK_STATE_ARMED)
        return BK_NAK_NONE; /* idempotent */
    const bk_sup_inputs_t *in = &s->last;
    int j;
    if (!s->cfg_ok)
        need |= BK_SUP_NEED_CONFIG;
    if (!in->tables_valid)
        need |= BK_SUP_NEED_TABLES;
    if (!s->plant_seen || s->ticks_since_plant > s->cfg.link_timeout_ticks)
        need |= BK_SUP_NEED_PLANT;
    if (!in->watchdog_configured || in->watchdog_bitten)
        need |= BK_SUP_NEED_WATCHDOG;
    if (in->qerr_mask & 0x3Fu)
        need |= BK_SUP_NEED_ENCODERS;
    if (!s->plant_seen || !in_limits(s, in->q_measured, &j))
        need |= BK_SUP_NEED_IN_LIMITS;
    if (missing)
        *missing = need;
    if (need)
        return BK_NAK_NOT_READY;
    s->state = BK_STATE_ARMED;
    s->arm_pending = 1;
    s->consecutive_misses = 0;
    s->ticks_since_host = 0;
    return BK_NAK_NONE;
}

uint8_t bk_sup_disarm(bk_sup_t *s)
{
    if (s->state == BK_STATE_ARMED)
        s->state = BK_STATE_DISARMED;
    s->arm_pending = 0;
    return BK_NAK_NONE; /* in FAULT the outputs are already off; the fault stays latched */
}

uint8_t bk_sup_clear_fault(bk_sup_t *s)
{
    if (s->state != BK_STATE_FAULT)
        return BK_NAK_NONE;
    s->last_cleared = s->fault;
    s->fault.code = BK_FAULT_NONE;
    s->fault.joint = NO_JOINT;
    s->fault.detail = 0;
    s->state = BK_STATE_DISARMED;
    s->consecutive_misses = 0;
    s->rearm_pending = 1;
    return BK_NAK_NONE;
}

int bk_sup_may_swap_tables(const bk_sup_t *s)
{
    return s->state == BK_STATE_DISARMED && !s->in_tick;
}

void bk_sup_metrics(const bk_sup_t *s, bk_sup_metrics_t *m)
{
    m->ticks = s->metric_ticks;
    m->exec_min_ns = s->metric_ticks ? s->exec_min_ns : 0;
    m->exec_max_ns = s->exec_max_ns;
    m->exec_mean_ns = s->metric_ticks ? sat_u32(s->exec_sum_ns / s->metric_ticks) : 0;
    m->jitter_max_ns = s->jitter_max_ns;
    m->deadline_misses = s->misses;
}

void bk_sup_fill_telemetry(const bk_sup_t *s, bk_msg_telemetry_t *t)
{
    bk_sup_metrics_t m;
    bk_sup_metrics(s, &m);
    t->tick = s->tick;
    t->state = s->state;
    t->fault = s->fault.code;
    t->exec_min_ns = m.exec_min_ns;
    t->exec_mean_ns = m.exec_mean_ns;
    t->exec_max_ns = m.exec_max_ns;
    t->jitter_max_ns = m.jitter_max_ns;
    t->deadline_misses = m.deadline_misses;
}

int bk_sup_fault_message(const bk_sup_t *s, bk_msg_fault_t *f)
{
    if (s->state != BK_STATE_FAULT)
        return 0;
    memset(f, 0, sizeof *f);
    f->code = s->fault.code;
    f->joint = s->fault.joint;
    f->tick = s->fault.tick;
    f->detail = s->fault.detail;
    return 1;
}
