/* fw-host: the firmware runtime on Linux, as the software-in-the-loop controller.
 *
 *   build/fw-host --plant tcp://127.0.0.1:5600|shared [--listen PORT] [--serial PATH|pty]
 *                 [--paced] [--tick-us 1000] [--kind fopid|fuzzy-pid|pid]
 *                 [--telemetry-every N] [--port-file FILE] [--lockstep-timeout-ms 50]
 *
 * The same runtime (fw/runtime) and control core as the board, with the SIL HAL: the
 * plant's HIL sense frames are the FPGA tick and encoder snapshot, PWM state goes back
 * as HIL actuate.  Tasks (OSAL, POSIX backend):
 *   control  (highest)  lockstep: waits for each HIL sense (the plant owns the clock),
 *                       runs one tick, answers HIL actuate.  If no sense arrives within
 *                       --lockstep-timeout-ms the tick runs without a fresh snapshot, so
 *                       a silent plant becomes FAULT LINK_LOSS after LINK_TIMEOUT_TICKS
 *                       such ticks (drives off).
 *                       paced: absolute-deadline clock_nanosleep every tick period; the
 *                       latest sense (read by the plant reader task) is the snapshot.
 *   link     one reader and one writer per host link (up to TCP_CLIENTS clients on
 *            127.0.0.1:PORT at once, and/or a serial device / pseudo-terminal); frames
 *            from any link are commands; an answer (REPLY) goes back to the link the
 *            request came from only, telemetry and fault records go to all links.  Writers drain queues, so the control
 *            task never blocks on a slow link (a full queue drops and counts).
 * Plant link: fw/runtime/hil_link.c (the board's HIL image runs the same code).
 *   --plant tcp://HOST:PORT  a dedicated TCP connection to the plant server;
 *   --plant shared           the plant's frames travel on the --serial line with the host
 *                            link, as on a board with one UART: the control task reads the
 *                            line (one decoder, frames routed by type: HIL_SENSE → plant,
 *                            the rest → commands) and the actuation is queued on the
 *                            line's writer behind that tick's telemetry.  The host side
 *                            is host/beearm/wire/mux.py.  A closed peer cannot be seen on a serial
 *                            line: a silent plant is LINK_LOSS after LINK_TIMEOUT_TICKS
 *                            lockstep timeouts.
 * SIGINT/SIGTERM: drives off, a final zero actuation and telemetry record, clean exit.
 * A closed plant link is a LINK_LOSS fault like on the board (the loop keeps running,
 * drives off); --exit-with-plant makes it a clean shutdown instead, for SIL runs. */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>
#include <arpa/inet.h>

#include "beearm/cobs.h"
#include "beearm/gen/fw_params.h"
#include "beearm/osal.h"
#include "beearm/protocol.h"
#include "hal_sil.h"
#include "hil_link.h"
#include "runtime.h"

int bk_osal_posix_realtime(void);

#define TCP_CLIENTS 3 /* e.g. a HIL runner, a flash tool and a telemetry viewer at once */
#define MAX_LINKS (TCP_CLIENTS + 1)
#define TXQ_LEN 512

typedef struct {
    uint16_t len;
    uint8_t wire[BK_PROTO_MAX_WIRE];
} txitem_t;

typedef struct {
    int fd;
    int is_tcp; /* a TCP slot: after a disconnect it waits for the next client */
    volatile int alive;
    const char *name;
    bk_osal_queue_t q;
    txitem_t storage[TXQ_LEN];
    bk_osal_task_t reader, writer;
    bk_decoder_t dec;
    uint32_t tx_dropped;
    int has_reader;
} link_t;

static volatile sig_atomic_t stop_flag;
static volatile int writers_stop; /* set after the final frames were queued */
static bk_rt_t rt;
static link_t links[MAX_LINKS];
static int n_links;
static int listen_fd = -1;
static int plant_fd = -1; /* the plant socket, or the serial fd of a shared line */
static bk_osal_mutex_t plant_tx_lock;
static bk_hil_link_t hil;
static link_t *shared_link; /* --plant shared: the serial link that carries the plant too */
static volatile int plant_have_sense;
static int opt_paced, opt_exit_with_plant;
static uint32_t opt_tick_us = 1000, opt_lockstep_timeout_ms = 50;

static void on_signal(int sig)
{
    (void)sig;
    stop_flag = 1;
}

