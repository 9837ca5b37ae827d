/* Arduino Mega 2560 (ATmega2560, 16 MHz) board support for the bridge core. */
#ifndef HB_HAL_AVR_H
#define HB_HAL_AVR_H

#include "../core/hal.h"

#define HB_AVR_TICK_HZ 10000u /* Timer1 compare match every 100 us */
#define HB_AVR_ADC_BITS 10
#define HB_AVR_ADC_MV 5000    /* AVcc reference */
#define HB_AVR_PWM_BITS 10    /* Timer3 / Timer4 fast PWM, 10 bit, 15.6 kHz */
#define HB_AVR_PWM_MV 5000

void hb_avr_init(hb_hal_t *hal);
/* the next byte the host sent, or -1 */
int hb_avr_rx(void);
/* the boot counter: EEPROM byte 0, plus one at every power-up */
uint8_t hb_avr_next_boot(void);

#endif
