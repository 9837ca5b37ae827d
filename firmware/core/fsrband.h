/* FSR band bridge (device kind 1): two bands (SBe 8, SBw 4 FSR-402), each FSR in a
 * non-inverting amplifier Vout = (1 + Rref / Rfsr) * Vin with Vin from a DAC per band. */
#ifndef HB_FSRBAND_H
#define HB_FSRBAND_H

#include "bridge.h"

#define HB_FSR_MAX_BANDS 4
#define HB_FSR_MAX_SENSORS 32

typedef struct {
    uint8_t bands;
    uint8_t sensors[HB_FSR_MAX_BANDS];       /* per band */
    uint8_t adc_channel[HB_FSR_MAX_SENSORS]; /* ADC input of each sensor, band order */
    uint8_t dac_channel[HB_FSR_MAX_BANDS];   /* analog output of each band's Vin */
    uint8_t adc_bits;
    uint16_t adc_full_scale_mv;
    uint8_t dac_bits;
    uint16_t dac_full_scale_mv;
    uint32_t r_ref_ohm;
    uint16_t boot_vin_mv;
    /* state */
    uint16_t vin_code[HB_FSR_MAX_BANDS];
} hb_fsrband_t;

/* the default wiring (firmware/README.md): SBe on ADC0-7, SBw on ADC8-11, Vin on outputs 0, 1 */
void hb_fsrband_defaults(hb_fsrband_t *fsr, uint8_t adc_bits, uint16_t adc_mv, uint8_t dac_bits, uint16_t dac_mv);
void hb_fsrband_device(hb_fsrband_t *fsr, hb_device_t *dev);
/* the DAC code for `mv`, and the mV a code applies (both rounded to nearest) */
uint16_t hb_fsr_code_of_mv(const hb_fsrband_t *fsr, uint16_t mv);
uint16_t hb_fsr_mv_of_code(const hb_fsrband_t *fsr, uint16_t code);

#endif