static void die(const char *msg)
{
    fprintf(stderr, "fw-host: %s\n", msg);
    exit(2);
}

static int write_all(int fd, const uint8_t *p, size_t n)
{
    while (n) {
        ssize_t w = write(fd, p, n);
        if (w < 0 && errno == EINTR)
            continue;
        if (w <= 0)
            return -1;
        p += w;
        n -= (size_t)w;
    }
    return 0;
}

/* ---- host links ------------------------------------------------------------------- */

/* The link whose bytes this thread is handling (its reader task sets it around
 * bk_rt_host_bytes): the answers the runtime sends meanwhile go to that link alone, so
 * clients on other links never see them (they may use the same sequence numbers). */
static _Thread_local link_t *replying_link;

static int is_reply(const uint8_t *wire, size_t len)
{
    uint8_t raw[BK_PROTO_MAX_RAW];
    size_t n = 0;
    if (len < 2 || bk_cobs_decode(wire, len - 1, raw, sizeof raw, &n) != 0 || n < 2)
        return 0;
    return (raw[1] & BK_FLAG_REPLY) != 0;
}

static void host_tx(void *ctx, const uint8_t *wire, size_t len)
{
    (void)ctx;
    txitem_t it;
    it.len = (uint16_t)len;
    memcpy(it.wire, wire, len);
    link_t *only = replying_link && is_reply(wire, len) ? replying_link : NULL;
    for (int i = 0; i < n_links; i++) {
        if (!links[i].alive || (only && &links[i] != only))
            continue;
        if (bk_osal_queue_send(&links[i].q, &it, 0) != BK_OSAL_OK)
            links[i].tx_dropped++;
    }
}

static void writer_task(void *arg)
{
    link_t *l = arg;
    txitem_t it;
    for (;;) {
        /* After the stop, drain what is queued (final telemetry) and leave. */
        if (bk_osal_queue_recv(&l->q, &it, writers_stop ? 0 : 20000000u) != BK_OSAL_OK) {
            if (writers_stop)
                break;
            continue;
        }
        if (l->alive && l->fd >= 0 && write_all(l->fd, it.wire, it.len) < 0)
            l->alive = 0;
    }
}

