/* Unit tests of the supervisor (beearm/supervisor.h): every state transition, every
 * fault with its joint/detail, the arming preconditions one at a time, stickiness,
 * clear + re-arm, watchdog petting and the loop metrics. */
#include <string.h>

#include "beearm/protocol.h"
#include "beearm/supervisor.h"
#include "check.h"

#define PERIOD 1000000u /* 1 kHz */
#define Q(x) ((int32_t)((x)*65536.0))

static bk_sup_config_t cfg(void)
{
    bk_sup_config_t c;
    memset(&c, 0, sizeof c);
    c.period_ns = PERIOD;
    c.deadline_ns = 800000u;
    c.max_consecutive_misses = 2;
    c.link_timeout_ticks = 5;
    c.host_timeout_ticks = 0;
    for (int j = 0; j < BK_SUP_JOINTS; j++) {
        c.following_error_max[j] = Q(0.2);
        c.q_min[j] = Q(-3.0);
        c.q_max[j] = Q(3.0);
    }
    return c;
}

static bk_sup_inputs_t healthy(uint32_t k)
{
    bk_sup_inputs_t in;
    memset(&in, 0, sizeof in);
    in.t_sched_ns = (uint64_t)k * PERIOD;
    in.t_start_ns = in.t_sched_ns + 1000u;
    in.tick = k;
    in.plant_fresh = 1;
    in.host_fresh = 1;
    in.tables_valid = 1;
    in.watchdog_configured = 1;
    for (int j = 0; j < BK_SUP_JOINTS; j++) {
        in.q_target[j] = Q(0.1 * j);
        in.q_measured[j] = Q(0.1 * j) + 100;
    }
    return in;
}

/* One full tick; returns the watchdog-pet verdict, *out gets tick_begin's output. */
static int tick(bk_sup_t *s, const bk_sup_inputs_t *in, uint32_t exec_ns, bk_sup_out_t *out)
{
    bk_sup_out_t o;
    bk_sup_tick_begin(s, in, out ? out : &o);
    return bk_sup_tick_end(s, exec_ns);
}

static void armed(bk_sup_t *s)
{
    bk_sup_config_t c = cfg();
    CHECK_EQ_INT(bk_sup_init(s, &c), 0);
    bk_sup_inputs_t in = healthy(0);
    tick(s, &in, 1000, NULL);
    CHECK_EQ_INT(bk_sup_arm(s, NULL), BK_NAK_NONE);
    CHECK_EQ_INT(s->state, BK_STATE_ARMED);
}

static void test_init_and_config(void)
{
    bk_sup_t s;
    bk_sup_config_t c = cfg();
    CHECK_EQ_INT(bk_sup_init(&s, &c), 0);
    CHECK_EQ_INT(s.state, BK_STATE_DISARMED);
    CHECK_EQ_INT(s.fault.code, BK_FAULT_NONE);
    CHECK(bk_sup_may_swap_tables(&s));
    bk_sup_config_t bad[5];
    for (int i = 0; i < 5; i++)
        bad[i] = cfg();
    bad[0].deadline_ns = PERIOD + 1;
    bad[1].deadline_ns = 0;
    bad[2].link_timeout_ticks = 0;
    bad[3].following_error_max[4] = 0;
    bad[4].q_min[2] = Q(1.0), bad[4].q_max[2] = Q(0.5);
    for (int i = 0; i < 5; i++) {
        CHECK_EQ_INT(bk_sup_init(&s, &bad[i]), -1);
        bk_sup_inputs_t in = healthy(0);
        tick(&s, &in, 1000, NULL);
        uint8_t missing = 0;
        CHECK_EQ_INT(bk_sup_arm(&s, &missing), BK_NAK_NOT_READY);
        CHECK(missing & BK_SUP_NEED_CONFIG);
        CHECK_EQ_INT(s.state, BK_STATE_DISARMED);
    }
}

