/* plant_fast: the MuJoCo plant server's lockstep loop in C, for fast SIL runs.
 *
 * Same model, same arithmetic, same wire protocol as beearm.sim.server's lockstep mode
 * (which stays the reference; tests/sim/test_sim_fast.py and tests/rig/test_hil.py check the two
 * agree bit for bit):
 *   1. accept one controller on 127.0.0.1, send HELLO (role PLANT) and hil_sense for
 *      tick 0 (flags b0 "restarted");
 *   2. for each hil_actuate echoing the current tick k:
 *        v_j = ((raw_j · 2^-15) · enable_j) · V_bus        (as sim/server.py _apply)
 *        ctrl := v; mj_step × substeps                        (as sim/plant.py advance)
 *        i_j = actuator_force_j / K_t,j                       (as sim/plant.py current, A)
 *        counts_j = int32(floor(q_j · counts_per_rad_j))      (as sim/sensors.py, no noise)
 *      log the tick, send hil_sense for k + 1;
 *   3. stop after --ticks ticks, or when the controller disconnects, or on an abort:
 *      drives unpowered (ctrl = 0 V), summary line on stderr.
 * Frames are validated by the firmware's own decoder and body validator, with the Python
 * server's verdicts: framing errors count in `malformed`, a body out of range in
 * `invalid` (NAKed), an actuation for another tick (or a second one for this tick) in
 * `wrong_tick`, other valid frames in `unexpected`; PING → PONG, HELLO → HELLO/REPLY.
 * All frames of one recv() are handled before the step, as the Python server does, so
 * the per-tick counters agree.  No valid actuation within --timeout-ms: drives safe
 * (0 V), `timeouts` + 1, the sense re-sent; after --max-timeouts consecutive ones the
 * session ends ("timeout").  `late` is always 0 (lockstep).
 *
 * Holds (--control, for beearm.rig.hil's command schedule): before the first sense of each
 * tick k in --hold-ticks, the plant writes "HOLD k\n" on stdout and blocks until stdin
 * says "GO" (send the sense, carry on) or "ABORT" (drives unpowered, end "abort"); EOF
 * on stdin (the runner died) or no answer within --hold-timeout-ms is an abort too.  A
 * held plant reads nothing from the controller: lockstep needs nothing (the controller
 * is blocked waiting for that very sense), and a controller that dies meanwhile is the
 * runner's to see (its host-link commands fail) — it answers ABORT.  In --control mode
 * anything on stdin outside a hold (ABORT, EOF) aborts too: while waiting for the
 * controller's connection, and mid-run (the runner's wall-clock limit, its controller
 * gone without the plant noticing).
 *
 * Why it exists: the Python server spends ~0.1–0.4 ms per tick in the interpreter and
 * thread wake-ups, which caps lockstep SIL near 1–3× real time on this machine; this
 * loop costs the MuJoCo step plus two socket hops.
 *
 *   plant_fast --xml MODEL.xml --port N [--port-file F] --substeps S --ts-ns T --vbus V
 *              --cpr a,b,c,d,e,f --kt a,b,c,d,e,f --q0 a,b,c,d,e,f --ticks N --log FILE
 *              [--timeout-ms MS] [--max-timeouts N] [--wall-log FILE]
 *              [--control --hold-ticks k1,k2,... [--hold-timeout-ms MS]]
 * Numbers for --cpr/--kt/--q0/--vbus are C99 hex floats (printf %a) so they arrive exactly.
 * Log: one record per tick, little-endian, packed, 205 bytes (beearm.sim.fast.LOG_DTYPE):
 *   tick u32 | q 6×f64 (rad) | qd 6×f64 (rad/s) | counts 6×i32  — state sensed at `tick`
 *   duty 6×i16 (raw Q1.15) | enable u8                          — applied over [tick, tick+1)
 *   current 6×f64 (A, end of the step) | late, malformed, invalid, wrong_tick, timeouts
 *   5×u32 (cumulative after the tick).
 * Wall log (optional): u64 CLOCK_MONOTONIC ns at each tick's first sense (after its
 * hold): the per-tick round trip without touching the deterministic log.
 * Summary (stderr, last line): "plant_fast: ticks=N late=0 malformed=.. invalid=..
 * wrong_tick=.. timeouts=.. unexpected=.. end=done|timeout|disconnect|abort|error
 * ctrl=<6 hex floats>" — the terminal voltages (V) left in MuJoCo's ctrl after the
 * session, read back (all 0x0p+0: unpowered).
 * Exit status: 0 done, 2 usage/set-up, 3 timeout, 4 error (accept/poll failed), 5 disconnect
 * (EOF, reset or a failed send: as the Python server, any I/O error on the controller's
 * socket), 6 abort.
 */
