/*
 * Run the ATmega2560 bridge image under simavr, with UART0 on a pseudo-terminal and the
 * ADC inputs driven from a file:
 *
 *   avr-harness FIRMWARE.elf [--adc FILE]
 *
 * Prints "PTY /dev/pts/N" on stdout; the host opens that path as the bridge's serial
 * port. FILE holds up to 16 whitespace-separated millivolt values, ADC0..ADC15, re-read
 * whenever it changes. SIGUSR1 resets the MCU (a reboot: RAM and registers reset, EEPROM
 * kept, so the boot counter advances); SIGTERM ends the run. The simulated MCU is paced
 * to the wall clock (it never runs ahead of real time), so its timers and UART keep the
 * rates the firmware expects.
 *
 * simavr 1.6 (Debian bookworm) models only ADC0-ADC7 (`adc_values[8]` in avr_adc.h) and
 * reads nothing on the ATmega2560's ADC8-ADC15. The harness routes every channel through
 * simavr's slot 0: it tags each mux setting with its channel number, and when the
 * firmware starts a conversion (ADC_IRQ_OUT_TRIGGER) puts that channel's voltage in the
 * slot, which simavr reads when the firmware reads ADCL. The firmware's own register
 * writes (ADMUX, ADCSRB.MUX5) decide the channel, exactly as on the silicon.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "avr_adc.h"
#include "avr_eeprom.h"
#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_irq.h"

static volatile sig_atomic_t stop, reset_requested;
static void on_term(int s) { (void)s; stop = 1; }
static void on_usr1(int s) { (void)s; reset_requested = 1; }

static int master = -1;
static int xoff;
static uint8_t out[4096];
static size_t out_n;

static void flush_out(void) {
    size_t i = 0;
    while (i < out_n) {
        ssize_t k = write(master, out + i, out_n - i);
        if (k <= 0) break; /* nobody reading (full pty): the bytes are lost, as on a wire */
        i += (size_t)k;
    }
    out_n = 0;
}

static void uart_out(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq; (void)param;
    if (out_n == sizeof out) flush_out();
    out[out_n++] = (uint8_t)value;
}
static void uart_xon(struct avr_irq_t *irq, uint32_t value, void *param) { (void)irq; (void)value; (void)param; xoff = 0; }
static void uart_xoff(struct avr_irq_t *irq, uint32_t value, void *param) { (void)irq; (void)value; (void)param; xoff = 1; }

static unsigned adc_mv[16];
static avr_irq_t *adc_slot0;

static void adc_trigger(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq; (void)param;
    union { avr_adc_mux_t mux; uint32_t v; } e;
    memset(&e, 0, sizeof e);
    e.v = value;
    if (e.mux.kind == ADC_MUX_SINGLE && e.mux.diff < 16) avr_raise_irq(adc_slot0, adc_mv[e.mux.diff]);
}

static int route_adc(avr_t *avr) {
    for (avr_io_t *io = avr->io_port; io; io = io->next) {
        if (strcmp(io->kind, "adc") != 0) continue;
        avr_adc_t *adc = (avr_adc_t *)io;
        if (!adc->mux[5].reg) adc->mux[5] = (avr_regbit_t)AVR_IO_REGBIT(0x7B, 3); /* ADCSRB.MUX5 */
        for (unsigned c = 0; c < 16; c++) {
            unsigned index = c < 8 ? c : 32 + (c - 8);
            avr_adc_mux_t m = {.kind = ADC_MUX_SINGLE, .src = 0, .diff = c, .gain = 0};
            adc->muxmode[index] = m;
        }
        return 0;
    }
    return -1;
}

static double wall_s(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + t.tv_nsec * 1e-9;
}

static void load_adc(avr_t *avr, const char *path, struct timespec *mtime) {
    struct stat st;
    if (!path || stat(path, &st) != 0) return;
    if (st.st_mtim.tv_sec == mtime->tv_sec && st.st_mtim.tv_nsec == mtime->tv_nsec) return;
    FILE *f = fopen(path, "r");
    if (!f) return;
    unsigned mv[16];
    int n = 0;
    while (n < 16 && fscanf(f, "%u", &mv[n]) == 1) n++;
    fclose(f);
    if (n == 0) return; /* caught mid-write: retry */
    (void)avr;
    for (int i = 0; i < n; i++) adc_mv[i] = mv[i] > 5000 ? 5000 : mv[i];
    *mtime = st.st_mtim;
}