static void test_arm_preconditions(void)
{
    bk_sup_t s;
    bk_sup_config_t c = cfg();
    uint8_t missing = 0;
    /* No tick yet: plant never seen. */
    bk_sup_init(&s, &c);
    CHECK_EQ_INT(bk_sup_arm(&s, &missing), BK_NAK_NOT_READY);
    CHECK(missing & BK_SUP_NEED_PLANT);

    struct {
        int field;
        uint8_t need;
    } cases[] = {
        {0, BK_SUP_NEED_TABLES},   {1, BK_SUP_NEED_WATCHDOG},  {2, BK_SUP_NEED_WATCHDOG},
        {3, BK_SUP_NEED_ENCODERS}, {4, BK_SUP_NEED_IN_LIMITS}, {5, BK_SUP_NEED_IN_LIMITS},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        bk_sup_init(&s, &c);
        bk_sup_inputs_t in = healthy(0);
        switch (cases[i].field) {
            case 0: in.tables_valid = 0; break;
            case 1: in.watchdog_configured = 0; break;
            case 2: in.watchdog_bitten = 1; break;
            case 3: in.qerr_mask = 0x04; break;
            case 4: in.q_measured[3] = Q(3.5); break;
            default: in.q_measured[0] = Q(-3.01); break;
        }
        tick(&s, &in, 1000, NULL);
        CHECK_EQ_INT(s.state, BK_STATE_DISARMED); /* conditions never fault while disarmed */
        CHECK_EQ_INT(bk_sup_arm(&s, &missing), BK_NAK_NOT_READY);
        CHECK_EQ_INT(missing, cases[i].need);
        CHECK_EQ_INT(s.state, BK_STATE_DISARMED);
    }
    /* Stale plant: more than link_timeout_ticks without a sample. */
    bk_sup_init(&s, &c);
    bk_sup_inputs_t in = healthy(0);
    tick(&s, &in, 1000, NULL);
    in.plant_fresh = 0;
    for (uint32_t k = 1; k <= c.link_timeout_ticks; k++) {
        in = healthy(k), in.plant_fresh = 0;
        tick(&s, &in, 1000, NULL);
    }
    CHECK_EQ_INT(bk_sup_arm(&s, &missing), BK_NAK_NONE); /* exactly at the timeout: live */
    bk_sup_disarm(&s);
    in = healthy(9), in.plant_fresh = 0;
    tick(&s, &in, 1000, NULL);
    CHECK_EQ_INT(bk_sup_arm(&s, &missing), BK_NAK_NOT_READY);
    CHECK_EQ_INT(missing, BK_SUP_NEED_PLANT);
}

static void test_arm_disarm_cycle(void)
{
    bk_sup_t s;
    armed(&s);
    CHECK(!bk_sup_may_swap_tables(&s));
    CHECK_EQ_INT(bk_sup_arm(&s, NULL), BK_NAK_NONE); /* idempotent */
    bk_sup_out_t out;
    bk_sup_inputs_t in = healthy(1);
    CHECK_EQ_INT(tick(&s, &in, 1000, &out), 1);
    CHECK_EQ_INT(out.drive, 1);
    CHECK_EQ_INT(out.just_armed, 1);
    in = healthy(2);
    tick(&s, &in, 1000, &out);
    CHECK_EQ_INT(out.just_armed, 0);
    CHECK_EQ_INT(out.drive, 1);
    CHECK_EQ_INT(bk_sup_disarm(&s), BK_NAK_NONE);
    CHECK_EQ_INT(s.state, BK_STATE_DISARMED);
    in = healthy(3);
    CHECK_EQ_INT(tick(&s, &in, 1000, &out), 1); /* a healthy disarmed loop still pets */
    CHECK_EQ_INT(out.drive, 0);
    CHECK(bk_sup_may_swap_tables(&s));
    CHECK_EQ_INT(bk_sup_disarm(&s), BK_NAK_NONE);
    CHECK_EQ_INT(bk_sup_clear_fault(&s), BK_NAK_NONE); /* no fault: no-op */
    CHECK_EQ_INT(s.state, BK_STATE_DISARMED);
}