#define _GNU_SOURCE
#include <arpa/inet.h>
#include <errno.h>
#include <math.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <mujoco/mujoco.h>

#include "beearm/protocol.h"

#define NJ 6
#define REC_SIZE (4 + 6 * 8 * 2 + 6 * 4 + 6 * 2 + 1 + 6 * 8 + 5 * 4)

enum {
    END_DONE = 0,
    END_USAGE = 2,
    END_TIMEOUT = 3,
    END_ERROR = 4,
    END_DISCONNECT = 5,
    END_ABORT = 6
};

static int write_all(int fd, const uint8_t *p, size_t n)
{
    while (n) {
        ssize_t w = send(fd, p, n, MSG_NOSIGNAL);
        if (w < 0 && errno == EINTR)
            continue;
        if (w <= 0)
            return -1;
        p += w;
        n -= (size_t)w;
    }
    return 0;
}

static int parse_vec(const char *s, double *v, int n)
{
    for (int i = 0; i < n; i++) {
        char *end;
        v[i] = strtod(s, &end);
        if (end == s)
            return -1;
        s = end;
        if (i < n - 1) {
            if (*s != ',')
                return -1;
            s++;
        }
    }
    return *s == 0 ? 0 : -1;
}

/* ascending, non-negative tick list "k1,k2,..." → malloc'd array (NULL on error) */
static long long *parse_ticks(const char *s, size_t *n)
{
    size_t cap = 1;
    for (const char *c = s; *c; c++)
        cap += *c == ',';
    long long *v = malloc(cap * sizeof *v);
    if (!v)
        return NULL;
    *n = 0;
    while (*s) {
        char *end;
        long long k = strtoll(s, &end, 10);
        if (end == s || k < 0 || (*n && k <= v[*n - 1]) || (*end && *end != ',')) {
            free(v);
            return NULL;
        }
        v[(*n)++] = k;
        s = *end ? end + 1 : end;
    }
    return v;
}

static int send_frame(int fd, uint8_t type, uint8_t flags, uint16_t seq, const uint8_t *body,
                      size_t len)
{
    uint8_t wire[BK_PROTO_MAX_WIRE];
    size_t n = bk_frame_encode(type, flags, seq, body, len, wire, sizeof wire);
    return n ? write_all(fd, wire, n) : -1;
}

static void sense_counts(const mjData *d, const double cpr[NJ], int32_t counts[NJ])
{
    for (int j = 0; j < NJ; j++) {
        double c = floor(d->qpos[j] * cpr[j]);
        counts[j] = (int32_t)(uint32_t)(int64_t)c; /* two's-complement wrap, as numpy's cast */
    }
}

static int send_sense(int fd, uint32_t tick, uint64_t ts_ns, const int32_t counts[NJ],
                      int restarted)
{
    bk_msg_hil_sense_t s;
    memset(&s, 0, sizeof s);
    s.tick = tick;
    s.sim_time_ns = (uint64_t)tick * ts_ns;
    memcpy(s.counts, counts, sizeof s.counts);
    s.flags = restarted ? (uint8_t)BK_SENSE_FLAG_RESTARTED : 0u;
    uint8_t body[BK_MSG_HIL_SENSE_MAX_LEN];
    return send_frame(fd, BK_MSG_HIL_SENSE, 0, (uint16_t)tick, body,
                      bk_msg_hil_sense_pack(&s, body));
}

static uint64_t now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (uint64_t)t.tv_sec * 1000000000ull + (uint64_t)t.tv_nsec;
}