static void reader_task(void *arg)
{
    link_t *l = arg;
    uint8_t buf[4096];
    while (!stop_flag) {
        if (l->fd < 0) { /* TCP link waiting for a client */
            struct pollfd p = {.fd = listen_fd, .events = POLLIN};
            if (poll(&p, 1, 50) <= 0)
                continue;
            int c = accept(listen_fd, NULL, NULL); /* non-blocking: another slot may win */
            if (c < 0)
                continue;
            fcntl(c, F_SETFL, fcntl(c, F_GETFL) & ~O_NONBLOCK);
            int one = 1;
            setsockopt(c, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
            bk_decoder_init(&l->dec);
            l->fd = c;
            /* Greet the new client first, on its own connection only (docs/protocol.md):
             * written before the link goes alive, so no broadcast frame precedes it. */
            uint8_t hello[BK_PROTO_MAX_WIRE];
            size_t hn = bk_rt_hello_wire(&rt, hello, sizeof hello);
            if (hn && write_all(c, hello, hn) < 0) {
                close(c);
                l->fd = -1;
                continue;
            }
            l->alive = 1;
            continue;
        }
        struct pollfd p = {.fd = l->fd, .events = POLLIN};
        int pr = poll(&p, 1, 50);
        if (pr <= 0)
            continue;
        ssize_t n = read(l->fd, buf, sizeof buf);
        if (n <= 0) {
            if (n < 0 && (errno == EINTR || errno == EAGAIN))
                continue;
            /* peer gone: a TCP link waits for the next client; a serial link for data */
            l->alive = 0;
            if (l->is_tcp) {
                close(l->fd);
                l->fd = -1;
            } else {
                bk_osal_sleep_until(bk_osal_now_ns() + 20000000u);
                l->alive = 1;
            }
            continue;
        }
        replying_link = l;
        bk_rt_host_bytes(&rt, &l->dec, buf, (size_t)n);
        replying_link = NULL;
    }
}

/* with_reader = 0: a shared line, read by the plant poll (one decoder for the line). */
static void link_start(link_t *l, const char *name, int fd, int is_tcp, int with_reader)
{
    static uint8_t stacks[MAX_LINKS][2][256 * 1024];
    int idx = (int)(l - links);
    l->name = name;
    l->is_tcp = is_tcp;
    l->fd = fd;
    l->alive = fd >= 0;
    bk_decoder_init(&l->dec);
    if (bk_osal_queue_init(&l->q, l->storage, sizeof(txitem_t), TXQ_LEN))
        die("queue init failed");
    if (with_reader)
        bk_osal_task_start(&l->reader, "link-rx", reader_task, l, BK_PRIO_LINK, stacks[idx][0],
                           sizeof stacks[idx][0]);
    l->has_reader = with_reader;
    bk_osal_task_start(&l->writer, "link-tx", writer_task, l, BK_PRIO_LINK, stacks[idx][1],
                       sizeof stacks[idx][1]);
}

/* "--serial pty": make a pseudo-terminal and serve the link on its master side; the
 * slave's path (printed, and written to --pty-file) is what a host opens as the
 * board's serial port (e.g. `beearm flash --port /dev/pts/N`). */
static int open_pty(const char *pty_file)
{
    int fd = posix_openpt(O_RDWR | O_NOCTTY);
    if (fd < 0 || grantpt(fd) || unlockpt(fd))
        return -1;
    const char *name = ptsname(fd);
    if (!name)
        return -1;
    struct termios t;
    if (tcgetattr(fd, &t) == 0) {
        cfmakeraw(&t);
        tcsetattr(fd, TCSANOW, &t);
    }
    fprintf(stderr, "fw-host: serial link on %s\n", name);
    if (pty_file) {
        FILE *pf = fopen(pty_file, "w");
        if (!pf)
            return -1;
        fprintf(pf, "%s\n", name);
        fclose(pf);
    }
    return fd;
}

static int open_serial(const char *path)
{
    int fd = open(path, O_RDWR | O_NOCTTY);
    if (fd < 0)
        return -1;
    struct termios t;
    if (tcgetattr(fd, &t) == 0) {
        cfmakeraw(&t);
        cfsetispeed(&t, B115200);
        cfsetospeed(&t, B115200);
        tcsetattr(fd, TCSANOW, &t);
    }
    return fd;
}

static int open_listen(int port, int *bound_port)
{
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0)
        return -1;
    int one = 1;
    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK); /* 127.0.0.1 only */
    a.sin_port = htons((uint16_t)port);
    if (bind(fd, (struct sockaddr *)&a, sizeof a) < 0 || listen(fd, TCP_CLIENTS) < 0) {
        close(fd);
        return -1;
    }
    socklen_t al = sizeof a;
    getsockname(fd, (struct sockaddr *)&a, &al);
    *bound_port = ntohs(a.sin_port);
    return fd;
}

/* ---- plant link ------------------------------------------------------------------- */

static int connect_plant(const char *url)
{
    const char *p = strncmp(url, "tcp://", 6) == 0 ? url + 6 : url;
    char host[64];
    const char *colon = strrchr(p, ':');
    if (!colon || (size_t)(colon - p) >= sizeof host)
        return -1;
    memcpy(host, p, (size_t)(colon - p));
    host[colon - p] = 0;
    int port = atoi(colon + 1);
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_port = htons((uint16_t)port);
    if (inet_pton(AF_INET, host, &a.sin_addr) != 1)
        return -1;
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0)
        return -1;
    for (int tries = 0; tries < 100; tries++) { /* the plant may still be starting */
        if (connect(fd, (struct sockaddr *)&a, sizeof a) == 0) {
            int one = 1;
            setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
            return fd;
        }
        close(fd);
        fd = socket(AF_INET, SOCK_STREAM, 0);
        bk_osal_sleep_until(bk_osal_now_ns() + 50000000u);
    }
    close(fd);
    return -1;
}

/* Plant-bound frames: straight to the plant socket, or, on a shared line, into the
 * serial link's transmit queue behind the host frames already queued (one FIFO keeps
 * whole frames in order: a tick's telemetry, then its actuation). */