/* Arm, run one tick with `in`, expect fault `code` at `joint` with `detail`. */
static void expect_fault(const bk_sup_inputs_t *bad, uint8_t code, uint8_t joint, int32_t detail)
{
    bk_sup_t s;
    armed(&s);
    bk_sup_out_t out;
    int pet = tick(&s, bad, 1000, &out);
    CHECK_EQ_INT(s.state, BK_STATE_FAULT);
    CHECK_EQ_INT(s.fault.code, code);
    CHECK_EQ_INT(s.fault.joint, joint);
    CHECK_EQ_INT(s.fault.detail, detail);
    CHECK_EQ_INT(s.fault.tick, s.tick);
    CHECK_EQ_INT(out.fault_now, 1);
    CHECK_EQ_INT(out.drive, 0);
    CHECK_EQ_INT(pet, 0);
}

static void test_sensor_faults(void)
{
    bk_sup_inputs_t in = healthy(1);
    in.watchdog_bitten = 1;
    expect_fault(&in, BK_FAULT_WATCHDOG_BITE, 255, 0);

    in = healthy(1);
    in.qerr_mask = 0x28; /* joints 3 and 5: lowest reported */
    expect_fault(&in, BK_FAULT_QUADRATURE, 3, 0x28);

    in = healthy(1);
    in.q_measured[4] = Q(3.25);
    in.q_target[4] = Q(3.25);
    expect_fault(&in, BK_FAULT_JOINT_LIMIT, 4, Q(3.25));

    in = healthy(1);
    in.q_target[2] = Q(0.5);
    in.q_measured[2] = Q(0.25);
    expect_fault(&in, BK_FAULT_FOLLOWING_ERROR, 2, Q(0.25));
    in = healthy(1);
    in.q_target[5] = Q(-2.9);
    in.q_measured[5] = Q(2.9); /* difference overflows int32 arithmetic: must not */
    expect_fault(&in, BK_FAULT_FOLLOWING_ERROR, 5, Q(-5.8));

    /* Exactly at the limit is not a fault. */
    bk_sup_t s;
    armed(&s);
    in = healthy(1);
    in.q_target[1] = in.q_measured[1] + Q(0.2);
    in.q_measured[0] = Q(3.0);
    in.q_target[0] = Q(3.0);
    tick(&s, &in, 1000, NULL);
    CHECK_EQ_INT(s.state, BK_STATE_ARMED);

    /* Priority when several hold: watchdog, quadrature, link, limit, following error. */
    in = healthy(1);
    in.qerr_mask = 1;
    in.q_measured[0] = Q(4.0);
    expect_fault(&in, BK_FAULT_QUADRATURE, 0, 1);
}

static void test_link_loss_timing(void)
{
    bk_sup_t s;
    armed(&s);
    bk_sup_config_t c = cfg();
    /* The plant stops: ticks keep coming from the OS timeout with plant_fresh = 0.  The
     * fault latches on the (link_timeout_ticks + 1)-th silent tick, not before. */
    for (uint32_t k = 1; k <= c.link_timeout_ticks + 1; k++) {
        bk_sup_inputs_t in = healthy(k);
        in.plant_fresh = 0;
        bk_sup_out_t out;
        tick(&s, &in, 1000, &out);
        if (k <= c.link_timeout_ticks) {
            CHECK_EQ_INT(s.state, BK_STATE_ARMED);
        } else {
            CHECK_EQ_INT(s.state, BK_STATE_FAULT);
            CHECK_EQ_INT(s.fault.code, BK_FAULT_LINK_LOSS);
            CHECK_EQ_INT(s.fault.detail, (int32_t)k);
            CHECK_EQ_INT(out.drive, 0);
        }
    }
    /* Host link supervision when enabled. */
    c.host_timeout_ticks = 3;
    bk_sup_init(&s, &c);
    bk_sup_inputs_t in = healthy(0);
    tick(&s, &in, 1000, NULL);
    CHECK_EQ_INT(bk_sup_arm(&s, NULL), BK_NAK_NONE);
    for (uint32_t k = 1; k <= 4; k++) {
        in = healthy(k);
        in.host_fresh = 0;
        tick(&s, &in, 1000, NULL);
        CHECK_EQ_INT(s.state, k <= 3 ? BK_STATE_ARMED : BK_STATE_FAULT);
    }
    CHECK_EQ_INT(s.fault.code, BK_FAULT_LINK_LOSS);
    CHECK_EQ_INT(s.fault.detail, -4);
}

