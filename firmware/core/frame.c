#include "frame.h"

#include <string.h>

/* CRC-16/CCITT-FALSE: poly 0x1021, MSB first, no reflection, no final xor. A nibble
 * table (32 bytes) instead of 8 shifts per byte: a 1 kHz FSR stream costs an 8-bit MCU
 * about a quarter of the cycles of the bitwise loop. nibble_crc[i] = CRC of i << 12. */
static const uint16_t nibble_crc[16] = {
    0x0000, 0x1021, 0x2042, 0x3063, 0x4084, 0x50A5, 0x60C6, 0x70E7,
    0x8108, 0x9129, 0xA14A, 0xB16B, 0xC18C, 0xD1AD, 0xE1CE, 0xF1EF,
};

uint16_t hb_crc16(const uint8_t *data, size_t n, uint16_t crc) {
    for (size_t i = 0; i < n; i++) {
        crc = (uint16_t)((crc << 4) ^ nibble_crc[(crc >> 12) ^ (data[i] >> 4)]);
        crc = (uint16_t)((crc << 4) ^ nibble_crc[(crc >> 12) ^ (data[i] & 0x0F)]);
    }
    return crc;
}

size_t hb_cobs_encode(const uint8_t *in, size_t n, uint8_t *out) {
    size_t code_at = 0, o = 1;
    uint8_t code = 1;
    for (size_t i = 0; i < n; i++) {
        if (in[i] == 0) {
            out[code_at] = code;
            code_at = o++;
            code = 1;
        } else {
            out[o++] = in[i];
            if (++code == 0xFF) { /* 254 non-zero bytes: a block with no implied zero */
                out[code_at] = code;
                code_at = o++;
                code = 1;
            }
        }
    }
    out[code_at] = code;
    return o;
}

int hb_cobs_decode(const uint8_t *in, size_t n, uint8_t *out) {
    size_t i = 0, o = 0;
    if (n == 0) return -1;
    while (i < n) {
        uint8_t code = in[i];
        if (code == 0 || i + code > n) return -1;
        for (size_t k = 1; k < code; k++) {
            if (in[i + k] == 0) return -1;
            out[o++] = in[i + k];
        }
        i += code;
        if (i < n && code != 0xFF) out[o++] = 0;
    }
    return (int)o;
}

size_t hb_encode_frame(uint8_t type, uint16_t seq, uint8_t boot, const uint8_t *payload, uint8_t len, uint8_t *wire) {
    uint8_t body[HB_HEADER_SIZE + HB_MAX_PAYLOAD];
    body[0] = HB_PROTOCOL_VERSION;
    body[1] = type;
    hb_put_u16(body + 2, seq);
    body[4] = boot;
    body[5] = len;
    if (len) memcpy(body + HB_HEADER_SIZE, payload, len);
    size_t e = hb_cobs_encode(body, HB_HEADER_SIZE + (size_t)len, wire);
    uint32_t value = ((uint32_t)hb_crc16(wire, e, 0xFFFF) << 12) | (uint32_t)e;
    wire[e] = (uint8_t)(0x80 | ((value >> 21) & 0x7F));
    wire[e + 1] = (uint8_t)(0x80 | ((value >> 14) & 0x7F));
    wire[e + 2] = (uint8_t)(0x80 | ((value >> 7) & 0x7F));
    wire[e + 3] = (uint8_t)(0x80 | (value & 0x7F));
    wire[e + 4] = 0;
    return e + HB_TRAILER_SIZE + 1;
}

