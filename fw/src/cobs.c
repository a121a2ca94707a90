/* COBS encode/decode over caller buffers (rules and limits in beearm/cobs.h). */
#include "beearm/cobs.h"

size_t bk_cobs_encode(const uint8_t *src, size_t n, uint8_t *dst, size_t cap)
{
    if (cap == 0)
        return 0;
    size_t code_at = 0, out = 1;
    uint8_t code = 1;
    for (size_t i = 0; i < n; i++) {
        if (src[i] == 0) {
            dst[code_at] = code;
            if (out >= cap)
                return 0;
            code_at = out++;
            code = 1;
        } else {
            if (out >= cap)
                return 0;
            dst[out++] = src[i];
            code++;
            /* A full block carries no implied zero; open a new one only if data follows. */
            if (code == 0xFFu && i + 1 < n) {
                dst[code_at] = code;
                if (out >= cap)
                    return 0;
                code_at = out++;
                code = 1;
            }
        }
    }
    dst[code_at] = code;
    return out;
}

int bk_cobs_decode(const uint8_t *src, size_t n, uint8_t *dst, size_t cap, size_t *out_len)
{
    size_t i = 0, out = 0;
    while (i < n) {
        uint8_t code = src[i++];
        if (code == 0 || (size_t)code - 1u > n - i)
            return -1;
        for (uint8_t k = 1; k < code; k++) {
            if (src[i] == 0)
                return -1;
            if (out >= cap)
                return -2;
            dst[out++] = src[i++];
        }
        if (code != 0xFFu && i < n) {
            if (out >= cap)
                return -2;
            dst[out++] = 0;
        }
    }
    *out_len = out;
    return 0;
}