static void test_deadline_miss(void)
{
    bk_sup_t s;
    armed(&s);
    bk_sup_inputs_t in;
    /* Two misses in a row are tolerated (max_consecutive_misses = 2); a good tick resets. */
    uint32_t execs[] = {900000, 900000, 1000, 900000, 900000};
    for (unsigned k = 0; k < 5; k++) {
        in = healthy(k + 1);
        int pet = tick(&s, &in, execs[k], NULL);
        CHECK_EQ_INT(pet, execs[k] <= 800000u);
        CHECK_EQ_INT(s.state, BK_STATE_ARMED);
    }
    in = healthy(6);
    CHECK_EQ_INT(tick(&s, &in, 850000, NULL), 0);
    CHECK_EQ_INT(s.state, BK_STATE_FAULT);
    CHECK_EQ_INT(s.fault.code, BK_FAULT_DEADLINE_MISS);
    CHECK_EQ_INT(s.fault.detail, 850000);
    bk_sup_metrics_t m;
    bk_sup_metrics(&s, &m);
    CHECK_EQ_INT(m.deadline_misses, 5);

    /* A tick that starts more than one period late counts as a miss too. */
    bk_sup_config_t c = cfg();
    c.max_consecutive_misses = 0;
    bk_sup_init(&s, &c);
    in = healthy(0);
    tick(&s, &in, 1000, NULL);
    bk_sup_arm(&s, NULL);
    in = healthy(1);
    in.t_start_ns = in.t_sched_ns + PERIOD; /* exactly one period late: still on time */
    CHECK_EQ_INT(tick(&s, &in, 1000, NULL), 1);
    CHECK_EQ_INT(s.state, BK_STATE_ARMED);
    in = healthy(2);
    in.t_start_ns = in.t_sched_ns + PERIOD + 1;
    CHECK_EQ_INT(tick(&s, &in, 1000, NULL), 0);
    CHECK_EQ_INT(s.state, BK_STATE_FAULT);
    CHECK_EQ_INT(s.fault.code, BK_FAULT_DEADLINE_MISS);

    /* Misses while disarmed are counted but never fault. */
    bk_sup_init(&s, &c);
    in = healthy(0);
    CHECK_EQ_INT(tick(&s, &in, 999999, NULL), 0);
    CHECK_EQ_INT(s.state, BK_STATE_DISARMED);
}

