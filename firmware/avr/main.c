/* The bridge firmware for an Arduino Mega 2560: one image per device kind
 * (-DHB_DEVICE_FSRBAND, -DHB_DEVICE_SEMGLOVE or -DHB_DEVICE_EMG; see the Makefile). */
#include <avr/interrupt.h>
#include <avr/wdt.h>

#include "../core/bridge.h"
#include "../core/emg.h"
#include "../core/fsrband.h"
#include "../core/semglove.h"
#include "hal_avr.h"

#ifndef HB_SERIAL
#if defined(HB_DEVICE_SEMGLOVE)
#define HB_SERIAL "AVRSEM01"
#elif defined(HB_DEVICE_EMG)
#define HB_SERIAL "AVREMG01"
#else
#define HB_SERIAL "AVRFSR01"
#endif
#endif

static hb_hal_t hal;
static hb_bridge_t bridge;
static hb_device_t dev;
#if defined(HB_DEVICE_SEMGLOVE)
static hb_semglove_t glove;
#elif defined(HB_DEVICE_EMG)
static hb_emg_t emg;
#else
static hb_fsrband_t fsr;
#endif

int main(void) {
    hb_avr_init(&hal);
#if defined(HB_DEVICE_SEMGLOVE)
    hb_semglove_defaults(&glove, HB_AVR_ADC_BITS, HB_AVR_PWM_BITS);
    hb_semglove_device(&glove, &dev);
#elif defined(HB_DEVICE_EMG)
    /* 2 channels on ADC0-1 at up to 2 kHz (500 us = 5 ticks; 2 x 52 us conversions) */
    hb_emg_defaults(&emg, 2, HB_AVR_ADC_BITS, 500);
    hb_emg_device(&emg, &dev);
#else
    hb_fsrband_defaults(&fsr, HB_AVR_ADC_BITS, HB_AVR_ADC_MV, HB_AVR_PWM_BITS, HB_AVR_PWM_MV);
    hb_fsrband_device(&fsr, &dev);
    dev.min_period_us = 1000; /* 12 conversions of 52 us + the frame fit in 1 ms */
#endif
    uint8_t boot = hb_avr_next_boot();
    wdt_enable(WDTO_250MS); /* a hung loop reboots the bridge (the host sees a new boot counter) */
    sei();
    hb_bridge_boot(&bridge, &hal, &dev, boot, HB_SERIAL);
    for (;;) {
        int c;
        while ((c = hb_avr_rx()) >= 0) hb_bridge_rx(&bridge, (uint8_t)c);
        hb_bridge_poll(&bridge);
        wdt_reset();
    }
}
