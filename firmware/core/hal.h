/* The hardware abstraction layer: the only board-specific part of the bridge firmware.
 * A board provides these five functions (avr/hal_avr.c, host/main.c, tests/test_core.c). */
#ifndef HB_HAL_H
#define HB_HAL_H

#include <stdint.h>

typedef struct hb_hal {
    /* queue bytes for the UART to the host; must not drop them (block or buffer) */
    void (*uart_write)(void *ctx, const uint8_t *data, uint16_t n);
    /* the free-running timestamp counter at tick_hz; wraps at 2^32 */
    uint32_t (*ticks)(void *ctx);
    /* one ADC conversion of input `channel`, in counts (0 .. 2^adc_bits - 1) */
    uint16_t (*adc_read)(void *ctx, uint8_t channel);
    /* an analog output (DAC, or PWM behind an RC filter): `channel`'s code 0 .. 2^bits - 1 */
    void (*analog_write)(void *ctx, uint8_t channel, uint16_t code);
    /* a digital output (e.g. a motor driver's enable pin) */
    void (*digital_write)(void *ctx, uint8_t pin, uint8_t level);
    void *ctx;
    uint32_t tick_hz;
} hb_hal_t;

#endif