static void test_sticky_clear_rearm(void)
{
    bk_sup_t s;
    armed(&s);
    CHECK_EQ_INT(bk_sup_raise(&s, BK_FAULT_INVALID_COMMAND, 255, 42), 1);
    CHECK_EQ_INT(s.state, BK_STATE_FAULT);
    CHECK_EQ_INT(s.fault.code, BK_FAULT_INVALID_COMMAND);
    /* First fault wins; no code can be raised twice; junk codes are ignored. */
    CHECK_EQ_INT(bk_sup_raise(&s, BK_FAULT_LINK_LOSS, 255, 1), 0);
    CHECK_EQ_INT(s.fault.code, BK_FAULT_INVALID_COMMAND);
    CHECK_EQ_INT(s.fault.detail, 42);
    /* While faulted: outputs off, watchdog not petted, arm refused, disarm keeps FAULT. */
    bk_sup_out_t out;
    bk_sup_inputs_t in = healthy(1);
    CHECK_EQ_INT(tick(&s, &in, 1000, &out), 0);
    CHECK_EQ_INT(out.drive, 0);
    CHECK_EQ_INT(out.fault_now, 0);
    CHECK_EQ_INT(bk_sup_arm(&s, NULL), BK_NAK_FAULT_ACTIVE);
    CHECK_EQ_INT(bk_sup_disarm(&s), BK_NAK_NONE);
    CHECK_EQ_INT(s.state, BK_STATE_FAULT);
    CHECK(!bk_sup_may_swap_tables(&s));
    /* Clear: → DISARMED, watchdog re-arm requested once, still needs an explicit arm. */
    CHECK_EQ_INT(bk_sup_clear_fault(&s), BK_NAK_NONE);
    CHECK_EQ_INT(s.state, BK_STATE_DISARMED);
    CHECK_EQ_INT(s.fault.code, BK_FAULT_NONE);
    CHECK_EQ_INT(s.last_cleared.code, BK_FAULT_INVALID_COMMAND);
    in = healthy(2);
    CHECK_EQ_INT(tick(&s, &in, 1000, &out), 1);
    CHECK_EQ_INT(out.watchdog_rearm, 1);
    CHECK_EQ_INT(out.drive, 0);
    in = healthy(3);
    tick(&s, &in, 1000, &out);
    CHECK_EQ_INT(out.watchdog_rearm, 0);
    CHECK_EQ_INT(bk_sup_arm(&s, NULL), BK_NAK_NONE);
    in = healthy(4);
    tick(&s, &in, 1000, &out);
    CHECK_EQ_INT(out.drive, 1);
    CHECK_EQ_INT(out.just_armed, 1);
    /* Junk codes never latch; raise works while disarmed. */
    bk_sup_disarm(&s);
    CHECK_EQ_INT(bk_sup_raise(&s, BK_FAULT_NONE, 0, 0), 0);
    CHECK_EQ_INT(bk_sup_raise(&s, BK_FAULT_COUNT, 0, 0), 0);
    CHECK_EQ_INT(s.state, BK_STATE_DISARMED);
    CHECK_EQ_INT(bk_sup_raise(&s, BK_FAULT_INVALID_COMMAND, 255, 0), 1);
    CHECK_EQ_INT(s.state, BK_STATE_FAULT);
}

static void test_watchdog_and_metrics(void)
{
    bk_sup_t s;
    armed(&s);
    bk_sup_metrics_reset(&s);
    bk_sup_metrics_t m;
    bk_sup_metrics(&s, &m);
    CHECK_EQ_INT(m.ticks, 0);
    CHECK_EQ_INT(m.exec_min_ns, 0);
    CHECK_EQ_INT(m.exec_mean_ns, 0);
    CHECK_EQ_INT(bk_sup_tick_end(&s, 1000), 0); /* end without begin: unhealthy */
    uint32_t execs[] = {100000, 300000, 200000, 600000};
    uint32_t jit[] = {5000, 25000, 1000, 7000};
    for (unsigned k = 0; k < 4; k++) {
        bk_sup_inputs_t in = healthy(k + 1);
        in.t_start_ns = in.t_sched_ns + jit[k];
        if (k == 2)
            in.t_start_ns = in.t_sched_ns - 40000; /* early start counts as jitter */
        CHECK_EQ_INT(tick(&s, &in, execs[k], NULL), 1);
    }
    bk_sup_metrics(&s, &m);
    CHECK_EQ_INT(m.ticks, 4);
    CHECK_EQ_INT(m.exec_min_ns, 100000);
    CHECK_EQ_INT(m.exec_max_ns, 600000);
    CHECK_EQ_INT(m.exec_mean_ns, 300000);
    CHECK_EQ_INT(m.jitter_max_ns, 40000);
    CHECK_EQ_INT(m.deadline_misses, 0);
    bk_sup_metrics_reset(&s);
    bk_sup_metrics(&s, &m);
    CHECK_EQ_INT(m.ticks, 0);
    CHECK_EQ_INT(m.exec_max_ns, 0);
}

