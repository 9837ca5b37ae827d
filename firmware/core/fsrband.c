#include "fsrband.h"

static uint8_t n_sensors(const hb_fsrband_t *f) {
    uint8_t n = 0;
    for (uint8_t i = 0; i < f->bands; i++) n = (uint8_t)(n + f->sensors[i]);
    return n;
}

uint16_t hb_fsr_code_of_mv(const hb_fsrband_t *f, uint16_t mv) {
    uint32_t levels = (1u << f->dac_bits) - 1;
    return (uint16_t)(((uint32_t)mv * levels + f->dac_full_scale_mv / 2) / f->dac_full_scale_mv);
}

uint16_t hb_fsr_mv_of_code(const hb_fsrband_t *f, uint16_t code) {
    uint32_t levels = (1u << f->dac_bits) - 1;
    return (uint16_t)(((uint32_t)code * f->dac_full_scale_mv + levels / 2) / levels);
}

static uint8_t layout(void *self, uint8_t *out) {
    const hb_fsrband_t *f = self;
    uint8_t i = 0;
    out[i++] = f->bands;
    for (uint8_t b = 0; b < f->bands; b++) out[i++] = f->sensors[b];
    out[i++] = f->adc_bits;
    hb_put_u16(out + i, f->adc_full_scale_mv); i += 2;
    out[i++] = f->dac_bits;
    hb_put_u16(out + i, f->dac_full_scale_mv); i += 2;
    hb_put_u32(out + i, f->r_ref_ohm); i += 4;
    return i;
}

static uint8_t sample(void *self, const hb_hal_t *hal, uint32_t tick, uint8_t *out) {
    const hb_fsrband_t *f = self;
    uint8_t i = 0;
    hb_put_u32(out, tick); i += 4;
    for (uint8_t b = 0; b < f->bands; b++) { hb_put_u16(out + i, hb_fsr_mv_of_code(f, f->vin_code[b])); i += 2; }
    uint8_t n = n_sensors(f);
    for (uint8_t s = 0; s < n; s++) { hb_put_u16(out + i, hal->adc_read(hal->ctx, f->adc_channel[s])); i += 2; }
    return i;
}

static void command(void *self, const hb_hal_t *hal, const hb_frame_t *fr, uint32_t tick, uint8_t *status, uint16_t *value) {
    hb_fsrband_t *f = self;
    (void)tick;
    if (fr->type != HB_FSR_SET_EXCITATION) { *status = HB_ACK_UNKNOWN_COMMAND; return; }
    if (fr->len != 3) { *status = HB_ACK_BAD_PAYLOAD; return; }
    uint8_t band = fr->payload[0];
    uint16_t mv = hb_get_u16(fr->payload + 1);
    if (band >= f->bands || mv > f->dac_full_scale_mv) { *status = HB_ACK_OUT_OF_RANGE; return; }
    f->vin_code[band] = hb_fsr_code_of_mv(f, mv);
    hal->analog_write(hal->ctx, f->dac_channel[band], f->vin_code[band]);
    *status = HB_ACK_OK;
    *value = hb_fsr_mv_of_code(f, f->vin_code[band]); /* what the DAC applies */
}

static void boot(void *self, const hb_hal_t *hal) {
    hb_fsrband_t *f = self;
    for (uint8_t b = 0; b < f->bands; b++) {
        f->vin_code[b] = hb_fsr_code_of_mv(f, f->boot_vin_mv);
        hal->analog_write(hal->ctx, f->dac_channel[b], f->vin_code[b]);
    }
}

void hb_fsrband_defaults(hb_fsrband_t *f, uint8_t adc_bits, uint16_t adc_mv, uint8_t dac_bits, uint16_t dac_mv) {
    f->bands = 2;
    f->sensors[0] = 8; /* SBe, near the elbow */
    f->sensors[1] = 4; /* SBw, near the wrist */
    for (uint8_t s = 0; s < 12; s++) f->adc_channel[s] = s;
    f->dac_channel[0] = 0;
    f->dac_channel[1] = 1;
    f->adc_bits = adc_bits;
    f->adc_full_scale_mv = adc_mv;
    f->dac_bits = dac_bits;
    f->dac_full_scale_mv = dac_mv;
    f->r_ref_ohm = 100000u; /* seed 003: Rref fixed at 100 kOhm */
    f->boot_vin_mv = 0;
}

void hb_fsrband_device(hb_fsrband_t *f, hb_device_t *dev) {
    dev->kind = HB_KIND_FSRBAND;
    dev->stream_type = HB_FSR_SAMPLES;
    dev->min_period_us = 500;
    dev->layout = layout;
    dev->sample = sample;
    dev->command = command;
    dev->heartbeat = 0;
    dev->poll = 0;
    dev->start = 0;
    dev->boot = boot;
    dev->self = f;
}
