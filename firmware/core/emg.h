/* Serial EMG bridge (device kind 3): channels sampled together on a timer of
 * sample_period_us, sent in packets of samples_per_packet samples per channel (the message
 * set of handctl/drivers/emg/codec.py, version 1). The ADC is unipolar on a board (0 ..
 * 2^bits - 1 with the front end biased at mid-rail); samples travel as signed counts,
 * raw - 2^(bits-1). */
#ifndef HB_EMG_H
#define HB_EMG_H

#include "bridge.h"

#define HB_EMG_MAX_CHANNELS 16
#define HB_EMG_MAX_GAINS 8
#define HB_EMG_RING (2 * HB_EMG_MAX_SAMPLE_VALUES)

typedef struct {
    /* layout (HELLO) */
    uint8_t channels;
    uint8_t adc_bits;
    uint32_t vref_uv;             /* count +-2^(bits-1) is +-vref_uv at the ADC input */
    uint16_t front_end_gain_x100;
    uint16_t min_sample_period_us;
    uint8_t max_samples_per_packet;
    uint8_t n_gains;
    uint8_t gains[HB_EMG_MAX_GAINS];
    /* wiring */
    uint8_t adc_channel[HB_EMG_MAX_CHANNELS];
    uint8_t gain_output;          /* analog/digital output selecting the PGA gain (index) */
    /* configuration */
    uint16_t sample_period_us;
    uint8_t samples_per_packet;
    uint8_t pga_gain;
    /* state */
    uint32_t tick_hz;
    uint32_t sample_ticks;        /* sample period in ticks */
    uint8_t sampling;
    uint32_t next_sample_tick;
    uint32_t next_index;          /* index of the next sample since START_STREAM */
    int16_t ring[HB_EMG_RING];    /* samples, channel-interleaved, oldest first from ring_head */
    uint16_t ring_head, ring_count; /* in samples (each `channels` values) */
    uint32_t ring_index, ring_tick; /* index and tick of the oldest sample in the ring */
    uint8_t ring_clipped;         /* a sample in the ring hit a rail */
    uint32_t dropped;             /* samples lost because no packet took them in time */
} hb_emg_t;

void hb_emg_defaults(hb_emg_t *e, uint8_t channels, uint8_t adc_bits, uint16_t min_sample_period_us);
void hb_emg_device(hb_emg_t *e, hb_device_t *dev);

#endif
