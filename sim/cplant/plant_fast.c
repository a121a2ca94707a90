/* plant_fast: the MuJoCo plant server's lockstep loop in C, for fast SIL runs.
 *
 * Same model, same arithmetic, same wire protocol as beearm.sim.server's lockstep mode
 * (which stays the reference; tests/test_sim_fast.py checks the two agree bit for bit):
 *   1. send HELLO (role PLANT) and hil_sense for tick 0 (flags b0 "restarted");
 *   2. for each hil_actuate echoing the current tick k:
 *        v_j = ((raw_j · 2^-15) · enable_j) · V_bus        (as sim/server.py _apply)
 *        ctrl := v; mj_step × substeps                        (as sim/plant.py advance)
 *        counts_j = int32(floor(q_j · counts_per_rad_j))      (as sim/sensors.py, no noise)
 *      log the tick, send hil_sense for k + 1;
 *   3. stop after --ticks ticks (or when the controller disconnects): drives unpowered.
 * Frames are validated by the firmware's own decoder and body validator; malformed
 * frames and actuations for another tick are counted and ignored, never acted on; if no
 * valid actuation arrives within --timeout-ms the plant is made safe (0 V) and the run
 * ends with exit status 3.
 *
 * Why it exists: the Python server spends ~0.1–0.4 ms per tick in the interpreter and
 * thread wake-ups, which caps lockstep SIL near 1–3× real time on this machine; this
 * loop costs the MuJoCo step plus two socket hops.
 *
 *   plant_fast --xml MODEL.xml --port N [--port-file F] --substeps S --ts-ns T --vbus V
 *              --cpr a,b,c,d,e,f --q0 a,b,c,d,e,f --ticks N --log FILE [--timeout-ms MS]
 * Numbers for --cpr/--q0/--vbus are C99 hex floats (printf %a) so they arrive exactly.
 * Log: binary records, little-endian, <I 6d 6d 6i 6h B> = tick, q (rad), qd (rad/s),
 * counts (the sensed state at `tick`), duty raw Q1.15, enable (applied over [tick, tick+1)).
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
#include <unistd.h>

#include <mujoco/mujoco.h>

#include "beearm/protocol.h"

#define NJ 6

static int write_all(int fd, const uint8_t *p, size_t n)
{
    while (n) {
        ssize_t w = send(fd, p, n, MSG_NOSIGNAL);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) return -1;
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
        if (end == s) return -1;
        s = end;
        if (i < n - 1) {
            if (*s != ',') return -1;
            s++;
        }
    }
    return *s == 0 ? 0 : -1;
}

static int send_frame(int fd, uint8_t type, uint8_t flags, uint16_t seq, const uint8_t *body, size_t len)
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

static int send_sense(int fd, uint32_t tick, uint64_t ts_ns, const int32_t counts[NJ], int restarted)
{
    bk_msg_hil_sense_t s;
    memset(&s, 0, sizeof s);
    s.tick = tick;
    s.sim_time_ns = (uint64_t)tick * ts_ns;
    memcpy(s.counts, counts, sizeof s.counts);
    s.flags = restarted ? 1u : 0u;
    uint8_t body[BK_MSG_HIL_SENSE_MAX_LEN];
    return send_frame(fd, BK_MSG_HIL_SENSE, 0, (uint16_t)tick, body, bk_msg_hil_sense_pack(&s, body));
}

int main(int argc, char **argv)
{
    const char *xml = NULL, *log_path = NULL, *port_file = NULL;
    int port = -1, substeps = 0, timeout_ms = 5000;
    long long ticks = -1;
    uint64_t ts_ns = 0;
    double vbus = NAN, cpr[NJ], q0[NJ] = {0};
    int have_cpr = 0;
    for (int i = 1; i + 1 < argc; i += 2) {
        const char *k = argv[i], *v = argv[i + 1];
        if (!strcmp(k, "--xml")) xml = v;
        else if (!strcmp(k, "--log")) log_path = v;
        else if (!strcmp(k, "--port")) port = atoi(v);
        else if (!strcmp(k, "--port-file")) port_file = v;
        else if (!strcmp(k, "--substeps")) substeps = atoi(v);
        else if (!strcmp(k, "--ts-ns")) ts_ns = strtoull(v, NULL, 10);
        else if (!strcmp(k, "--vbus")) vbus = strtod(v, NULL);
        else if (!strcmp(k, "--ticks")) ticks = atoll(v);
        else if (!strcmp(k, "--timeout-ms")) timeout_ms = atoi(v);
        else if (!strcmp(k, "--cpr")) have_cpr = parse_vec(v, cpr, NJ) == 0;
        else if (!strcmp(k, "--q0")) {
            if (parse_vec(v, q0, NJ)) { fprintf(stderr, "plant_fast: bad --q0\n"); return 2; }
        } else { fprintf(stderr, "plant_fast: unknown option %s\n", k); return 2; }
    }
    if (!xml || !log_path || port < 0 || substeps < 1 || ts_ns == 0 || !(vbus > 0) || !have_cpr || ticks < 1) {
        fprintf(stderr, "usage: plant_fast --xml F --port N --substeps S --ts-ns T --vbus V --cpr 6 --q0 6 --ticks N --log F\n");
        return 2;
    }
    char err[1000] = "";
    mjModel *m = mj_loadXML(xml, NULL, err, sizeof err);
    if (!m) { fprintf(stderr, "plant_fast: %s\n", err); return 2; }
    if (m->nq != NJ || m->nu != NJ) { fprintf(stderr, "plant_fast: model has nq=%ld nu=%ld\n", (long)m->nq, (long)m->nu); return 2; }
    mjData *d = mj_makeData(m);
    mj_resetData(m, d);
    for (int j = 0; j < NJ; j++) d->qpos[j] = q0[j];
    for (int e = 0; e < m->neq; e++) d->eq_active[e] = 0;
    mj_forward(m, d);

    int ls = socket(AF_INET, SOCK_STREAM, 0), one = 1;
    setsockopt(ls, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons((uint16_t)port),
                            .sin_addr.s_addr = htonl(INADDR_LOOPBACK)}; /* 127.0.0.1 only */
    socklen_t al = sizeof a;
    if (bind(ls, (struct sockaddr *)&a, sizeof a) || listen(ls, 1) || getsockname(ls, (struct sockaddr *)&a, &al)) {
        perror("plant_fast: listen");
        return 2;
    }
    if (port_file) {
        FILE *pf = fopen(port_file, "w");
        if (!pf) return 2;
        fprintf(pf, "%d\n", ntohs(a.sin_port));
        fclose(pf);
    }
    FILE *log = fopen(log_path, "wb");
    if (!log) { perror("plant_fast: log"); return 2; }
    int fd = accept(ls, NULL, NULL);
    if (fd < 0) { perror("plant_fast: accept"); return 2; }
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);

    bk_msg_hello_t h = {.proto_version = BK_PROTO_VERSION, .role = BK_ROLE_PLANT, .capabilities = BK_CAP_HIL,
                        .tick_hz = (uint32_t)(1000000000ull / ts_ns), .max_body = BK_PROTO_MAX_BODY};
    uint8_t hb[BK_MSG_HELLO_MAX_LEN];
    send_frame(fd, BK_MSG_HELLO, 0, 0, hb, bk_msg_hello_pack(&h, hb));

    bk_decoder_t dec;
    bk_decoder_init(&dec);
    int32_t counts[NJ];
    uint32_t tick = 0, wrong_tick = 0, invalid = 0;
    sense_counts(d, cpr, counts);
    int rc = send_sense(fd, tick, ts_ns, counts, 1) ? 4 : 0;
    uint8_t buf[65536];
    size_t have = 0, used = 0;
    while (!rc && tick < (uint64_t)ticks) {
        if (used == have) {
            struct pollfd p = {.fd = fd, .events = POLLIN};
            int pr = poll(&p, 1, timeout_ms);
            if (pr == 0) { rc = 3; break; }
            ssize_t n = recv(fd, buf, sizeof buf, 0);
            if (n <= 0) { rc = n == 0 ? 5 : 4; break; }
            have = (size_t)n;
            used = 0;
        }
        bk_frame_t f;
        bk_rx_t v;
        used += bk_decoder_feed(&dec, buf + used, have - used, &f, &v);
        if (v != BK_RX_FRAME) continue;
        if (f.type == BK_MSG_HELLO || (f.flags & BK_FLAG_REPLY)) continue;
        if (f.type == BK_MSG_PING) {
            send_frame(fd, BK_MSG_PONG, BK_FLAG_REPLY, f.seq, f.body, f.body_len);
            continue;
        }
        if (f.type != BK_MSG_HIL_ACTUATE || bk_msg_validate(f.type, f.body, f.body_len, NULL) != BK_NAK_NONE) {
            invalid++;
            continue;
        }
        bk_msg_hil_actuate_t act;
        bk_msg_hil_actuate_unpack(&act, f.body, f.body_len);
        if (act.tick != tick) { wrong_tick++; continue; }
        /* log the state sensed at `tick` with the actuation applied over [tick, tick+1) */
        uint8_t rec[4 + 6 * 8 * 2 + 6 * 4 + 6 * 2 + 1];
        size_t o = 0;
        memcpy(rec + o, &tick, 4), o += 4;
        memcpy(rec + o, d->qpos, 6 * 8), o += 48;
        memcpy(rec + o, d->qvel, 6 * 8), o += 48;
        memcpy(rec + o, counts, 24), o += 24;
        memcpy(rec + o, act.duty, 12), o += 12;
        rec[o++] = act.enable;
        fwrite(rec, 1, o, log);
        for (int j = 0; j < NJ; j++) {
            double duty = (double)act.duty[j] * (1.0 / 32768.0);
            double mask = (act.enable >> j) & 1u ? 1.0 : 0.0;
            d->ctrl[j] = duty * mask * vbus;
        }
        for (int s = 0; s < substeps; s++) mj_step(m, d);
        tick++;
        sense_counts(d, cpr, counts);
        if (tick < (uint64_t)ticks && send_sense(fd, tick, ts_ns, counts, 0)) rc = 4;
    }
    for (int j = 0; j < NJ; j++) d->ctrl[j] = 0.0; /* unpowered */
    fclose(log);
    uint32_t dropped = 0;
    for (int k = 0; k < BK_RX_DROP_COUNT; k++) dropped += dec.dropped[k];
    fprintf(stderr, "plant_fast: ticks=%u malformed=%u invalid=%u wrong_tick=%u end=%s\n", tick, dropped, invalid,
            wrong_tick, rc == 0 ? "done" : rc == 3 ? "timeout" : rc == 5 ? "disconnect" : "error");
    shutdown(fd, SHUT_RDWR);
    close(fd);
    close(ls);
    mj_deleteData(d);
    mj_deleteModel(m);
    return rc == 5 ? 0 : rc;
}
