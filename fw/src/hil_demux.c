/* Shared-line demultiplexer (beearm/hil_demux.h): route by message type. */
#include "beearm/hil_demux.h"

bk_line_side_t bk_line_route(uint8_t type)
{
    return (type == BK_MSG_HIL_SENSE || type == BK_MSG_HIL_ACTUATE) ? BK_LINE_PLANT : BK_LINE_HOST;
}

void bk_line_demux_init(bk_line_demux_t *d)
{
    bk_decoder_init(&d->dec);
    d->frames[0] = d->frames[1] = 0;
    d->dropped = 0;
}

size_t bk_line_demux_feed(bk_line_demux_t *d, const uint8_t *data, size_t n, bk_frame_t *out,
                          bk_line_side_t *side)
{
    bk_rx_t v;
    size_t used = bk_decoder_feed(&d->dec, data, n, out, &v);
    *side = BK_LINE_NONE;
    if (v == BK_RX_FRAME) {
        *side = bk_line_route(out->type);
        d->frames[*side]++;
    } else if (v != BK_RX_NONE) {
        d->dropped++;
    }
    return used;
}
