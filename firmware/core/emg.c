#include "emg.h"

static uint8_t layout(void *self, uint8_t *out) {
    const hb_emg_t *e = self;
    out[0] = e->channels;
    out[1] = e->adc_bits;
    hb_put_u32(out + 2, e->vref_uv);
    hb_put_u16(out + 6, e->front_end_gain_x100);
    hb_put_u16(out + 8, e->min_sample_period_us);
    out[10] = e->max_samples_per_packet;
    out[11] = e->n_gains;
    for (uint8_t i = 0; i < e->n_gains; i++) out[12 + i] = e->gains[i];
    return (uint8_t)(12 + e->n_gains);
}

static uint16_t ring_capacity(const hb_emg_t *e) { return (uint16_t)(HB_EMG_RING / e->channels); }

static void take_sample(hb_emg_t *e, const hb_hal_t *hal, uint32_t tick) {
    uint16_t cap = ring_capacity(e);
    if (e->ring_count == cap) { /* nobody took the oldest in time: drop it */
        e->ring_head = (uint16_t)((e->ring_head + 1) % cap);
        e->ring_count--;
        e->ring_index++;
        e->ring_tick += e->sample_ticks;
        e->dropped++;
    }
    if (e->ring_count == 0) {
        e->ring_index = e->next_index;
        e->ring_tick = tick;
    }
    uint16_t slot = (uint16_t)((e->ring_head + e->ring_count) % cap);
    int16_t half = (int16_t)(1 << (e->adc_bits - 1));
    uint16_t top = (uint16_t)((1u << e->adc_bits) - 1);
    for (uint8_t c = 0; c < e->channels; c++) {
        uint16_t raw = hal->adc_read(hal->ctx, e->adc_channel[c]);
        if (raw == 0 || raw >= top) e->ring_clipped = 1;
        e->ring[slot * e->channels + c] = (int16_t)((int16_t)raw - half);
    }
    e->ring_count++;
    e->next_index++;
}

static void poll(void *self, const hb_hal_t *hal, uint32_t now) {
    hb_emg_t *e = self;
    if (!e->sampling) return;
    while ((int32_t)(now - e->next_sample_tick) >= 0) {
        take_sample(e, hal, e->next_sample_tick);
        e->next_sample_tick += e->sample_ticks;
    }
}

static uint8_t sample(void *self, const hb_hal_t *hal, uint32_t tick, uint8_t *out) {
    hb_emg_t *e = self;
    poll(self, hal, tick); /* the packet's last sample is due at its own tick */
    uint8_t n = e->ring_count < e->samples_per_packet ? (uint8_t)e->ring_count : e->samples_per_packet;
    uint16_t cap = ring_capacity(e);
    hb_put_u32(out, e->ring_tick);
    hb_put_u32(out + 4, e->ring_index);
    out[8] = e->ring_clipped ? HB_EMG_STATUS_CLIPPED : 0; /* no lead-off detector on this board */
    out[9] = n;
    uint8_t *p = out + 10;
    for (uint8_t s = 0; s < n; s++) {
        const int16_t *v = &e->ring[((e->ring_head + s) % cap) * e->channels];
        for (uint8_t c = 0; c < e->channels; c++, p += 2) hb_put_u16(p, (uint16_t)v[c]);
    }
    e->ring_head = (uint16_t)((e->ring_head + n) % cap);
    e->ring_count = (uint16_t)(e->ring_count - n);
    e->ring_index += n;
    e->ring_tick += n * e->sample_ticks;
    e->ring_clipped = 0;
    return (uint8_t)(10 + 2 * n * e->channels);
}

static uint8_t start(void *self, uint32_t period_us, uint32_t first_tick) {
    hb_emg_t *e = self;
    /* START_STREAM's period is the packet period of the configuration */
    if (period_us != (uint32_t)e->sample_period_us * e->samples_per_packet) return HB_ACK_OUT_OF_RANGE;
    e->sampling = 1;
    e->next_index = 0;
    e->ring_head = e->ring_count = 0;
    e->ring_clipped = 0;
    /* the packet due at first_tick ends with its last sample */
    e->next_sample_tick = first_tick - (uint32_t)(e->samples_per_packet - 1) * e->sample_ticks;
    return HB_ACK_OK;
}