/* One line from the runner on stdin within timeout_ms: 1 for "GO", 0 for anything else
 * (ABORT, EOF, garbage, timeout).  Reads byte by byte: a hold is rare, and nothing
 * after the newline may be swallowed. */
static int await_go(int timeout_ms)
{
    char line[32];
    size_t n = 0;
    uint64_t deadline = now_ns() + (uint64_t)timeout_ms * 1000000ull;
    for (;;) {
        uint64_t t = now_ns();
        if (t >= deadline)
            return 0;
        struct pollfd p = {.fd = STDIN_FILENO, .events = POLLIN};
        int pr = poll(&p, 1, (int)((deadline - t) / 1000000ull) + 1);
        if (pr < 0 && errno == EINTR)
            continue;
        if (pr <= 0)
            return 0;
        char c;
        ssize_t r = read(STDIN_FILENO, &c, 1);
        if (r < 0 && errno == EINTR)
            continue;
        if (r <= 0)
            return 0;
        if (c == '\n') {
            line[n] = 0;
            return strcmp(line, "GO") == 0;
        }
        if (n + 1 >= sizeof line)
            return 0;
        line[n++] = c;
    }
}

static int hold(uint32_t tick, int timeout_ms)
{
    printf("HOLD %u\n", tick);
    fflush(stdout);
    return await_go(timeout_ms);
}