static void plant_tx(void *ctx, const uint8_t *wire, size_t len)
{
    (void)ctx;
    if (shared_link) {
        txitem_t it;
        it.len = (uint16_t)len;
        memcpy(it.wire, wire, len);
        if (bk_osal_queue_send(&shared_link->q, &it, 0) != BK_OSAL_OK)
            shared_link->tx_dropped++;
        return;
    }
    bk_osal_mutex_lock(&plant_tx_lock);
    if (plant_fd >= 0 && write_all(plant_fd, wire, len) < 0) {
        close(plant_fd);
        plant_fd = -1; /* the plant is gone: ticks continue unfed → LINK_LOSS */
    }
    bk_osal_mutex_unlock(&plant_tx_lock);
}

/* Read plant bytes (or the shared line's) for up to timeout_ms; returns 1 when a sense
 * arrived.  Bytes after the sense stay buffered for the next call. */
static int plant_poll(int timeout_ms)
{
    static uint8_t buf[8192];
    static size_t have, used;
    uint64_t deadline = bk_osal_now_ns() + (uint64_t)timeout_ms * 1000000u;
    for (;;) {
        while (used < have) {
            int sensed;
            used += bk_hil_link_bytes(&hil, buf + used, have - used, &sensed);
            if (sensed) {
                plant_have_sense = 1;
                return 1;
            }
        }
        have = used = 0;
        if (stop_flag)
            return 0;
        if (plant_fd < 0) {
            /* No plant: the loop ticks unfed once per timeout (→ LINK_LOSS), but a stop
             * request must not wait out the whole (lockstep: 1 s) timeout. */
            uint64_t now = bk_osal_now_ns();
            while (!stop_flag && now < deadline) {
                uint64_t slice = now + 10000000u;
                bk_osal_sleep_until(slice < deadline ? slice : deadline);
                now = bk_osal_now_ns();
            }
            return 0;
        }
        uint64_t now = bk_osal_now_ns();
        if (now >= deadline)
            return 0;
        struct pollfd p = {.fd = plant_fd, .events = POLLIN};
        int pr = poll(&p, 1, (int)((deadline - now) / 1000000u) + 1);
        if (pr <= 0)
            continue;
        ssize_t n = read(plant_fd, buf, sizeof buf);
        if (n <= 0) {
            if (n < 0 && errno == EINTR)
                continue;
            if (shared_link) {
                /* a serial line has no end: nobody on the other side (a pty not opened
                 * yet or closed again) is silence, which the supervisor turns into
                 * LINK_LOSS; poll() reports the hang-up at once, so do not spin */
                bk_osal_sleep_until(bk_osal_now_ns() + 10000000u);
                continue;
            }
            bk_osal_mutex_lock(&plant_tx_lock);
            close(plant_fd);
            plant_fd = -1;
            bk_osal_mutex_unlock(&plant_tx_lock);
            fprintf(stderr, "fw-host: plant link closed\n");
            if (opt_exit_with_plant)
                stop_flag = 1; /* SIL run over: clean shutdown */
            continue;
        }
        if (shared_link)
            shared_link->alive = 1; /* someone is there again */
        have = (size_t)n;
    }
}

static void send_actuation(int zero)
{
    bk_hil_link_actuate(&hil, zero);
}

static void plant_reader_task(void *arg)
{
    (void)arg;
    while (!stop_flag)
        plant_poll(20);
}

static void control_task(void *arg)
{
    (void)arg;
    uint64_t period = (uint64_t)opt_tick_us * 1000u;
    uint64_t next = bk_osal_now_ns() + period;
    while (!stop_flag) {
        if (!opt_paced) {
            int got = plant_poll((int)opt_lockstep_timeout_ms);
            if (stop_flag)
                break;
            bk_rt_tick(&rt, 0);
            if (got)
                send_actuation(0);
        } else {
            bk_osal_sleep_until(next);
            bk_rt_tick(&rt, next);
            if (plant_have_sense)
                send_actuation(0);
            next += period;
            uint64_t now = bk_osal_now_ns();
            if (now > next + period)
                next = now + period; /* fell behind: resynchronise */
        }
    }
}