static void test_protocol_records(void)
{
    bk_sup_t s;
    armed(&s);
    bk_msg_fault_t f;
    CHECK_EQ_INT(bk_sup_fault_message(&s, &f), 0);
    /* The tick number is the caller's (the FPGA's snapshot count), not a count of the
     * supervisor's own that restarts with bk_sup_init: fault and telemetry report it. */
    bk_sup_inputs_t in = healthy(4242);
    in.q_target[1] = Q(1.0);
    tick(&s, &in, 123456, NULL);
    CHECK_EQ_INT(bk_sup_fault_message(&s, &f), 1);
    CHECK_EQ_INT(f.code, BK_FAULT_FOLLOWING_ERROR);
    CHECK_EQ_INT(f.joint, 1);
    CHECK_EQ_INT(f.tick, s.tick);
    CHECK_EQ_INT(f.tick, 4242);
    /* The records pack into bodies the protocol validator accepts. */
    uint8_t body[BK_PROTO_MAX_BODY];
    size_t n = bk_msg_fault_pack(&f, body);
    CHECK_EQ_INT(bk_msg_validate(BK_MSG_FAULT, body, n, NULL), BK_NAK_NONE);
    bk_msg_telemetry_t t;
    memset(&t, 0, sizeof t);
    bk_sup_fill_telemetry(&s, &t);
    CHECK_EQ_INT(t.state, BK_STATE_FAULT);
    CHECK_EQ_INT(t.fault, BK_FAULT_FOLLOWING_ERROR);
    CHECK_EQ_INT(t.tick, s.tick);
    CHECK_EQ_INT(t.tick, 4242);
    CHECK_EQ_INT(t.exec_max_ns, 123456);
    n = bk_msg_telemetry_pack(&t, body);
    CHECK_EQ_INT(bk_msg_validate(BK_MSG_TELEMETRY, body, n, NULL), BK_NAK_NONE);
}

/* Stuck-phase detector (ENCODER): one tick of joint 2 with count c, duty u, SAME_DIR sd;
 * the other joints at rest with zero duty.  Returns tick_begin's fault_now. */
/* joint 2's error grows by enc_err per tick (a commanded motion the measurement does not
 * follow: 2 units per tick pass the growth threshold within the window), unless a test
 * says otherwise */
static int32_t enc_err = 2 * BK_SUP_ENC_ERR / BK_SUP_ENC_TICKS + 1;

static int enc_tick(bk_sup_t *s, uint32_t k, int32_t c, int32_t u, int sd)
{
    bk_sup_inputs_t in = healthy(k);
    in.q_measured[2] = in.q_target[2] - enc_err * (int32_t)k;
    in.enc_count[2] = c;
    in.duty_prev[2] = u;
    in.same_dir_mask = (uint8_t)(sd ? 1u << 2 : 0u);
    bk_sup_out_t out;
    tick(s, &in, 1000, &out);
    return out.fault_now;
}

