/* The controller's end of the HIL plant link (see hil_link.h). */
#include <string.h>

#include "hal_sil.h"
#include "hil_link.h"

void bk_hil_link_init(bk_hil_link_t *l, bk_rt_t *rt, int shared, bk_rt_tx_fn tx, void *tx_ctx)
{
    memset(l, 0, sizeof *l);
    l->rt = rt;
    l->shared = shared;
    l->tx = tx;
    l->tx_ctx = tx_ctx;
    bk_line_demux_init(&l->line);
}

static void plant_send(bk_hil_link_t *l, uint8_t type, uint8_t flags, uint16_t seq,
                       const uint8_t *body, size_t len)
{
    uint8_t wire[BK_PROTO_MAX_WIRE];
    size_t n = bk_frame_encode(type, flags, seq, body, len, wire, sizeof wire);
    if (n)
        l->tx(l->tx_ctx, wire, n);
}

static void send_hello(bk_hil_link_t *l, uint8_t flags, uint16_t seq)
{
    bk_msg_hello_t h = {.proto_version = BK_PROTO_VERSION,
                        .role = BK_ROLE_FIRMWARE,
                        .sw_version = BK_FW_VERSION,
                        .capabilities = BK_CAP_HIL,
                        .tick_hz = 1000000000u / l->rt->cfg.tick_ns,
                        .max_body = BK_PROTO_MAX_BODY};
    uint8_t body[BK_MSG_HELLO_MAX_LEN];
    plant_send(l, BK_MSG_HELLO, flags, seq, body, bk_msg_hello_pack(&h, body));
}

void bk_hil_link_hello(bk_hil_link_t *l)
{
    if (!l->shared)
        send_hello(l, 0, 0);
}

/* One plant frame; returns 1 for an accepted sense (a tick edge). */
static int plant_frame(bk_hil_link_t *l, const bk_frame_t *f)
{
    if (f->flags & BK_FLAG_REPLY) {
        l->ignored++; /* e.g. the plant's answer to our HELLO */
        return 0;
    }
    if (f->type == BK_MSG_HIL_SENSE) {
        if (bk_msg_validate(f->type, f->body, f->body_len, NULL) != BK_NAK_NONE) {
            l->ignored++; /* never tick on a snapshot that failed validation */
            return 0;
        }
        bk_msg_hil_sense_t s;
        bk_msg_hil_sense_unpack(&s, f->body, f->body_len);
        bk_osal_mutex_lock(&l->rt->lock);
        bk_hal_sil_sense(s.tick, s.sim_time_ns, s.counts, s.qerr_mask, s.flags);
        l->sense_tick = s.tick; /* paced: read by the control task, so under the lock too */
        l->have_sense = 1;
        bk_osal_mutex_unlock(&l->rt->lock);
        l->senses++;
        return 1;
    }
    if (!l->shared && f->type == BK_MSG_HELLO) {
        send_hello(l, BK_FLAG_REPLY, f->seq);
    } else if (!l->shared && f->type == BK_MSG_PING) {
        plant_send(l, BK_MSG_PONG, BK_FLAG_REPLY, f->seq, f->body, f->body_len);
    } else {
        l->ignored++; /* HIL_ACTUATE from the plant, NAKs, commands: not ours to act on */
    }
    return 0;
}

size_t bk_hil_link_bytes(bk_hil_link_t *l, const uint8_t *data, size_t n, int *sensed)
{
    size_t used = 0;
    *sensed = 0;
    while (used < n && !*sensed) {
        bk_frame_t f;
        bk_line_side_t side;
        uint32_t before = l->line.dropped;
        used += bk_line_demux_feed(&l->line, data + used, n - used, &f, &side);
        if (l->line.dropped != before) {
            bk_osal_mutex_lock(&l->rt->lock);
            if (l->shared)
                l->rt->host_dropped++;
            else
                l->rt->plant_dropped = l->line.dropped;
            bk_osal_mutex_unlock(&l->rt->lock);
        }
        if (side == BK_LINE_NONE)
            continue;
        if (l->shared && side == BK_LINE_HOST)
            bk_rt_host_frame(l->rt, &f);
        else
            *sensed = plant_frame(l, &f);
    }
    return used;
}

void bk_hil_link_actuate(bk_hil_link_t *l, int zero)
{
    bk_msg_hil_actuate_t a;
    memset(&a, 0, sizeof a);
    bk_osal_mutex_lock(&l->rt->lock);
    a.tick = l->sense_tick;
    if (!zero)
        bk_hal_sil_actuation(a.duty, &a.enable);
    bk_osal_mutex_unlock(&l->rt->lock);
    uint8_t body[BK_MSG_HIL_ACTUATE_MAX_LEN];
    plant_send(l, BK_MSG_HIL_ACTUATE, 0, (uint16_t)a.tick, body, bk_msg_hil_actuate_pack(&a, body));
}
