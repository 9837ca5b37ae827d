/* COBS framing, CRC-16/CCITT-FALSE over the stuffed bytes, length trailer, and an
 * incremental decoder with per-link sequence tracking. No dynamic memory. */
#ifndef HB_FRAME_H
#define HB_FRAME_H

#include <stddef.h>
#include <stdint.h>

#include "protocol.h"

uint16_t hb_crc16(const uint8_t *data, size_t n, uint16_t crc);
/* out needs n + n / 254 + 1 bytes; returns the stuffed length */
size_t hb_cobs_encode(const uint8_t *in, size_t n, uint8_t *out);
/* returns the decoded length, or -1 for a 0x00 inside, an empty input or a truncated block */
int hb_cobs_decode(const uint8_t *in, size_t n, uint8_t *out);
/* wire (HB_MAX_WIRE_SIZE bytes) gets E | trailer | 0x00; returns its length */
size_t hb_encode_frame(uint8_t type, uint16_t seq, uint8_t boot, const uint8_t *payload, uint8_t len, uint8_t *wire);

typedef struct {
    uint8_t type;
    uint16_t seq;
    uint8_t boot;
    uint8_t len;
    const uint8_t *payload; /* points into the decoder; valid until the next feed */
} hb_frame_t;

enum { HB_DECODE_OK = 0, HB_DECODE_CRC = 1, HB_DECODE_MALFORMED = 2 };
/* piece: the bytes between two delimiters; body receives header + payload */
int hb_decode_frame(const uint8_t *piece, size_t n, uint8_t *body, hb_frame_t *frame);

typedef struct {
    uint32_t frames, crc_errors, malformed, oversize, duplicates, sequence_gaps, restarts, stale;
} hb_link_stats_t;

typedef struct {
    uint8_t buf[HB_MAX_WIRE_SIZE];
    uint8_t body[HB_MAX_STUFFED_SIZE];
    uint16_t n;
    uint8_t discarding;
    uint8_t have_last;
    uint16_t last_seq;
    uint8_t last_boot;
    uint16_t last_crc, last_stuffed; /* an exact repeat has the same E */
    uint8_t reset_type; /* IDENTIFY on a bridge: a restarted host begins again at 0 */
    hb_link_stats_t stats;
} hb_decoder_t;

void hb_decoder_init(hb_decoder_t *d, uint8_t reset_type);
void hb_decoder_reset(hb_decoder_t *d);
/* feed one byte; returns 1 when it completed an accepted frame (in *frame) */
int hb_decoder_feed(hb_decoder_t *d, uint8_t byte, hb_frame_t *frame);

/* little-endian helpers */
static inline void hb_put_u16(uint8_t *p, uint16_t v) { p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); }
static inline void hb_put_u32(uint8_t *p, uint32_t v) {
    p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); p[2] = (uint8_t)(v >> 16); p[3] = (uint8_t)(v >> 24);
}
static inline uint16_t hb_get_u16(const uint8_t *p) { return (uint16_t)(p[0] | ((uint16_t)p[1] << 8)); }
static inline uint32_t hb_get_u32(const uint8_t *p) {
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

#endif