static void test_encoder_stuck_phase(void)
{
    const int32_t U = BK_SUP_ENC_DUTY;
    const uint32_t N = BK_SUP_ENC_TICKS;
    bk_sup_t s;
    uint32_t k;

    /* a stuck phase: the count alternates 100/101, SAME_DIR 0, the drive pushes: latched
     * on the N-th tick of the window, duties off, joint and duty reported */
    armed(&s);
    for (k = 1; k < N; k++)
        CHECK_EQ_INT(enc_tick(&s, k, 100 + (int32_t)(k / 3 % 2), U, 0), 0);
    CHECK_EQ_INT(enc_tick(&s, k, 100, -U - 5, 0), 1);
    CHECK_EQ_INT(s.state, BK_STATE_FAULT);
    CHECK_EQ_INT(s.fault.code, BK_FAULT_ENCODER);
    CHECK_EQ_INT(s.fault.joint, 2);
    CHECK_EQ_INT(s.fault.detail, -U - 5);
    CHECK_EQ_INT(s.fault.tick, N);
    bk_sup_out_t out;
    bk_sup_inputs_t in = healthy(k + 1);
    bk_sup_tick_begin(&s, &in, &out);
    CHECK_EQ_INT(out.drive, 0);
    CHECK_EQ_INT(bk_sup_tick_end(&s, 1000), 0); /* latched: no pet, the watchdog bites */

    /* negative duty counts the same; the first tick after arming has no previous count */
    armed(&s);
    for (k = 1; k <= N; k++)
        CHECK_EQ_INT(enc_tick(&s, k, -7 - (int32_t)(k % 2), -U, 0), k == N);

    /* not a fault: ... the duty one below the threshold for one tick of the window */
    armed(&s);
    for (k = 1; k <= 2 * N; k++)
        CHECK_EQ_INT(enc_tick(&s, k, 100 + (int32_t)(k % 2), k == N - 2 ? U - 1 : U, 0),
                     k == 2 * N - 2);
    /* ... SAME_DIR read 1 once (two edges the same way: both phases work) */
    armed(&s);
    for (k = 1; k < N + N / 2; k++)
        CHECK_EQ_INT(enc_tick(&s, k, 100 + (int32_t)(k % 2), U, k == N / 2), 0);
    /* ... a count that moves on by 2 every N/2 ticks (slow motion, dithering on the way):
     * each move starts a new window there */
    armed(&s);
    for (k = 1; k < 4 * N; k++)
        CHECK_EQ_INT(enc_tick(&s, k, 100 + 2 * (int32_t)(k / (N / 2)) + (int32_t)(k % 2), U, 0), 0);
    /* ... a joint at rest with a large (holding) duty: no edge at all, stale SAME_DIR 0
     * (a dead encoder or a stalled motor look the same: not this detector's, see docs) */
    armed(&s);
    for (k = 1; k < 4 * N; k++)
        CHECK_EQ_INT(enc_tick(&s, k, 100, 65536, 0), 0);
    /* ... and one change only (a single edge, then rest) */
    CHECK_EQ_INT(enc_tick(&s, k++, 101, 65536, 0), 0);
    for (uint32_t i = 0; i < 2 * N; i++)
        CHECK_EQ_INT(enc_tick(&s, k++, 101, 65536, 0), 0);
    /* ... a second change within the window: now the alternation is seen */
    armed(&s);
    for (k = 1; k < N; k++)
        CHECK_EQ_INT(enc_tick(&s, k, k == 5 ? 101 : 100, U, 0), 0);
    CHECK_EQ_INT(enc_tick(&s, k, 100, U, 0), 1); /* changes at k = 5 and 6 */
    /* ... a loaded joint holding its target: the same alternation at a duty above the
     * threshold with a steady error of 3 mrad (sagging under an unmodelled payload):
     * the error does not grow, no fault */
    {
        const int32_t keep = enc_err;
        enc_err = 0;
        armed(&s);
        for (k = 1; k < 4 * N; k++) {
            bk_sup_inputs_t hold = healthy(k);
            hold.q_measured[2] = hold.q_target[2] - 3 * BK_SUP_ENC_ERR;
            hold.enc_count[2] = 100 + (int32_t)(k % 2);
            hold.duty_prev[2] = 2 * U;
            bk_sup_out_t ho;
            tick(&s, &hold, 1000, &ho);
            CHECK_EQ_INT(ho.fault_now, 0);
        }
        /* ... the measurement running ahead of the target grows the error alike */
        enc_err = -keep;
        armed(&s);
        for (k = 1; k <= N; k++)
            CHECK_EQ_INT(enc_tick(&s, k, 100 + (int32_t)(k % 2), 2 * U, 0), k == N);
        enc_err = keep;
    }
    /* ... stale snapshots do not count as ticks of the window */
    armed(&s);
    for (k = 1; k < 5 * N; k++) {
        bk_sup_inputs_t st = healthy(k);
        st.q_measured[2] = st.q_target[2] - enc_err * (int32_t)k;
        st.enc_count[2] = 100 + (int32_t)(k / 4 % 2);
        st.duty_prev[2] = U;
        st.plant_fresh = (uint8_t)(k % 4 == 0);
        bk_sup_out_t o;
        tick(&s, &st, 1000, &o);
        if (s.state == BK_STATE_FAULT)
            break;
    }
    CHECK_EQ_INT(s.state, BK_STATE_FAULT);
    CHECK_EQ_INT(s.fault.code, BK_FAULT_ENCODER); /* N fresh ticks: 4 N ticks (3 silent < 5) */
    CHECK_EQ_INT(s.fault.tick, 4 * N);
}

int main(void)
{
    test_init_and_config();
    test_arm_preconditions();
    test_arm_disarm_cycle();
    test_sensor_faults();
    test_link_loss_timing();
    test_deadline_miss();
    test_sticky_clear_rearm();
    test_watchdog_and_metrics();
    test_protocol_records();
    test_encoder_stuck_phase();
    return check_summary();
}