int hb_decode_frame(const uint8_t *piece, size_t n, uint8_t *body, hb_frame_t *frame) {
    if (n < HB_TRAILER_SIZE + 2 || n > HB_MAX_STUFFED_SIZE + HB_TRAILER_SIZE) return HB_DECODE_MALFORMED;
    uint32_t value = 0;
    for (size_t i = n - HB_TRAILER_SIZE; i < n; i++) {
        if (!(piece[i] & 0x80)) return HB_DECODE_MALFORMED;
        value = (value << 7) | (piece[i] & 0x7F);
    }
    size_t e = n - HB_TRAILER_SIZE;
    if ((value & 0xFFF) != e) return HB_DECODE_MALFORMED; /* truncated or merged */
    if ((value >> 12) != hb_crc16(piece, e, 0xFFFF)) return HB_DECODE_CRC;
    int m = hb_cobs_decode(piece, e, body);
    if (m < HB_HEADER_SIZE) return HB_DECODE_MALFORMED;
    if (body[0] != HB_PROTOCOL_VERSION || body[5] != (size_t)m - HB_HEADER_SIZE) return HB_DECODE_MALFORMED;
    frame->type = body[1];
    frame->seq = hb_get_u16(body + 2);
    frame->boot = body[4];
    frame->len = body[5];
    frame->payload = body + HB_HEADER_SIZE;
    return HB_DECODE_OK;
}

void hb_decoder_init(hb_decoder_t *d, uint8_t reset_type) {
    memset(d, 0, sizeof *d);
    d->reset_type = reset_type;
}

void hb_decoder_reset(hb_decoder_t *d) {
    d->n = 0;
    d->discarding = 0;
    d->have_last = 0;
}

static int accept(hb_decoder_t *d, hb_frame_t *f) {
    int r = hb_decode_frame(d->buf, d->n, d->body, f);
    if (r == HB_DECODE_CRC) { d->stats.crc_errors++; return 0; }
    if (r != HB_DECODE_OK) { d->stats.malformed++; return 0; }
    uint16_t stuffed = (uint16_t)(d->n - HB_TRAILER_SIZE);
    uint16_t crc = hb_crc16(d->buf, stuffed, 0xFFFF);
    if (d->have_last) {
        if (crc == d->last_crc && stuffed == d->last_stuffed) { d->stats.duplicates++; return 0; }
        uint8_t boot_ahead = (uint8_t)(f->boot - d->last_boot);
        if (boot_ahead && (boot_ahead < 0x80 || f->type == d->reset_type)) {
            /* the sender booted again: its own evidence (a HELLO even with a lower
             * counter: a reflashed bridge whose EEPROM was erased starts again at 0) */
            d->stats.restarts++;
        } else if (boot_ahead) {
            d->stats.stale++; /* a frame of an earlier boot, replayed */
            return 0;
        } else {
            uint16_t ahead = (uint16_t)(f->seq - d->last_seq);
            int forward = ahead != 0 && ahead < 0x8000;
            if (f->type == d->reset_type) {
                if (!forward) d->stats.restarts++;
            } else if (ahead == 0 || (uint16_t)(0u - ahead) <= HB_DUPLICATE_WINDOW) {
                d->stats.duplicates++;
                return 0;
            } else if (forward) {
                d->stats.sequence_gaps += (uint32_t)(ahead - 1);
            } else {
                d->stats.stale++; /* far behind, same boot: an old frame */
                return 0;
            }
        }
    }
    d->have_last = 1;
    d->last_seq = f->seq;
    d->last_boot = f->boot;
    d->last_crc = crc;
    d->last_stuffed = stuffed;
    d->stats.frames++;
    return 1;
}

int hb_decoder_feed(hb_decoder_t *d, uint8_t byte, hb_frame_t *frame) {
    if (byte != 0) {
        if (d->discarding) return 0;
        if (d->n >= HB_MAX_WIRE_SIZE - 1) { /* no delimiter for longer than any frame */
            d->stats.oversize++;
            d->discarding = 1;
            d->n = 0;
            return 0;
        }
        d->buf[d->n++] = byte;
        return 0;
    }
    if (d->discarding) { d->discarding = 0; return 0; }
    if (d->n == 0) return 0; /* idle delimiters */
    int ok = accept(d, frame);
    d->n = 0;
    return ok;
}
