/*
 * ATmega2560 HAL. Wiring (firmware/README.md):
 *   UART0 (USB via the Mega's 16U2)   the host link, 8N1, HB_BAUD (default 1 Mbaud, U2X)
 *   ADC0-ADC7 (A0-A7)                 band SBe, FSR dividers / amplifier outputs
 *   ADC8-ADC11 (A8-A11)               band SBw
 *   ADC12-ADC14 (A12-A14)             SEM Glove fingertip force amplifiers (thumb, index, middle)
 *   OC3A (D5), OC3B (D2)              Vin of SBe, SBw: 10-bit PWM into an RC filter + buffer
 *   OC4A (D6)                         SEM Glove motor driver level input (PWM)
 *   PH4 (D7)                          SEM Glove motor driver enable
 */
#include "hal_avr.h"

#include <avr/eeprom.h>
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/wdt.h>
#include <util/atomic.h>

#ifndef HB_BAUD
#define HB_BAUD 1000000UL
#endif

static volatile uint32_t tick_count;
static volatile uint8_t rx_buf[256];
static volatile uint8_t rx_head, rx_tail;
static volatile uint8_t tx_buf[256];
static volatile uint8_t tx_head, tx_tail;

/* a watchdog reset leaves the watchdog running: turn it off before main() */
void hb_avr_wdt_off(void) __attribute__((naked, used, section(".init3")));
void hb_avr_wdt_off(void) {
    MCUSR = 0;
    wdt_disable();
}

ISR(TIMER1_COMPA_vect) { tick_count++; }

ISR(USART0_RX_vect) {
    uint8_t c = UDR0;
    uint8_t next = (uint8_t)(rx_head + 1);
    if (next != rx_tail) { /* else: overrun, the byte is lost (the CRC catches it) */
        rx_buf[rx_head] = c;
        rx_head = next;
    }
}

ISR(USART0_UDRE_vect) {
    if (tx_head == tx_tail) {
        UCSR0B &= (uint8_t)~(1 << UDRIE0);
        return;
    }
    UDR0 = tx_buf[tx_tail];
    tx_tail = (uint8_t)(tx_tail + 1);
}

static void uart_write(void *ctx, const uint8_t *data, uint16_t n) {
    (void)ctx;
    for (uint16_t i = 0; i < n; i++) {
        uint8_t next = (uint8_t)(tx_head + 1);
        while (next == tx_tail) {
        } /* full: wait for the UDRE interrupt to drain it */
        tx_buf[tx_head] = data[i];
        tx_head = next;
        UCSR0B |= (1 << UDRIE0);
    }
}

int hb_avr_rx(void) {
    if (rx_head == rx_tail) return -1;
    uint8_t c = rx_buf[rx_tail];
    rx_tail = (uint8_t)(rx_tail + 1);
    return c;
}

static uint32_t ticks(void *ctx) {
    (void)ctx;
    uint32_t t;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { t = tick_count; }
    return t;
}

static uint16_t adc_read(void *ctx, uint8_t ch) {
    (void)ctx;
    ADMUX = (uint8_t)((1 << REFS0) | (ch & 0x07)); /* AVcc reference */
    if (ch & 0x08) ADCSRB |= (1 << MUX5);
    else ADCSRB &= (uint8_t)~(1 << MUX5);
    ADCSRA |= (1 << ADSC);
    while (ADCSRA & (1 << ADSC)) {
    }
    return ADC;
}

static void analog_write(void *ctx, uint8_t ch, uint16_t code) {
    (void)ctx;
    if (code > 1023) code = 1023;
    switch (ch) {
    case 0: OCR3A = code; break;
    case 1: OCR3B = code; break;
    case 2: OCR4A = code; break;
    default: break;
    }
}

static void digital_write(void *ctx, uint8_t pin, uint8_t level) {
    (void)ctx;
    if (pin == 0) {
        if (level) PORTH |= (1 << PH4);
        else PORTH &= (uint8_t)~(1 << PH4);
    }
}

uint8_t hb_avr_next_boot(void) {
    uint8_t boot = (uint8_t)(eeprom_read_byte((uint8_t *)0) + 1);
    eeprom_update_byte((uint8_t *)0, boot);
    return boot;
}

void hb_avr_init(hb_hal_t *hal) {
    /* UART0: double speed, UBRR = F_CPU / (8 * baud) - 1 (1 Mbaud: 1, exact at 16 MHz) */
    UCSR0A = (1 << U2X0);
    UBRR0 = (uint16_t)(F_CPU / (8UL * HB_BAUD) - 1);
    UCSR0C = (1 << UCSZ01) | (1 << UCSZ00);
    UCSR0B = (1 << RXEN0) | (1 << TXEN0) | (1 << RXCIE0);
    /* Timer1: CTC, prescaler 8, 10 kHz */
    TCCR1A = 0;
    TCCR1B = (1 << WGM12) | (1 << CS11);
    OCR1A = (uint16_t)(F_CPU / 8 / HB_AVR_TICK_HZ - 1);
    TIMSK1 = (1 << OCIE1A);
    /* ADC: enabled, prescaler 64 (250 kHz at 16 MHz: 52 us per conversion), digital
     * input buffers off on every analog pin */
    ADCSRA = (1 << ADEN) | (1 << ADPS2) | (1 << ADPS1);
    DIDR0 = 0xFF;
    DIDR2 = 0xFF;
    /* Timer3 / Timer4: fast PWM 10 bit, no prescaler; OC3A PE3, OC3B PE4, OC4A PH3 */
    TCCR3A = (1 << COM3A1) | (1 << COM3B1) | (1 << WGM31) | (1 << WGM30);
    TCCR3B = (1 << WGM32) | (1 << CS30);
    TCCR4A = (1 << COM4A1) | (1 << WGM41) | (1 << WGM40);
    TCCR4B = (1 << WGM42) | (1 << CS40);
    DDRE |= (1 << PE3) | (1 << PE4);
    DDRH |= (1 << PH3) | (1 << PH4);
    hal->uart_write = uart_write;
    hal->ticks = ticks;
    hal->adc_read = adc_read;
    hal->analog_write = analog_write;
    hal->digital_write = digital_write;
    hal->ctx = 0;
    hal->tick_hz = HB_AVR_TICK_HZ;
}