static void command(void *self, const hb_hal_t *hal, const hb_frame_t *f, uint32_t tick, uint8_t *status, uint16_t *value) {
    hb_emg_t *e = self;
    (void)tick;
    if (f->type != HB_EMG_CONFIGURE) { *status = HB_ACK_UNKNOWN_COMMAND; return; }
    if (f->len != 4) { *status = HB_ACK_BAD_PAYLOAD; return; }
    uint16_t period = hb_get_u16(f->payload);
    uint8_t spp = f->payload[2], gain = f->payload[3];
    uint8_t gain_index = 0xFF;
    for (uint8_t i = 0; i < e->n_gains; i++) if (e->gains[i] == gain) gain_index = i;
    uint64_t scaled = (uint64_t)period * e->tick_hz;
    uint16_t lowest = e->min_sample_period_us > HB_EMG_MIN_SAMPLE_PERIOD_US ? e->min_sample_period_us : HB_EMG_MIN_SAMPLE_PERIOD_US;
    if (period < lowest || period > HB_EMG_MAX_SAMPLE_PERIOD_US || spp == 0 || spp > e->max_samples_per_packet
        || (uint16_t)spp * e->channels > HB_EMG_MAX_SAMPLE_VALUES || gain_index == 0xFF || scaled % 1000000u != 0) {
        *status = HB_ACK_OUT_OF_RANGE; /* nothing applied */
        return;
    }
    e->sample_period_us = period;
    e->samples_per_packet = spp;
    e->pga_gain = gain;
    e->sample_ticks = (uint32_t)(scaled / 1000000u);
    e->sampling = 0;
    hal->analog_write(hal->ctx, e->gain_output, gain_index);
    /* a new configuration stops the stream; the host starts it again */
    *status = HB_ACK_OK | HB_STATUS_STOP_STREAM;
    *value = period;
}

static void boot(void *self, const hb_hal_t *hal) {
    hb_emg_t *e = self;
    e->tick_hz = hal->tick_hz;
    e->sample_period_us = 1000;
    e->samples_per_packet = 16;
    e->pga_gain = e->gains[0];
    e->sample_ticks = (uint32_t)((uint64_t)1000 * hal->tick_hz / 1000000u);
    e->sampling = 0;
    e->ring_head = e->ring_count = 0;
    e->dropped = 0;
    hal->analog_write(hal->ctx, e->gain_output, 0);
}

void hb_emg_defaults(hb_emg_t *e, uint8_t channels, uint8_t adc_bits, uint16_t min_sample_period_us) {
    e->channels = channels;
    e->adc_bits = adc_bits;
    e->vref_uv = 2500000u;          /* a 5 V unipolar ADC with the signal biased at 2.5 V */
    e->front_end_gain_x100 = 30000; /* a x300 pre-amplifier (e.g. a Motion Lab Y03 pre-amp) */
    e->min_sample_period_us = min_sample_period_us;
    e->max_samples_per_packet = 64;
    e->n_gains = 1;
    e->gains[0] = 1;                /* no programmable gain stage on the reference board */
    for (uint8_t c = 0; c < HB_EMG_MAX_CHANNELS; c++) e->adc_channel[c] = c;
    e->gain_output = 3;
}

void hb_emg_device(hb_emg_t *e, hb_device_t *dev) {
    dev->kind = HB_KIND_EMG;
    dev->stream_type = HB_EMG_SAMPLES;
    dev->min_period_us = HB_EMG_MIN_SAMPLE_PERIOD_US;
    dev->layout = layout;
    dev->sample = sample;
    dev->command = command;
    dev->heartbeat = 0;
    dev->poll = poll;
    dev->start = start;
    dev->boot = boot;
    dev->self = e;
}