int main(int argc, char **argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: %s FIRMWARE.elf [--adc FILE]\n", argv[0]);
        return 2;
    }
    const char *adc_path = (argc >= 4 && !strcmp(argv[2], "--adc")) ? argv[3] : NULL;
    elf_firmware_t fw;
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(argv[1], &fw) != 0) {
        fprintf(stderr, "cannot read %s\n", argv[1]);
        return 1;
    }
    avr_t *avr = avr_make_mcu_by_name("atmega2560");
    if (!avr) {
        fprintf(stderr, "simavr has no atmega2560 core\n");
        return 1;
    }
    avr_init(avr);
    avr->log = 0;
    avr_load_firmware(avr, &fw);
    avr->frequency = 16000000;
    avr->vcc = avr->avcc = avr->aref = 5000;

    uint32_t flags = 0;
    avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~AVR_UART_FLAG_STDIO; /* the bytes are binary frames, not console text */
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), uart_out, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), uart_xon, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), uart_xoff, NULL);
    avr_irq_t *uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);

    master = posix_openpt(O_RDWR | O_NOCTTY);
    if (master < 0 || grantpt(master) || unlockpt(master)) {
        fprintf(stderr, "cannot open a pseudo-terminal: %s\n", strerror(errno));
        return 1;
    }
    const char *name = ptsname(master);
    int slave = open(name, O_RDWR | O_NOCTTY); /* kept open: the host may close and reopen */
    struct termios t;
    if (slave >= 0 && tcgetattr(slave, &t) == 0) {
        cfmakeraw(&t);
        tcsetattr(slave, TCSANOW, &t);
    }
    fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
    printf("PTY %s\n", name);
    fflush(stdout);

    signal(SIGTERM, on_term);
    signal(SIGINT, on_term);
    signal(SIGUSR1, on_usr1);
    struct timespec adc_mtime = {0, 0};
    if (route_adc(avr) != 0) {
        fprintf(stderr, "this simavr has no ADC on the atmega2560\n");
        return 1;
    }
    adc_slot0 = avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_OUT_TRIGGER), adc_trigger, NULL);
    load_adc(avr, adc_path, &adc_mtime);

    uint8_t in[512];
    size_t in_n = 0, in_i = 0;
    double t0 = wall_s();
    uint64_t cycles = 0;       /* simulated cycles since start, across resets */
    uint64_t last_cycle = avr->cycle;
    unsigned long resets = 0;
    for (unsigned long n = 0; !stop; n++) {
        int state = avr_run(avr);
        if (state == cpu_Done || state == cpu_Crashed) {
            fprintf(stderr, "the MCU stopped (state %d)\n", state);
            break;
        }
        if (in_i < in_n && !xoff) avr_raise_irq(uart_in, in[in_i++]);
        if (n % 256) continue;
        cycles += avr->cycle >= last_cycle ? avr->cycle - last_cycle : avr->cycle;
        last_cycle = avr->cycle;
        flush_out();
        if (in_i == in_n) {
            ssize_t k = read(master, in, sizeof in);
            in_n = k > 0 ? (size_t)k : 0;
            in_i = 0;
        }
        if (n % 65536 == 0) load_adc(avr, adc_path, &adc_mtime);
        if (reset_requested) {
            reset_requested = 0;
            /* keep the EEPROM across the reset, as the silicon does */
            avr_eeprom_desc_t ee = {.ee = NULL, .offset = 0, .size = 0};
            uint8_t saved[4096];
            ee.size = sizeof saved;
            avr_ioctl(avr, AVR_IOCTL_EEPROM_GET, &ee);
            uint32_t size = ee.size < sizeof saved ? ee.size : sizeof saved;
            if (ee.ee) memcpy(saved, ee.ee, size);
            avr_reset(avr);
            if (ee.ee) {
                avr_eeprom_desc_t back = {.ee = saved, .offset = 0, .size = size};
                avr_ioctl(avr, AVR_IOCTL_EEPROM_SET, &back);
            }
            last_cycle = avr->cycle;
            xoff = 0;
            fprintf(stderr, "reset %lu\n", ++resets);
        }
        double ahead = (double)cycles / avr->frequency - (wall_s() - t0);
        if (ahead > 0.002) usleep((useconds_t)(ahead * 1e6));
    }
    return 0;
}
