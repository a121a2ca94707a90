/* Consistent Overhead Byte Stuffing (Cheshire & Baker, IEEE/ACM ToN 1999).
 *
 * COBS rewrites a byte string so that it contains no 0x00, at a cost of one byte per
 * started 254-byte run (BK_COBS_MAX_ENCODED): each block of up to 254 non-zero bytes is
 * prefixed with (its length + 1); a code byte below 0xFF stands for a zero after its
 * block, 0xFF for none (a full block).  The protocol then ends every frame in 0x00.
 * These are one-shot helpers over caller buffers; the stream decoder in protocol.c
 * undoes COBS incrementally with the same rules.  No allocation; never writes past
 * `cap`. */
#ifndef BEEARM_COBS_H
#define BEEARM_COBS_H

#include <stddef.h>
#include <stdint.h>

#define BK_COBS_MAX_ENCODED(n) ((n) + (n) / 254u + 1u)

/* Encode src[0..n) into dst (no delimiter).  Returns the encoded length (>= 1), or 0 if
 * it would not fit in cap bytes (dst contents then unspecified). */
size_t bk_cobs_encode(const uint8_t *src, size_t n, uint8_t *dst, size_t cap);

/* Decode one COBS frame src[0..n) (delimiter excluded) into dst.  Returns 0 and sets
 * *out_len, or -1 if the input holds a 0x00 or a block runs past its end, -2 if the
 * output would exceed cap. */
int bk_cobs_decode(const uint8_t *src, size_t n, uint8_t *dst, size_t cap, size_t *out_len);

#endif
