/* SEM Glove bridge (device kind 2): one assistance level for the whole glove, a command
 * watchdog that ramps it to zero, and fingertip force sensors at thumb, index, middle. */
#ifndef HB_SEMGLOVE_H
#define HB_SEMGLOVE_H

#include "bridge.h"

typedef struct {
    /* layout */
    uint8_t fingers;
    uint16_t max_level_permille;
    uint16_t force_full_scale_mn;
    uint16_t watchdog_max_ms;
    uint16_t slew_permille_per_s; /* fastest change of the applied level under command */
    /* wiring */
    uint8_t force_channel[3];  /* ADC inputs of the fingertip sensor amplifiers */
    uint8_t adc_bits;
    uint8_t level_output;      /* analog output of the motor driver's level input */
    uint8_t level_bits;
    uint8_t enable_pin;        /* the motor driver's enable input */
    /* state */
    uint8_t enabled, tripped, disabling;
    uint16_t commanded;        /* permille */
    uint32_t applied_u;        /* applied level in 1/1000 permille (exact ramps) */
    uint32_t watchdog_ticks, last_command, last_poll;
    uint16_t ramp_permille_per_s;
    uint32_t tick_hz;
    uint32_t trips;
} hb_semglove_t;

void hb_semglove_defaults(hb_semglove_t *g, uint8_t adc_bits, uint8_t level_bits);
void hb_semglove_device(hb_semglove_t *g, hb_device_t *dev);
/* the applied level, permille (rounded) */
uint16_t hb_semglove_applied(const hb_semglove_t *g);

#endif
