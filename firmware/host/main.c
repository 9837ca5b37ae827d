/*
 * Host build of the bridge firmware: the portable core on a simulated board.
 *
 *   handctl-bridge --device fsrband|semglove|emg [--channels N] [--adc FILE]
 *                  [--boot-file FILE] [--serial NAME] [--link PATH]
 *
 * The UART is a pseudo-terminal: the program prints "PTY /dev/pts/N" on stdout and serves
 * the bridge there, so `fsrband+serial:///dev/pts/N` opens it like a USB serial device.
 * ADC inputs come from FILE (whitespace-separated counts, one per ADC channel, re-read
 * whenever the file changes) or, without --adc, from a generator (a slow sine per
 * channel). The boot counter lives in --boot-file (the EEPROM of a board): each start of
 * the process is one boot, and so is SIGUSR1 (a brown-out: the core boots again on the
 * same pty, HELLO and all); SIGUSR2 reboots the same way but loses the HELLO on the wire,
 * the case a host must notice by itself. With --verbose analog outputs go to stderr.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "../core/bridge.h"
#include "../core/emg.h"
#include "../core/fsrband.h"
#include "../core/semglove.h"

#define ADC_CHANNELS 16
#define ADC_BITS 12

typedef struct {
    int fd;
    struct timespec t0;
    const char *adc_path;
    struct timespec adc_mtime;
    uint16_t adc[ADC_CHANNELS];
    int generator;
    int verbose;
    int mute; /* drop UART output (a HELLO lost on the wire) */
} board_t;

static volatile sig_atomic_t stop, reboot;
static void on_signal(int sig) { (void)sig; stop = 1; }
static void on_reboot(int sig) { reboot = sig == SIGUSR2 ? 2 : 1; }

static void uart_write(void *ctx, const uint8_t *data, uint16_t n) {
    board_t *b = ctx;
    if (b->mute) return;
    while (n) {
        ssize_t k = write(b->fd, data, n);
        if (k < 0) {
            if (errno == EINTR) continue;
            if (errno == EAGAIN || errno == EIO) return; /* nobody reading: lost, as on a wire */
            return;
        }
        data += k;
        n = (uint16_t)(n - k);
    }
}

static uint32_t ticks(void *ctx) {
    board_t *b = ctx;
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    int64_t us = (int64_t)(t.tv_sec - b->t0.tv_sec) * 1000000 + (t.tv_nsec - b->t0.tv_nsec) / 1000;
    return (uint32_t)us;
}

static void load_adc(board_t *b) {
    struct stat st;
    if (!b->adc_path || stat(b->adc_path, &st) != 0) return;
    if (st.st_mtim.tv_sec == b->adc_mtime.tv_sec && st.st_mtim.tv_nsec == b->adc_mtime.tv_nsec) return;
    FILE *f = fopen(b->adc_path, "r");
    if (!f) return;
    uint16_t values[ADC_CHANNELS];
    int n = 0;
    unsigned v;
    while (n < ADC_CHANNELS && fscanf(f, "%u", &v) == 1) values[n++] = (uint16_t)(v > 4095 ? 4095 : v);
    fclose(f);
    if (n == 0) return; /* caught mid-write: keep the previous values, retry next time */
    memcpy(b->adc, values, (size_t)n * sizeof values[0]);
    b->adc_mtime = st.st_mtim;
}

static uint16_t adc_read(void *ctx, uint8_t ch) {
    board_t *b = ctx;
    if (ch >= ADC_CHANNELS) return 0;
    if (b->generator) {
        double t = ticks(ctx) / 1e6;
        return (uint16_t)lround(2048 + 1500 * sin(2 * M_PI * 0.5 * t + ch));
    }
    return b->adc[ch];
}

static void analog_write(void *ctx, uint8_t ch, uint16_t code) {
    board_t *b = ctx;
    if (b->verbose) fprintf(stderr, "analog_write %u %u\n", ch, code);
}

static void digital_write(void *ctx, uint8_t pin, uint8_t level) {
    board_t *b = ctx;
    if (b->verbose) fprintf(stderr, "digital_write %u %u\n", pin, level);
}

static uint8_t next_boot(const char *path) {
    unsigned boot = 0;
    if (path) {
        FILE *f = fopen(path, "r");
        if (f) {
            if (fscanf(f, "%u", &boot) != 1) boot = 0;
            fclose(f);
        }
    }
    boot = (boot + 1) & 0xFF;
    if (path) {
        FILE *f = fopen(path, "w");
        if (f) {
            fprintf(f, "%u\n", boot);
            fclose(f);
        }
    }
    return (uint8_t)boot;
}

