/* CRCs of the wire protocol and of the table image.
 *
 * bk_crc16: CRC-16/CCITT-FALSE — poly 0x1021, init 0xFFFF, MSB first (no reflection),
 *           no final xor; check value 0x29B1 over ASCII "123456789".  Covers each
 *           protocol frame's type..body.
 * bk_crc32: CRC-32/ISO-HDLC — the zlib/PNG/Ethernet CRC (poly 0x04C11DB7 reflected =
 *           0xEDB88320, init and xorout 0xFFFFFFFF); check value 0xCBF43926.  Python's
 *           zlib.crc32() gives the same numbers, so host-built table images and the
 *           firmware agree.  Covers the table image.
 *
 * Both are incremental: pass the previous return value as `crc` to continue over more
 * bytes (start with BK_CRC16_INIT / 0 respectively, like zlib.crc32(data, value)).
 * Nibble-table implementations (16 entries each): small enough for the bare-metal build,
 * ~4x faster than bitwise.  `data` may be NULL only when `len` is 0. */
#ifndef BEEARM_CRC_H
#define BEEARM_CRC_H

#include <stddef.h>
#include <stdint.h>

#define BK_CRC16_INIT 0xFFFFu

uint16_t bk_crc16(uint16_t crc, const uint8_t *data, size_t len);
uint32_t bk_crc32(uint32_t crc, const uint8_t *data, size_t len);

#endif
