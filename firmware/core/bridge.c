#include "bridge.h"

#include <string.h>

void hb_bridge_send(hb_bridge_t *b, uint8_t type, const uint8_t *payload, uint8_t len) {
    size_t n = hb_encode_frame(type, b->seq, b->boot, payload, len, b->wire);
    b->seq++;
    b->hal->uart_write(b->hal->ctx, b->wire, (uint16_t)n);
}

static void send_hello(hb_bridge_t *b) {
    uint8_t *p = b->payload;
    p[0] = b->dev->kind;
    p[1] = HB_FIRMWARE_MAJOR;
    p[2] = HB_FIRMWARE_MINOR;
    hb_put_u32(p + 3, b->hal->tick_hz);
    memcpy(p + 7, b->serial, 8);
    uint8_t n = b->dev->layout(b->dev->self, p + 15);
    hb_bridge_send(b, HB_HELLO, p, (uint8_t)(15 + n));
}

static void ack(hb_bridge_t *b, const hb_frame_t *f, uint8_t status, uint16_t value) {
    uint8_t p[5];
    hb_put_u16(p, f->seq);
    p[2] = status;
    hb_put_u16(p + 3, value);
    hb_bridge_send(b, HB_ACK, p, sizeof p);
}

void hb_bridge_boot(hb_bridge_t *b, const hb_hal_t *hal, const hb_device_t *dev, uint8_t boot, const char *serial) {
    b->hal = hal;
    b->dev = dev;
    hb_decoder_init(&b->dec, HB_IDENTIFY);
    b->seq = 0;
    b->boot = boot;
    memset(b->serial, 0, sizeof b->serial);
    for (uint8_t i = 0; i < 8 && serial[i]; i++) b->serial[i] = serial[i];
    b->streaming = 0;
    b->overruns = 0;
    dev->boot(dev->self, hal);
    send_hello(b);
}

static void start_stream(hb_bridge_t *b, const hb_frame_t *f) {
    if (f->len != 4) { ack(b, f, HB_ACK_BAD_PAYLOAD, 0); return; }
    uint32_t period_us = hb_get_u32(f->payload);
    /* ticks per period, rounded; the period must be a whole number of ticks */
    uint64_t scaled = (uint64_t)period_us * b->hal->tick_hz;
    uint32_t ticks = (uint32_t)((scaled + 500000u) / 1000000u);
    if (period_us < b->dev->min_period_us || ticks == 0 || (uint64_t)ticks * 1000000u != scaled) {
        ack(b, f, HB_ACK_OUT_OF_RANGE, 0);
        return;
    }
    uint32_t now = b->hal->ticks(b->hal->ctx);
    uint32_t first = (now / ticks + 1) * ticks; /* the next multiple of the period since boot */
    uint8_t status = b->dev->start ? b->dev->start(b->dev->self, period_us, first) : HB_ACK_OK;
    if (status != HB_ACK_OK) {
        ack(b, f, status, 0);
        return;
    }
    b->period_ticks = ticks;
    b->next_tick = first;
    b->streaming = 1;
    ack(b, f, HB_ACK_OK, 0);
}

static void handle(hb_bridge_t *b, const hb_frame_t *f) {
    switch (f->type) {
    case HB_IDENTIFY: send_hello(b); return;
    case HB_START_STREAM: start_stream(b, f); return;
    case HB_STOP_STREAM: b->streaming = 0; ack(b, f, HB_ACK_OK, 0); return;
    case HB_HEARTBEAT:
        if (b->dev->heartbeat) b->dev->heartbeat(b->dev->self, b->hal->ticks(b->hal->ctx));
        ack(b, f, HB_ACK_OK, 0);
        return;
    default: {
        uint8_t status = HB_ACK_UNKNOWN_COMMAND;
        uint16_t value = 0;
        b->dev->command(b->dev->self, b->hal, f, b->hal->ticks(b->hal->ctx), &status, &value);
        if (status & HB_STATUS_STOP_STREAM) {
            b->streaming = 0;
            status = (uint8_t)(status & ~HB_STATUS_STOP_STREAM);
        }
        ack(b, f, status, value);
    }
    }
}

void hb_bridge_rx(hb_bridge_t *b, uint8_t byte) {
    hb_frame_t f;
    if (hb_decoder_feed(&b->dec, byte, &f)) handle(b, &f);
}

void hb_bridge_poll(hb_bridge_t *b) {
    uint32_t now = b->hal->ticks(b->hal->ctx);
    if (b->dev->poll) b->dev->poll(b->dev->self, b->hal, now);
    if (!b->streaming || (int32_t)(now - b->next_tick) < 0) return;
    uint32_t due = b->next_tick;
    uint8_t n = b->dev->sample(b->dev->self, b->hal, due, b->payload);
    hb_bridge_send(b, b->dev->stream_type, b->payload, n);
    b->next_tick = due + b->period_ticks;
    if ((int32_t)(now - b->next_tick) >= 0) {
        /* a whole period late: skip the missed samples (they were never taken) */
        uint32_t late = (now - b->next_tick) / b->period_ticks + 1;
        b->overruns += late;
        b->next_tick += late * b->period_ticks;
    }
}