int main(int argc, char **argv)
{
    const char *xml = NULL, *log_path = NULL, *port_file = NULL, *wall_path = NULL,
               *holds_arg = NULL;
    int port = -1, substeps = 0, timeout_ms = 5000, max_timeouts = 1, control = 0,
        hold_timeout_ms = 600000;
    long long ticks = -1;
    uint64_t ts_ns = 0;
    double vbus = NAN, cpr[NJ], kt[NJ], q0[NJ] = {0};
    int have_cpr = 0, have_kt = 0;
    for (int i = 1; i < argc; i += 2) {
        const char *k = argv[i];
        if (!strcmp(k, "--control")) {
            control = 1;
            i--;
            continue;
        }
        if (i + 1 >= argc) {
            fprintf(stderr, "plant_fast: %s needs a value\n", k);
            return END_USAGE;
        }
        const char *v = argv[i + 1];
        if (!strcmp(k, "--xml"))
            xml = v;
        else if (!strcmp(k, "--log"))
            log_path = v;
        else if (!strcmp(k, "--wall-log"))
            wall_path = v;
        else if (!strcmp(k, "--port"))
            port = atoi(v);
        else if (!strcmp(k, "--port-file"))
            port_file = v;
        else if (!strcmp(k, "--substeps"))
            substeps = atoi(v);
        else if (!strcmp(k, "--ts-ns"))
            ts_ns = strtoull(v, NULL, 10);
        else if (!strcmp(k, "--vbus"))
            vbus = strtod(v, NULL);
        else if (!strcmp(k, "--ticks"))
            ticks = atoll(v);
        else if (!strcmp(k, "--timeout-ms"))
            timeout_ms = atoi(v);
        else if (!strcmp(k, "--max-timeouts"))
            max_timeouts = atoi(v);
        else if (!strcmp(k, "--hold-timeout-ms"))
            hold_timeout_ms = atoi(v);
        else if (!strcmp(k, "--hold-ticks"))
            holds_arg = v;
        else if (!strcmp(k, "--cpr"))
            have_cpr = parse_vec(v, cpr, NJ) == 0;
        else if (!strcmp(k, "--kt"))
            have_kt = parse_vec(v, kt, NJ) == 0;
        else if (!strcmp(k, "--q0")) {
            if (parse_vec(v, q0, NJ)) {
                fprintf(stderr, "plant_fast: bad --q0\n");
                return END_USAGE;
            }
        } else {
            fprintf(stderr, "plant_fast: unknown option %s\n", k);
            return END_USAGE;
        }
    }
    if (!xml || !log_path || port < 0 || substeps < 1 || ts_ns == 0 || !(vbus > 0) || !have_cpr ||
        !have_kt || ticks < 1 || ticks > 0xFFFFFFFFll || timeout_ms < 1 || max_timeouts < 1 ||
        hold_timeout_ms < 1) {
        fprintf(stderr,
                "usage: plant_fast --xml F --port N --substeps S --ts-ns T --vbus V --cpr 6 --kt 6 "
                "--q0 6 --ticks N --log F [--timeout-ms MS] [--max-timeouts N] [--wall-log F] "
                "[--control --hold-ticks K,... [--hold-timeout-ms MS]]\n");
        return END_USAGE;
    }
    long long *holds = NULL;
    size_t n_holds = 0, next_hold = 0;
    if (holds_arg) {
        if (!control) {
            fprintf(stderr, "plant_fast: --hold-ticks needs --control\n");
            return END_USAGE;
        }
        if (!(holds = parse_ticks(holds_arg, &n_holds))) {
            fprintf(stderr, "plant_fast: --hold-ticks must be ascending ticks ≥ 0\n");
            return END_USAGE;
        }
    }
    for (int j = 0; j < NJ; j++)
        if (!(kt[j] > 0)) {
            fprintf(stderr, "plant_fast: --kt must be > 0\n");
            return END_USAGE;
        }
    char err[1000] = "";
    mjModel *m = mj_loadXML(xml, NULL, err, sizeof err);
    if (!m) {
        fprintf(stderr, "plant_fast: %s\n", err);
        return END_USAGE;
    }
    if (m->nq != NJ || m->nu != NJ) {
        fprintf(stderr, "plant_fast: model has nq=%ld nu=%ld\n", (long)m->nq, (long)m->nu);
        return END_USAGE;
    }
    mjData *d = mj_makeData(m);
    mj_resetData(m, d);
    for (int j = 0; j < NJ; j++)
        d->qpos[j] = q0[j];
    for (int e = 0; e < m->neq; e++)
        d->eq_active[e] = 0;
    mj_forward(m, d);

    int ls = socket(AF_INET, SOCK_STREAM, 0), one = 1;
    setsockopt(ls, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    struct sockaddr_in a = {.sin_family = AF_INET,
                            .sin_port = htons((uint16_t)port),
                            .sin_addr.s_addr = htonl(INADDR_LOOPBACK)}; /* 127.0.0.1 only */
    socklen_t al = sizeof a;
    if (bind(ls, (struct sockaddr *)&a, sizeof a) || listen(ls, 1) ||
        getsockname(ls, (struct sockaddr *)&a, &al)) {
        perror("plant_fast: listen");
        return END_USAGE;
    }
    FILE *log = fopen(log_path, "wb");
    if (!log) {
        perror("plant_fast: log");
        return END_USAGE;
    }
    FILE *wall = wall_path ? fopen(wall_path, "wb") : NULL;
    if (wall_path && !wall) {
        perror("plant_fast: wall log");
        return END_USAGE;
    }
    if (port_file) { /* written last: once it exists, the plant is ready to accept */
        FILE *pf = fopen(port_file, "w");
        if (!pf)
            return END_USAGE;
        fprintf(pf, "%d\n", ntohs(a.sin_port));
        fclose(pf);
    }

    uint32_t tick = 0, wrong_tick = 0, invalid = 0, timeouts = 0, unexpected = 0, dropped = 0;
    int rc = END_DONE, fd = -1;
    bk_decoder_t dec;
    bk_decoder_init(&dec);
    if (control) { /* accept, or an ABORT/EOF from the runner while no controller has come */
        struct pollfd p[2] = {{.fd = ls, .events = POLLIN}, {.fd = STDIN_FILENO, .events = POLLIN}};
        while (poll(p, 2, -1) < 0 && errno == EINTR) {
        }
        if (!(p[0].revents & POLLIN))
            rc = END_ABORT;
    }
    if (rc == END_DONE && (fd = accept(ls, NULL, NULL)) < 0) {
        perror("plant_fast: accept");
        rc = END_ERROR;
    }
    int32_t counts[NJ];
    sense_counts(d, cpr, counts);
    if (rc == END_DONE) {
        setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
        bk_msg_hello_t h = {.proto_version = BK_PROTO_VERSION,
                            .role = BK_ROLE_PLANT,
                            .capabilities = BK_CAP_HIL,
                            .tick_hz = (uint32_t)(1000000000ull / ts_ns),
                            .max_body = BK_PROTO_MAX_BODY};
        uint8_t hb[BK_MSG_HELLO_MAX_LEN];
        if (send_frame(fd, BK_MSG_HELLO, 0, 0, hb, bk_msg_hello_pack(&h, hb)))
            rc = END_DISCONNECT;
    }
    uint8_t buf[65536];
    size_t have = 0, used = 0;
    int need_sense = 1, restarted = 1, misses = 0;
    while (rc == END_DONE && tick < (uint64_t)ticks) {
        if (need_sense) { /* first sense of `tick` (holds apply), or a re-send after a timeout */
            if (next_hold < n_holds && holds[next_hold] == (long long)tick) {
                next_hold++;
                if (!hold(tick, hold_timeout_ms)) {
                    rc = END_ABORT;
                    break;
                }
            }
            if (need_sense == 1 && wall) {
                uint64_t t = now_ns();
                fwrite(&t, sizeof t, 1, wall);
            }
            if (send_sense(fd, tick, ts_ns, counts, restarted)) {
                rc = END_DISCONNECT;
                break;
            }
            need_sense = 0;
        }
        /* wait for the actuation of `tick`; every frame of the recv that brings it is handled */
        bk_msg_hil_actuate_t act;
        memset(&act, 0, sizeof act);
        int got = 0;
        uint64_t deadline = now_ns() + (uint64_t)timeout_ms * 1000000ull;
        while (rc == END_DONE && (!got || used < have)) {
            if (used == have) {
                uint64_t t = now_ns();
                int left = t >= deadline ? 0 : (int)((deadline - t + 999999ull) / 1000000ull);
                /* in --control mode the runner may abort mid-run too (wall timeout, its
                 * controller gone): one more fd in the poll that waits anyway */
                struct pollfd p[2] = {{.fd = fd, .events = POLLIN},
                                      {.fd = STDIN_FILENO, .events = POLLIN}};
                int pr = left ? poll(p, control ? 2 : 1, left) : 0;
                if (pr < 0 && errno == EINTR)
                    continue;
                if (pr < 0) {
                    rc = END_ERROR;
                    break;
                }
                if (pr == 0)
                    break; /* timeout */
                if (control && p[1].revents) {
                    rc = END_ABORT;
                    break;
                } /* ABORT, EOF: either way */
                if (!(p[0].revents & (POLLIN | POLLHUP | POLLERR)))
                    continue;
                ssize_t n = recv(fd, buf, sizeof buf, 0);
                if (n < 0 && errno == EINTR)
                    continue;
                if (n <= 0) {
                    rc = END_DISCONNECT;
                    break;
                } /* EOF or reset: the controller is gone */
                have = (size_t)n;
                used = 0;
            }
            bk_frame_t f;
            bk_rx_t v;
            used += bk_decoder_feed(&dec, buf + used, have - used, &f, &v);
            if (v != BK_RX_FRAME)
                continue;
            uint8_t reason = bk_msg_validate(f.type, f.body, f.body_len, NULL);
            if (reason != BK_NAK_NONE) {
                invalid++;
                if (f.type != BK_MSG_NAK) { /* never NAK a NAK (no ping-pong of refusals) */
                    bk_msg_nak_t nk = {
                        .ref_type = f.type, .reason = reason, .ref_seq = f.seq, .detail = 0};
                    uint8_t nb[BK_MSG_NAK_MAX_LEN];
                    if (send_frame(fd, BK_MSG_NAK, 0, 0, nb, bk_msg_nak_pack(&nk, nb)))
                        rc = END_DISCONNECT;
                }
                continue;
            }
            if (f.type == BK_MSG_HIL_ACTUATE) {
                bk_msg_hil_actuate_t x;
                bk_msg_hil_actuate_unpack(&x, f.body, f.body_len);
                if (x.tick != tick || got)
                    wrong_tick++;
                else {
                    act = x;
                    got = 1;
                }
            } else if (f.type == BK_MSG_PING) {
                if (send_frame(fd, BK_MSG_PONG, BK_FLAG_REPLY, f.seq, f.body, f.body_len))
                    rc = END_DISCONNECT;
            } else if (f.type == BK_MSG_HELLO) {
                if (!(f.flags & BK_FLAG_REPLY)) {
                    bk_msg_hello_t h = {.proto_version = BK_PROTO_VERSION,
                                        .role = BK_ROLE_PLANT,
                                        .capabilities = BK_CAP_HIL,
                                        .tick_hz = (uint32_t)(1000000000ull / ts_ns),
                                        .max_body = BK_PROTO_MAX_BODY};
                    uint8_t hb[BK_MSG_HELLO_MAX_LEN];
                    if (send_frame(fd, BK_MSG_HELLO, BK_FLAG_REPLY, 0, hb,
                                   bk_msg_hello_pack(&h, hb)))
                        rc = END_DISCONNECT;
                }
            } else {
                unexpected++;
            }
        }
        dropped = 0;
        for (int k = 0; k < BK_RX_DROP_COUNT; k++)
            dropped += dec.dropped[k];
        if (rc != END_DONE)
            break;
        if (!got) { /* as the Python server: drives safe, count, re-send, give up after N in a row */
            for (int j = 0; j < NJ; j++)
                d->ctrl[j] = 0.0;
            timeouts++;
            if (++misses >= max_timeouts) {
                rc = END_TIMEOUT;
                break;
            }
            restarted = tick == 0;
            need_sense = 2;
            continue;
        }
        misses = 0;
        uint8_t rec[REC_SIZE];
        size_t o = 0;
        memcpy(rec + o, &tick, 4), o += 4; /* the state sensed at `tick` ... */
        memcpy(rec + o, d->qpos, 6 * 8), o += 48;
        memcpy(rec + o, d->qvel, 6 * 8), o += 48;
        memcpy(rec + o, counts, 24), o += 24;
        memcpy(rec + o, act.duty, 12), o += 12; /* ... the actuation applied over [tick, tick+1) */
        rec[o++] = act.enable;
        for (int j = 0; j < NJ; j++) {
            double duty = (double)act.duty[j] * (1.0 / 32768.0);
            double mask = (act.enable >> j) & 1u ? 1.0 : 0.0;
            d->ctrl[j] = duty * mask * vbus;
        }
        for (int s = 0; s < substeps; s++)
            mj_step(m, d);
        for (int j = 0; j < NJ; j++) { /* ... the current at the end of the step */
            double i_j = d->actuator_force[j] / kt[j];
            memcpy(rec + o, &i_j, 8), o += 8;
        }
        const uint32_t ctr[5] = {0u, dropped, invalid, wrong_tick, timeouts};
        memcpy(rec + o, ctr, sizeof ctr), o += sizeof ctr;
        fwrite(rec, 1, o, log);
        tick++;
        sense_counts(d, cpr, counts);
        need_sense = 1;
        restarted = 0;
    }
    for (int j = 0; j < NJ; j++)
        d->ctrl[j] = 0.0; /* unpowered, whatever ended the session */
    fclose(log);
    if (wall)
        fclose(wall);
    fprintf(stderr,
            "plant_fast: ticks=%u late=0 malformed=%u invalid=%u wrong_tick=%u timeouts=%u "
            "unexpected=%u end=%s "
            "ctrl=%a,%a,%a,%a,%a,%a\n",
            tick, dropped, invalid, wrong_tick, timeouts, unexpected,
            rc == END_DONE         ? "done"
            : rc == END_TIMEOUT    ? "timeout"
            : rc == END_DISCONNECT ? "disconnect"
            : rc == END_ABORT      ? "abort"
                                   : "error",
            d->ctrl[0], d->ctrl[1], d->ctrl[2], d->ctrl[3], d->ctrl[4], d->ctrl[5]);
    if (fd >= 0) {
        shutdown(fd, SHUT_RDWR);
        close(fd);
    }
    close(ls);
    free(holds);
    mj_deleteData(d);
    mj_deleteModel(m);
    return rc;
}
