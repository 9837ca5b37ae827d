#include "semglove.h"

uint16_t hb_semglove_applied(const hb_semglove_t *g) { return (uint16_t)((g->applied_u + 500u) / 1000u); }

static void outputs(hb_semglove_t *g, const hb_hal_t *hal) {
    uint32_t levels = (1u << g->level_bits) - 1;
    hal->analog_write(hal->ctx, g->level_output, (uint16_t)((uint64_t)g->applied_u * levels / 1000000u));
    hal->digital_write(hal->ctx, g->enable_pin, g->enabled);
}

/* move the applied level toward `target` (permille) at `rate` permille/s over dt ticks */
static void step(hb_semglove_t *g, uint16_t target, uint16_t rate, uint32_t dt) {
    uint64_t delta = (uint64_t)rate * dt * 1000u / g->tick_hz;
    uint32_t t = (uint32_t)target * 1000u;
    if (g->applied_u < t) g->applied_u = (g->applied_u + delta >= t) ? t : g->applied_u + (uint32_t)delta;
    else if (g->applied_u > t) g->applied_u = (g->applied_u < t + delta) ? t : g->applied_u - (uint32_t)delta;
}

static void advance(hb_semglove_t *g, uint32_t now) {
    if ((int32_t)(now - g->last_poll) <= 0) return; /* a sample due before the last poll */
    uint32_t dt = now - g->last_poll;
    uint8_t releasing = g->tripped || g->disabling;
    if (g->enabled && !releasing && now - g->last_command >= g->watchdog_ticks) {
        /* the watchdog expired inside this step: move at the command slew up to the
         * trip instant, then ramp down from there */
        uint32_t before = g->last_command + g->watchdog_ticks - g->last_poll;
        if (before > dt) before = 0; /* expired before the previous poll (a late loop) */
        step(g, g->commanded, g->slew_permille_per_s, before);
        g->tripped = 1;
        g->commanded = 0;
        g->trips++;
        step(g, 0, g->ramp_permille_per_s, dt - before);
    } else if (releasing) {
        step(g, 0, g->ramp_permille_per_s, dt);
    } else {
        step(g, g->commanded, g->slew_permille_per_s, dt);
    }
    if ((g->tripped || g->disabling) && g->applied_u == 0 && g->enabled) {
        g->enabled = 0; /* ramp finished: actuator unpowered */
        g->disabling = 0;
    }
    g->last_poll = now;
}

static uint8_t layout(void *self, uint8_t *out) {
    const hb_semglove_t *g = self;
    out[0] = g->fingers;
    hb_put_u16(out + 1, g->max_level_permille);
    hb_put_u16(out + 3, g->force_full_scale_mn);
    hb_put_u16(out + 5, g->watchdog_max_ms);
    return 7;
}

static uint8_t sample(void *self, const hb_hal_t *hal, uint32_t tick, uint8_t *out) {
    hb_semglove_t *g = self;
    advance(g, tick);
    hb_put_u32(out, tick);
    out[4] = (uint8_t)((g->enabled ? HB_GLOVE_FLAG_ENABLED : 0) | (g->tripped ? HB_GLOVE_FLAG_WATCHDOG : 0));
    hb_put_u16(out + 5, g->commanded);
    hb_put_u16(out + 7, hb_semglove_applied(g));
    uint32_t full = (1u << g->adc_bits) - 1;
    for (uint8_t i = 0; i < g->fingers; i++) {
        uint32_t counts = hal->adc_read(hal->ctx, g->force_channel[i]);
        hb_put_u16(out + 9 + 2 * i, (uint16_t)((counts * g->force_full_scale_mn + full / 2) / full));
    }
    return (uint8_t)(9 + 2 * g->fingers);
}

static void command(void *self, const hb_hal_t *hal, const hb_frame_t *f, uint32_t now, uint8_t *status, uint16_t *value) {
    hb_semglove_t *g = self;
    advance(g, now);
    *status = HB_ACK_OK;
    switch (f->type) {
    case HB_GLOVE_ENABLE: {
        if (f->len != 4) { *status = HB_ACK_BAD_PAYLOAD; return; }
        uint16_t wd = hb_get_u16(f->payload), ramp = hb_get_u16(f->payload + 2);
        if (wd == 0 || wd > g->watchdog_max_ms || ramp == 0) { *status = HB_ACK_OUT_OF_RANGE; return; }
        g->enabled = 1;
        g->tripped = g->disabling = 0;
        g->watchdog_ticks = (uint32_t)((uint64_t)wd * g->tick_hz / 1000u);
        g->ramp_permille_per_s = ramp;
        g->commanded = 0;
        g->last_command = now;
        *value = wd;
        break;
    }
    case HB_GLOVE_DISABLE:
        if (f->len != 0) { *status = HB_ACK_BAD_PAYLOAD; return; }
        g->commanded = 0;
        g->disabling = g->enabled;
        break;
    case HB_GLOVE_SET_ASSIST: {
        if (f->len != 2) { *status = HB_ACK_BAD_PAYLOAD; return; }
        uint16_t level = hb_get_u16(f->payload);
        if (level > g->max_level_permille) { *status = HB_ACK_OUT_OF_RANGE; return; }
        if (level > 0 && g->tripped) { *status = HB_ACK_WATCHDOG_TRIPPED; return; }
        if (level > 0 && (!g->enabled || g->disabling)) { *status = HB_ACK_NOT_ENABLED; return; }
        g->commanded = level;
        g->last_command = now;
        *value = level;
        break;
    }
    default: *status = HB_ACK_UNKNOWN_COMMAND; return;
    }
    outputs(g, hal);
}

static void heartbeat(void *self, uint32_t now) {
    hb_semglove_t *g = self;
    advance(g, now);
    g->last_command = now;
}

static void poll(void *self, const hb_hal_t *hal, uint32_t now) {
    hb_semglove_t *g = self;
    advance(g, now);
    outputs(g, hal);
}

static void boot(void *self, const hb_hal_t *hal) {
    hb_semglove_t *g = self;
    g->enabled = g->tripped = g->disabling = 0;
    g->commanded = 0;
    g->applied_u = 0;
    g->watchdog_ticks = 0xFFFFFFFFu;
    g->ramp_permille_per_s = 1000;
    g->tick_hz = hal->tick_hz;
    g->last_command = g->last_poll = hal->ticks(hal->ctx);
    g->trips = 0;
    outputs(g, hal);
}

void hb_semglove_defaults(hb_semglove_t *g, uint8_t adc_bits, uint8_t level_bits) {
    g->fingers = 3;
    g->max_level_permille = 1000;
    g->force_full_scale_mn = 20000;
    g->watchdog_max_ms = 5000;
    g->slew_permille_per_s = 4000;
    g->force_channel[0] = 12; /* thumb */
    g->force_channel[1] = 13; /* index */
    g->force_channel[2] = 14; /* middle */
    g->adc_bits = adc_bits;
    g->level_output = 2;
    g->level_bits = level_bits;
    g->enable_pin = 0;
}

void hb_semglove_device(hb_semglove_t *g, hb_device_t *dev) {
    dev->kind = HB_KIND_SEMGLOVE;
    dev->stream_type = HB_GLOVE_STATE;
    dev->min_period_us = 1000;
    dev->layout = layout;
    dev->sample = sample;
    dev->command = command;
    dev->heartbeat = heartbeat;
    dev->poll = poll;
    dev->start = 0;
    dev->boot = boot;
    dev->self = g;
}