static void usage(int code)
{
    fprintf(code ? stderr : stdout,
            "usage: fw-host --plant tcp://127.0.0.1:PORT|shared [--listen PORT] [--serial "
            "PATH|pty] [--paced]\n"
            "               [--tick-us US] [--kind fopid|fuzzy-pid|pid] [--telemetry-every N]\n"
            "               [--port-file FILE] [--pty-file FILE] [--lockstep-timeout-ms MS]\n"
            "               [--exit-with-plant] [--home Q1,...,Q6] [--home-down MASK]\n");
    if (!code)
        printf(
            "\nThe firmware runtime on Linux: the software-in-the-loop controller "
            "(docs/runtime.md).\n"
            "  --plant URL            tcp://HOST:PORT of the plant server, or 'shared' (the plant\n"
            "                         talks on the --serial line, as on a board with one UART)\n"
            "  --listen PORT          host link on 127.0.0.1:PORT (0: any free port)\n"
            "  --serial PATH|pty      host link on a serial device, or a new pseudo-terminal\n"
            "  --paced                real-time paced ticks (default: lockstep with the plant)\n"
            "  --tick-us US           control period, 100..100000 us (default 1000)\n"
            "  --kind KIND            compiled-in table to boot with (default fopid)\n"
            "  --telemetry-every N    ticks between telemetry records (default 10, 0: none)\n"
            "  --port-file FILE       write the bound --listen port to FILE\n"
            "  --pty-file FILE        write the pseudo-terminal's path to FILE\n"
            "  --lockstep-timeout-ms MS  tick without a sense after MS (default 50)\n"
            "  --exit-with-plant      a closed plant link ends the run (else LINK_LOSS)\n"
            "  --home Q1,...,Q6       incremental encoders: the power-up pose (rad); the first\n"
            "                         arming homes every joint on its index (homing.h)\n"
            "  --home-down MASK       joints (bit j) whose homing sweep goes downward (default 0)\n"
            "  -h, --help             this text\n"
            "Exit status: 0 clean stop (SIGINT/SIGTERM, plant gone with --exit-with-plant),\n"
            "2 bad arguments or start-up failure.\n");
    exit(code);
}