static int open_pty(const char *link) {
    int fd = posix_openpt(O_RDWR | O_NOCTTY);
    if (fd < 0 || grantpt(fd) != 0 || unlockpt(fd) != 0) return -1;
    const char *name = ptsname(fd);
    if (!name) return -1;
    int slave = open(name, O_RDWR | O_NOCTTY); /* raw before the host opens it */
    if (slave >= 0) {
        struct termios t;
        if (tcgetattr(slave, &t) == 0) {
            cfmakeraw(&t);
            tcsetattr(slave, TCSANOW, &t);
        }
    }
    if (link) {
        unlink(link);
        if (symlink(name, link) != 0) fprintf(stderr, "cannot link %s: %s\n", link, strerror(errno));
    }
    printf("PTY %s\n", name);
    fflush(stdout);
    /* keep the slave open: a host closing and reopening the port must not hang up the master */
    (void)slave;
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
    return fd;
}

int main(int argc, char **argv) {
    const char *device = "fsrband", *boot_file = NULL, *serial = NULL, *link = NULL;
    int channels = 2;
    board_t board = {0};
    board.generator = 1;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--device") && v) device = argv[++i];
        else if (!strcmp(a, "--adc") && v) { board.adc_path = argv[++i]; board.generator = 0; }
        else if (!strcmp(a, "--boot-file") && v) boot_file = argv[++i];
        else if (!strcmp(a, "--serial") && v) serial = argv[++i];
        else if (!strcmp(a, "--link") && v) link = argv[++i];
        else if (!strcmp(a, "--channels") && v) channels = atoi(argv[++i]);
        else if (!strcmp(a, "--verbose")) board.verbose = 1;
        else {
            fprintf(stderr, "usage: %s --device fsrband|semglove|emg [--channels N] [--adc FILE] [--boot-file FILE] [--serial NAME] "
                            "[--link PATH] [--verbose]\n", argv[0]);
            return 2;
        }
    }
    clock_gettime(CLOCK_MONOTONIC, &board.t0);
    signal(SIGTERM, on_signal);
    signal(SIGINT, on_signal);
    signal(SIGPIPE, SIG_IGN);
    signal(SIGUSR1, on_reboot);
    signal(SIGUSR2, on_reboot);
    load_adc(&board);
    hb_hal_t hal = {uart_write, ticks, adc_read, analog_write, digital_write, &board, 1000000u};
    static hb_bridge_t bridge;
    static hb_fsrband_t fsr;
    static hb_semglove_t glove;
    static hb_emg_t emg;
    hb_device_t dev;
    if (!strcmp(device, "fsrband")) {
        hb_fsrband_defaults(&fsr, ADC_BITS, 5000, 12, 5000);
        hb_fsrband_device(&fsr, &dev);
        if (!serial) serial = "HOSTFSR1";
    } else if (!strcmp(device, "semglove")) {
        hb_semglove_defaults(&glove, ADC_BITS, 12);
        hb_semglove_device(&glove, &dev);
        if (!serial) serial = "HOSTSEM1";
    } else if (!strcmp(device, "emg")) {
        if (channels < 1 || channels > HB_EMG_MAX_CHANNELS) {
            fprintf(stderr, "--channels must be 1..%d\n", HB_EMG_MAX_CHANNELS);
            return 2;
        }
        hb_emg_defaults(&emg, (uint8_t)channels, ADC_BITS, HB_EMG_MIN_SAMPLE_PERIOD_US);
        hb_emg_device(&emg, &dev);
        if (!serial) serial = "HOSTEMG1";
    } else {
        fprintf(stderr, "unknown device %s (fsrband, semglove, emg)\n", device);
        return 2;
    }
    board.fd = open_pty(link);
    if (board.fd < 0) {
        fprintf(stderr, "cannot open a pseudo-terminal: %s\n", strerror(errno));
        return 1;
    }
    hb_bridge_boot(&bridge, &hal, &dev, next_boot(boot_file), serial);
    uint32_t last_adc = 0;
    while (!stop) {
        struct pollfd p = {board.fd, POLLIN, 0};
        /* wait for host bytes until the next sample is due (at most 1 ms) */
        int32_t wait_us = 1000;
        if (bridge.streaming) {
            int32_t due = (int32_t)(bridge.next_tick - ticks(&board));
            wait_us = due < 0 ? 0 : (due < 1000 ? due : 1000);
        }
        struct timespec ts = {0, (long)wait_us * 1000};
        if (ppoll(&p, 1, &ts, NULL) > 0 && (p.revents & POLLIN)) {
            uint8_t buf[512];
            ssize_t n = read(board.fd, buf, sizeof buf);
            for (ssize_t i = 0; i < n; i++) hb_bridge_rx(&bridge, buf[i]);
        }
        if (ticks(&board) - last_adc > 10000u) { /* re-read the ADC file every 10 ms */
            load_adc(&board);
            last_adc = ticks(&board);
        }
        hb_bridge_poll(&bridge);
        if (reboot) {
            board.mute = reboot == 2;
            reboot = 0;
            hb_bridge_boot(&bridge, &hal, &dev, next_boot(boot_file), serial);
            board.mute = 0;
        }
    }
    if (link) unlink(link);
    return 0;
}
