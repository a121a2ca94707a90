/* libFuzzer driver for the supervisor state machine (fw/src/supervisor.c).
 *
 * The input is a program: 16 bytes of configuration (possibly invalid), then a stream
 * of operations (tick with fuzzed inputs and exec time, begin/end out of order, arm,
 * disarm, clear, raise, metrics reset).  After every operation the safety invariants
 * are checked; a violation aborts (reported as a crash):
 *   - drive is granted only in ARMED; ARMED is never reached with a rejected config;
 *   - a fault code is set iff the state is FAULT, and it never changes until cleared;
 *   - the watchdog is never petted in FAULT or by an end without a begin;
 *   - a successful arm implies every precondition held on the latest inputs;
 *   - arm in FAULT is refused with FAULT_ACTIVE; metrics stay ordered (min <= mean <= max).
 * Run: make -C fw fuzz && build/fw/fuzz/fuzz_supervisor [corpus...]  (tests/fw/test_fuzz.py). */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "beearm/supervisor.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

typedef struct {
    const uint8_t *p;
    size_t n;
} reader_t;

static uint8_t take(reader_t *r)
{
    if (!r->n)
        return 0;
    r->n--;
    return *r->p++;
}

static uint32_t take32(reader_t *r)
{
    uint32_t v = 0;
    for (int i = 0; i < 4; i++)
        v |= (uint32_t)take(r) << (8 * i);
    return v;
}

static void check_state(const bk_sup_t *s, int cfg_ok)
{
    if (s->state > BK_STATE_FAULT)
        abort();
    if ((s->state == BK_STATE_FAULT) != (s->fault.code != BK_FAULT_NONE))
        abort();
    if (s->state == BK_STATE_ARMED && !cfg_ok)
        abort();
    bk_sup_metrics_t m;
    bk_sup_metrics(s, &m);
    if (m.ticks && !(m.exec_min_ns <= m.exec_mean_ns && m.exec_mean_ns <= m.exec_max_ns))
        abort();
}

static int preconditions_held(const bk_sup_t *s)
{
    const bk_sup_inputs_t *in = &s->last;
    if (!in->tables_valid || !in->watchdog_configured || in->watchdog_bitten ||
        (in->qerr_mask & 0x3Fu))
        return 0;
    if (!s->plant_seen || s->ticks_since_plant > s->cfg.link_timeout_ticks)
        return 0;
    for (int j = 0; j < BK_SUP_JOINTS; j++)
        if (in->q_measured[j] < s->cfg.q_min[j] || in->q_measured[j] > s->cfg.q_max[j])
            return 0;
    return 1;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    reader_t r = {data, size};
    bk_sup_config_t c;
    memset(&c, 0, sizeof c);
    c.period_ns = 1000000u;
    c.deadline_ns = (uint32_t)take(&r) * 8000u; /* 0 (invalid) .. 2.04 ms (> period: invalid) */
    c.max_consecutive_misses = take(&r) & 7u;
    c.link_timeout_ticks = take(&r) & 15u;
    c.host_timeout_ticks = take(&r) & 15u;
    for (int j = 0; j < BK_SUP_JOINTS; j++) {
        int8_t lim = (int8_t)take(&r);
        c.following_error_max[j] = (int32_t)lim * 4096;
        c.q_min[j] = -(int32_t)(take(&r) & 0x7Fu) * 2048;
        c.q_max[j] = (int32_t)((int8_t)take(&r)) * 2048;
    }
    bk_sup_t s;
    int cfg_ok = bk_sup_init(&s, &c) == 0;
    bk_sup_inputs_t in;
    memset(&in, 0, sizeof in);
    uint64_t now = 0;
    uint8_t latched = BK_FAULT_NONE;

    while (r.n) {
        uint8_t op = take(&r);
        switch (op & 7u) {
            case 0:
            case 1: { /* full tick with fuzzed inputs */
                uint8_t f = take(&r);
                now += c.period_ns;
                in.t_sched_ns = now;
                in.t_start_ns = now + (uint64_t)take(&r) * 10000u;
                in.plant_fresh = f & 1u;
                in.host_fresh = (f >> 1) & 1u;
                in.tables_valid = (f >> 2) & 1u;
                in.watchdog_configured = (f >> 3) & 1u;
                in.watchdog_bitten = (f & 0xF0u) == 0xF0u;
                in.qerr_mask = (f & 0xE0u) == 0xC0u ? take(&r) : 0;
                int j = take(&r) % BK_SUP_JOINTS;
                in.q_target[j] += (int8_t)take(&r) * 512;
                in.q_measured[j] += (int8_t)take(&r) * 512;
                bk_sup_out_t out;
                bk_sup_tick_begin(&s, &in, &out);
                if (out.drive && s.state != BK_STATE_ARMED)
                    abort();
                int pet = bk_sup_tick_end(&s, take32(&r) % 3000000u);
                if (pet && s.state == BK_STATE_FAULT)
                    abort();
                break;
            }
            case 2: {
                uint8_t before = s.state, missing = 0;
                uint8_t nak = bk_sup_arm(&s, &missing);
                if (before == BK_STATE_FAULT && nak != BK_NAK_FAULT_ACTIVE)
                    abort();
                if (before == BK_STATE_DISARMED && nak == BK_NAK_NONE &&
                    (!preconditions_held(&s) || !cfg_ok))
                    abort();
                if (nak == BK_NAK_NOT_READY && missing == 0)
                    abort();
                break;
            }
            case 3:
                bk_sup_disarm(&s);
                if (s.state == BK_STATE_ARMED)
                    abort();
                break;
            case 4:
                bk_sup_clear_fault(&s);
                if (s.state == BK_STATE_FAULT)
                    abort();
                latched = BK_FAULT_NONE;
                break;
            case 5: bk_sup_raise(&s, take(&r), take(&r), (int32_t)take32(&r)); break;
            case 6: /* unpaired end */
                if (!s.in_tick && bk_sup_tick_end(&s, take32(&r)) != 0)
                    abort();
                break;
            default: bk_sup_metrics_reset(&s); break;
        }
        check_state(&s, cfg_ok);
        if (latched != BK_FAULT_NONE && s.fault.code != latched)
            abort(); /* sticky: only clear_fault may change a latched code */
        if (s.state == BK_STATE_FAULT)
            latched = s.fault.code;
    }
    return 0;
}