int main(int argc, char **argv)
{
    const char *plant_url = NULL, *serial_path = NULL, *port_file = NULL, *pty_file = NULL;
    int listen_port = -1;
    uint32_t kind = BK_TABLE_KIND_FOPID, telemetry_every = 10;
    static int32_t home_q[BK_ARM_JOINTS];
    int home = 0;
    uint8_t home_down = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "-h") || !strcmp(a, "--help"))
            usage(0);
        else if (!strcmp(a, "--plant") && v)
            plant_url = argv[++i];
        else if (!strcmp(a, "--listen") && v)
            listen_port = atoi(argv[++i]);
        else if (!strcmp(a, "--serial") && v)
            serial_path = argv[++i];
        else if (!strcmp(a, "--port-file") && v)
            port_file = argv[++i];
        else if (!strcmp(a, "--pty-file") && v)
            pty_file = argv[++i];
        else if (!strcmp(a, "--paced"))
            opt_paced = 1;
        else if (!strcmp(a, "--lockstep"))
            opt_paced = 0;
        else if (!strcmp(a, "--exit-with-plant"))
            opt_exit_with_plant = 1;
        else if (!strcmp(a, "--home") && v) {
            const char *p = argv[++i];
            for (int j = 0; j < BK_ARM_JOINTS; j++) {
                char *e;
                home_q[j] = (int32_t)lround(strtod(p, &e) * 65536.0);
                if (e == p || (j < BK_ARM_JOINTS - 1 && *e != ','))
                    usage(2);
                p = e + 1;
            }
            home = 1;
        } else if (!strcmp(a, "--home-down") && v)
            home_down = (uint8_t)strtoul(argv[++i], NULL, 0);
        else if (!strcmp(a, "--tick-us") && v)
            opt_tick_us = (uint32_t)atoi(argv[++i]);
        else if (!strcmp(a, "--telemetry-every") && v)
            telemetry_every = (uint32_t)atoi(argv[++i]);
        else if (!strcmp(a, "--lockstep-timeout-ms") && v)
            opt_lockstep_timeout_ms = (uint32_t)atoi(argv[++i]);
        else if (!strcmp(a, "--kind") && v) {
            const char *k = argv[++i];
            kind = !strcmp(k, "pid")         ? BK_TABLE_KIND_PID
                   : !strcmp(k, "fuzzy-pid") ? BK_TABLE_KIND_FUZZY_PID
                   : !strcmp(k, "fopid")     ? BK_TABLE_KIND_FOPID
                                             : 0;
            if (!kind)
                usage(2);
        } else
            usage(2);
    }
    int plant_shared = plant_url && !strcmp(plant_url, "shared");
    if (plant_shared && (!serial_path || opt_exit_with_plant)) {
        fprintf(stderr, "fw-host: --plant shared needs --serial (the line it shares) and cannot "
                        "end with the plant "
                        "(a serial line has no end: a silent plant is LINK_LOSS)\n");
        usage(2);
    }
    if (!plant_url || opt_tick_us < 100 || opt_tick_us > 100000 || opt_lockstep_timeout_ms < 1)
        usage(2);

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);

    bk_hal_sil_reset();
    bk_rt_config_t cfg = {.tick_ns = opt_tick_us * 1000u,
                          .boot_kind = kind,
                          .telemetry_every = telemetry_every,
                          .host_tx = host_tx,
                          .host_ctx = NULL,
                          .home_boot_q = home ? home_q : NULL,
                          .home_down_mask = home_down};
    int rc = bk_rt_init(&rt, &cfg);
    if (rc) {
        fprintf(stderr, "fw-host: runtime init failed (%d): %s\n", rc,
                rc == -3 ? "the compiled-in table was designed for another tick period"
                         : "see runtime.c");
        return 2;
    }
    bk_osal_mutex_init(&plant_tx_lock);

    if (listen_port >= 0) {
        int bound = 0;
        listen_fd = open_listen(listen_port, &bound);
        if (listen_fd < 0)
            die("cannot listen on 127.0.0.1");
        fcntl(listen_fd, F_SETFL, fcntl(listen_fd, F_GETFL) | O_NONBLOCK);
        for (int c = 0; c < TCP_CLIENTS; c++)
            link_start(&links[n_links++], "tcp", -1, 1, 1);
        if (port_file) {
            FILE *pf = fopen(port_file, "w");
            if (!pf)
                die("cannot write --port-file");
            fprintf(pf, "%d\n", bound);
            fclose(pf);
        }
        fprintf(stderr, "fw-host: host link on 127.0.0.1:%d\n", bound);
    }
    if (serial_path) {
        int fd = !strcmp(serial_path, "pty") ? open_pty(pty_file) : open_serial(serial_path);
        if (fd < 0)
            die("cannot open --serial device");
        link_t *l = &links[n_links++];
        link_start(l, "serial", fd, 0, !plant_shared);
        if (plant_shared) {
            shared_link = l;
            plant_fd = fd;
        }
    }

    if (!plant_shared) {
        plant_fd = connect_plant(plant_url);
        if (plant_fd < 0)
            die("cannot connect to the plant");
    }
    bk_hil_link_init(&hil, &rt, plant_shared, plant_tx, NULL);
    bk_hil_link_hello(&hil);
    fprintf(stderr, "fw-host: %s, %u us tick, %s scheduling\n", opt_paced ? "paced" : "lockstep",
            opt_tick_us, bk_osal_posix_realtime() ? "SCHED_FIFO" : "ordinary (not real-time)");

    static uint8_t stack_ctrl[512 * 1024], stack_plant[256 * 1024];
    bk_osal_task_t ctrl, preader;
    if (opt_paced)
        bk_osal_task_start(&preader, "plant-rx", plant_reader_task, NULL, BK_PRIO_LINK, stack_plant,
                           sizeof stack_plant);
    bk_osal_task_start(&ctrl, "control", control_task, NULL, BK_PRIO_CONTROL, stack_ctrl,
                       sizeof stack_ctrl);
    bk_osal_task_join(&ctrl);
    if (opt_paced)
        bk_osal_task_join(&preader);

    bk_rt_shutdown(&rt);
    if (plant_have_sense)
        send_actuation(1);
    if (plant_fd >= 0 && !shared_link)
        shutdown(plant_fd, SHUT_WR);
    writers_stop = 1;
    for (int i = 0; i < n_links; i++) {
        if (links[i].has_reader)
            bk_osal_task_join(&links[i].reader);
        bk_osal_task_join(&links[i].writer);
    }
    fprintf(stderr, "fw-host: stopped after %u ticks, drives off\n", rt.tick);
    return 0;
}

/* Platform parameters (runtime.h): Linux has no Cortex-A9 registers to show and PEEK
 * loads nothing, so fw-host answers none of them (they read 0). */
int bk_port_param(uint32_t id, const int32_t *params_rw, int32_t *v)
{
    (void)id;
    (void)params_rw;
    (void)v;
    return 0;
}
