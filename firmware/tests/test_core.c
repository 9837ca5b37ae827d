/* Unit tests of the portable core on a fake board (make -C firmware test).
 * Expected values are the protocol document's and standard references (CRC check value,
 * COBS examples), or arithmetic from the device facts, never output of this code. */
#include <stdio.h>
#include <string.h>

#include "../core/bridge.h"
#include "../core/emg.h"
#include "../core/fsrband.h"
#include "../core/semglove.h"

static int failures, checks;
#define CHECK(cond) do { checks++; if (!(cond)) { failures++; fprintf(stderr, "%s:%d: CHECK(%s) failed\n", __FILE__, __LINE__, #cond); } } while (0)

/* -- a fake board -------------------------------------------------------------------- */
typedef struct {
    uint8_t out[1 << 16];
    size_t n;
    uint32_t now;
    uint16_t adc[16];
    uint16_t analog[4];
    uint8_t pins[4];
} fake_t;

static void f_write(void *c, const uint8_t *d, uint16_t n) {
    fake_t *f = c;
    if (f->n + n > sizeof f->out) { fprintf(stderr, "fake UART overflow\n"); return; }
    memcpy(f->out + f->n, d, n);
    f->n += n;
}
static uint32_t f_ticks(void *c) { return ((fake_t *)c)->now; }
static uint16_t f_adc(void *c, uint8_t ch) { return ((fake_t *)c)->adc[ch]; }
static void f_analog(void *c, uint8_t ch, uint16_t v) { ((fake_t *)c)->analog[ch] = v; }
static void f_digital(void *c, uint8_t p, uint8_t v) { ((fake_t *)c)->pins[p] = v; }

static fake_t fake;
static hb_hal_t hal = {f_write, f_ticks, f_adc, f_analog, f_digital, &fake, 1000000u};

/* decode what the bridge sent since the last call (host-side view: HELLO re-bases) */
static hb_decoder_t host;
static hb_frame_t got[64];
static uint8_t got_payload[64][HB_MAX_PAYLOAD];
static int take(void) {
    int k = 0;
    hb_frame_t f;
    for (size_t i = 0; i < fake.n; i++) {
        if (hb_decoder_feed(&host, fake.out[i], &f) && k < 64) {
            got[k] = f;
            memcpy(got_payload[k], f.payload, f.len);
            got[k].payload = got_payload[k];
            k++;
        }
    }
    fake.n = 0;
    return k;
}

static uint16_t host_seq;
static void command(hb_bridge_t *b, uint8_t type, const uint8_t *payload, uint8_t len) {
    uint8_t wire[HB_MAX_WIRE_SIZE];
    size_t n = hb_encode_frame(type, host_seq++, 0, payload, len, wire);
    for (size_t i = 0; i < n; i++) hb_bridge_rx(b, wire[i]);
}

static void run_until(hb_bridge_t *b, uint32_t t, uint32_t step) {
    while ((int32_t)(t - fake.now) > 0) {
        fake.now += step;
        hb_bridge_poll(b);
    }
}

/* -- framing ------------------------------------------------------------------------- */
static uint16_t crc_bitwise(const uint8_t *d, size_t n) { /* the textbook definition */
    uint16_t crc = 0xFFFF;
    for (size_t i = 0; i < n; i++) {
        crc ^= (uint16_t)(d[i] << 8);
        for (int b = 0; b < 8; b++) crc = (crc & 0x8000) ? (uint16_t)((crc << 1) ^ 0x1021) : (uint16_t)(crc << 1);
    }
    return crc;
}

static void test_crc(void) {
    CHECK(hb_crc16((const uint8_t *)"123456789", 9, 0xFFFF) == 0x29B1); /* CRC-16/CCITT-FALSE check */
    CHECK(hb_crc16(NULL, 0, 0xFFFF) == 0xFFFF);
    uint8_t data[256];
    uint32_t x = 12345;
    int same = 1;
    for (int n = 0; n < 256; n++) {
        x = x * 1103515245u + 12345u;
        data[n] = (uint8_t)(x >> 16);
        same = same && hb_crc16(data, (size_t)n + 1, 0xFFFF) == crc_bitwise(data, (size_t)n + 1);
    }
    CHECK(same);
}

static void test_cobs(void) {
    /* examples of the protocol document (and the COBS paper) */
    static const uint8_t a[] = {0x11, 0x22, 0x00, 0x33}, ea[] = {0x03, 0x11, 0x22, 0x02, 0x33};
    static const uint8_t z[] = {0x00}, ez[] = {0x01, 0x01};
    uint8_t out[300], back[300];
    CHECK(hb_cobs_encode(a, 4, out) == 5 && !memcmp(out, ea, 5));
    CHECK(hb_cobs_decode(out, 5, back) == 4 && !memcmp(back, a, 4));
    CHECK(hb_cobs_encode(z, 1, out) == 2 && !memcmp(out, ez, 2));
    uint8_t run[254];
    for (int i = 0; i < 254; i++) run[i] = (uint8_t)(i + 1);
    size_t n = hb_cobs_encode(run, 254, out);
    CHECK(n == 256 && out[0] == 0xFF && out[255] == 0x01);
    CHECK(hb_cobs_decode(out, n, back) == 254 && !memcmp(back, run, 254));
    static const uint8_t truncated[] = {0x05, 0x11};
    CHECK(hb_cobs_decode(truncated, 2, back) == -1);
}

static void test_documented_frame(void) {
    /* the example of docs/backends/serial-bridge.md: type 0x21, seq 0x0102, boot 5, payload 00 07 */
    static const uint8_t payload[] = {0x00, 0x07};
    static const uint8_t body[] = {2, 0x21, 0x02, 0x01, 5, 2, 0x00, 0x07};
    uint8_t wire[HB_MAX_WIRE_SIZE], expect[16], back[16];
    size_t n = hb_encode_frame(0x21, 0x0102, 5, payload, 2, wire);
    size_t e = hb_cobs_encode(body, sizeof body, expect);
    CHECK(n == e + 5 && !memcmp(wire, expect, e) && wire[n - 1] == 0);
    CHECK(hb_cobs_decode(wire, e, back) == (int)sizeof body && !memcmp(back, body, sizeof body));
    uint32_t v = 0;
    for (size_t i = e; i < e + 4; i++) { CHECK(wire[i] & 0x80); v = (v << 7) | (wire[i] & 0x7F); }
    CHECK((v & 0xFFF) == e && (v >> 12) == hb_crc16(wire, e, 0xFFFF));
}

static void test_every_single_bit_flip_is_rejected(void) {
    static const uint8_t payload[] = {1, 0, 2, 128, 0, 0, 255, 64, 0, 9};
    uint8_t wire[HB_MAX_WIRE_SIZE];
    size_t n = hb_encode_frame(0x20, 513, 3, payload, sizeof payload, wire);
    int leaked = 0;
    for (size_t bit = 0; bit < n * 8; bit++) {
        hb_decoder_t d;
        hb_frame_t f;
        hb_decoder_init(&d, 0xFF);
        uint8_t bad[HB_MAX_WIRE_SIZE];
        memcpy(bad, wire, n);
        bad[bit / 8] ^= (uint8_t)(1u << (bit % 8));
        for (size_t i = 0; i < n; i++) leaked += hb_decoder_feed(&d, bad[i], &f);
        leaked += hb_decoder_feed(&d, 0, &f);
    }
    CHECK(leaked == 0);
}

static void test_decoder_sequence_rules(void) {
    hb_decoder_t d;
    hb_frame_t f;
    uint8_t wire[HB_MAX_WIRE_SIZE];
    int delivered = 0;
    hb_decoder_init(&d, HB_HELLO);
#define FEED(type, seq, boot) do { size_t n_ = hb_encode_frame(type, seq, boot, (const uint8_t *)"x", 1, wire); \
        for (size_t i_ = 0; i_ < n_; i_++) delivered += hb_decoder_feed(&d, wire[i_], &f); } while (0)
    for (uint16_t s = 0; s < 100; s++) FEED(0x20, s, 7);
    CHECK(delivered == 100);
    FEED(0x20, 99, 7);  /* an exact repeat */
    FEED(0x20, 90, 7);  /* inside the duplicate window */
    FEED(0x20, 3, 7);   /* 97 behind, same boot: not a reboot, an old frame */
    CHECK(delivered == 100 && d.stats.duplicates == 2 && d.stats.stale == 1 && d.stats.restarts == 0);
    FEED(0x20, 103, 7); /* 100..102 lost */
    CHECK(delivered == 101 && d.stats.sequence_gaps == 3);
    FEED(0x03, 0, 8);   /* a new boot counter: the bridge rebooted (its HELLO lost) */
    CHECK(delivered == 102 && d.stats.restarts == 1 && d.stats.stale == 1);
#undef FEED
}

/* -- FSR bands ----------------------------------------------------------------------- */
static void test_fsrband(void) {
    static hb_bridge_t b;
    static hb_fsrband_t fsr;
    hb_device_t dev;
    memset(&fake, 0, sizeof fake);
    hb_decoder_init(&host, HB_HELLO);
    for (int i = 0; i < 16; i++) fake.adc[i] = (uint16_t)(100 * i + 7);
    hb_fsrband_defaults(&fsr, 12, 5000, 12, 5000);
    hb_fsrband_device(&fsr, &dev);
    fake.now = 123;
    hb_bridge_boot(&b, &hal, &dev, 42, "FSRTEST1");
    int k = take();
    /* HELLO unasked after boot: kind 1, fw 2.0, 1 MHz ticks, serial, layout 2 bands 8 + 4 */
    CHECK(k == 1 && got[0].type == HB_HELLO && got[0].boot == 42 && got[0].seq == 0);
    static const uint8_t hello[] = {1, 2, 0, 0x40, 0x42, 0x0F, 0x00, 'F', 'S', 'R', 'T', 'E', 'S', 'T', '1',
                                    2, 8, 4, 12, 0x88, 0x13, 12, 0x88, 0x13, 0xA0, 0x86, 0x01, 0x00};
    CHECK(got[0].len == sizeof hello && !memcmp(got[0].payload, hello, sizeof hello));
    command(&b, HB_IDENTIFY, NULL, 0);
    CHECK(take() == 1 && got[0].type == HB_HELLO && got[0].seq == 1);

    /* SET_EXCITATION 1500 mV (the seed's calibrated Vin) on SBw: 12-bit DAC over 5 V gives
     * code round(1500 * 4095 / 5000) = 1229, which applies round(1229 * 5000 / 4095) = 1501 mV */
    uint8_t p[3] = {1, 0xDC, 0x05};
    command(&b, HB_FSR_SET_EXCITATION, p, 3);
    CHECK(take() == 1 && got[0].type == HB_ACK && got[0].payload[2] == HB_ACK_OK);
    CHECK(hb_get_u16(got[0].payload + 3) == 1501 && fake.analog[1] == 1229);
    uint8_t bad[3] = {2, 0x10, 0x00}; /* no third band */
    command(&b, HB_FSR_SET_EXCITATION, bad, 3);
    CHECK(take() == 1 && got[0].payload[2] == HB_ACK_OUT_OF_RANGE);
    uint8_t high[3] = {0, 0x89, 0x13}; /* 5001 mV */
    command(&b, HB_FSR_SET_EXCITATION, high, 3);
    CHECK(take() == 1 && got[0].payload[2] == HB_ACK_OUT_OF_RANGE && fake.analog[0] == 0);

    /* START_STREAM at 1 kHz: samples at every multiple of 1000 ticks after the command */
    uint8_t period[4] = {0xE8, 0x03, 0, 0};
    command(&b, HB_START_STREAM, period, 4);
    CHECK(take() == 1 && got[0].payload[2] == HB_ACK_OK);
    run_until(&b, 5500, 50);
    k = take();
    CHECK(k == 5);
    for (int i = 0; i < k; i++) {
        CHECK(got[i].type == HB_FSR_SAMPLES && got[i].len == 4 + 4 + 24);
        CHECK(hb_get_u32(got[i].payload) == (uint32_t)(1000 * (i + 1)));
    }
    CHECK(hb_get_u16(got[0].payload + 4) == 0 && hb_get_u16(got[0].payload + 6) == 1501);
    CHECK(hb_get_u16(got[0].payload + 8) == 7 && hb_get_u16(got[0].payload + 8 + 2 * 11) == 1107);
    /* a loop that stalls 3.5 periods skips the missed samples instead of bursting them */
    fake.now = 9000;
    hb_bridge_poll(&b);
    k = take();
    CHECK(k == 1 && hb_get_u32(got[0].payload) == 6000 && b.overruns == 3);
    uint8_t odd[4] = {0xF4, 0x01, 0, 0}; /* 500 us: allowed */
    command(&b, HB_START_STREAM, odd, 4);
    CHECK(take() == 1 && got[0].payload[2] == HB_ACK_OK);
    uint8_t fast[4] = {0x64, 0, 0, 0}; /* 100 us: faster than the bridge samples */
    command(&b, HB_START_STREAM, fast, 4);
    CHECK(take() == 1 && got[0].payload[2] == HB_ACK_OUT_OF_RANGE);
    command(&b, HB_STOP_STREAM, NULL, 0);
    CHECK(take() == 1 && got[0].payload[2] == HB_ACK_OK);
    run_until(&b, 20000, 100);
    CHECK(take() == 0);
    command(&b, 0x77, NULL, 0);
    CHECK(take() == 1 && got[0].payload[2] == HB_ACK_UNKNOWN_COMMAND);

    /* a restarted host begins at seq 0 again: its IDENTIFY re-bases the bridge's tracking */
    host_seq = 0;
    command(&b, HB_IDENTIFY, NULL, 0);
    CHECK(take() == 1 && got[0].type == HB_HELLO);
    /* a second boot: the counter in the header changes, the host decoder sees a restart */
    hb_bridge_boot(&b, &hal, &dev, 43, "FSRTEST1");
    CHECK(take() == 1 && got[0].boot == 43 && host.stats.restarts == 1 && fake.analog[1] == 0);
}

/* -- SEM Glove ----------------------------------------------------------------------- */
static uint16_t last_applied(int k) { return hb_get_u16(got[k - 1].payload + 7); }

static void test_semglove(void) {
    static hb_bridge_t b;
    static hb_semglove_t g;
    hb_device_t dev;
    memset(&fake, 0, sizeof fake);
    hb_decoder_init(&host, HB_HELLO);
    host_seq = 0;
    fake.adc[12] = 4095; /* thumb at full scale: 20000 mN */
    fake.adc[13] = 2048; /* index: round(2048 * 20000 / 4095) = 10002 mN */
    hb_semglove_defaults(&g, 12, 12);
    hb_semglove_device(&g, &dev);
    hb_bridge_boot(&b, &hal, &dev, 1, "SEMTEST1");
    CHECK(take() == 1 && got[0].type == HB_HELLO && got[0].payload[0] == HB_KIND_SEMGLOVE);
    uint8_t level[2] = {0xF4, 0x01}; /* 500 permille before ENABLE */
    command(&b, HB_GLOVE_SET_ASSIST, level, 2);
    CHECK(take() == 1 && got[0].payload[2] == HB_ACK_NOT_ENABLED);
    uint8_t period[4] = {0x10, 0x27, 0, 0}; /* 10 ms */
    command(&b, HB_START_STREAM, period, 4);
    take();
    uint8_t enable[4] = {0xF4, 0x01, 0xD0, 0x07}; /* watchdog 500 ms, ramp 2000 permille/s */
    command(&b, HB_GLOVE_ENABLE, enable, 4);
    CHECK(take() == 1 && got[0].payload[2] == HB_ACK_OK && hb_get_u16(got[0].payload + 3) == 500);
    command(&b, HB_GLOVE_SET_ASSIST, level, 2);
    CHECK(take() == 1 && got[0].payload[2] == HB_ACK_OK && hb_get_u16(got[0].payload + 3) == 500);
    uint32_t t_cmd = fake.now;
    /* slew 4000 permille/s: 500 permille reached after 125 ms */
    run_until(&b, t_cmd + 100000, 1000);
    int k = take();
    CHECK(k >= 9 && last_applied(k) == 400);
    CHECK(got[k - 1].payload[4] == HB_GLOVE_FLAG_ENABLED && fake.pins[0] == 1);
    CHECK(hb_get_u16(got[k - 1].payload + 9) == 20000 && hb_get_u16(got[k - 1].payload + 11) == 10002);
    run_until(&b, t_cmd + 400000, 1000);
    k = take();
    CHECK(last_applied(k) == 500 && fake.analog[2] == 2047); /* 500 permille of a 12-bit output */
    /* no command for 500 ms: trip, ramp 500 permille down at 2000 permille/s = 250 ms */
    run_until(&b, t_cmd + 600000, 1000);
    k = take();
    CHECK(got[k - 1].payload[4] == (HB_GLOVE_FLAG_ENABLED | HB_GLOVE_FLAG_WATCHDOG));
    CHECK(last_applied(k) == 300 && g.trips == 1); /* 100 ms into the ramp */
    run_until(&b, t_cmd + 760000, 1000);
    k = take();
    CHECK(last_applied(k) == 0 && got[k - 1].payload[4] == HB_GLOVE_FLAG_WATCHDOG && fake.pins[0] == 0);
    command(&b, HB_GLOVE_SET_ASSIST, level, 2);
    CHECK(take() == 1 && got[0].payload[2] == HB_ACK_WATCHDOG_TRIPPED);
    /* enable again, heartbeats keep the watchdog quiet */
    command(&b, HB_GLOVE_ENABLE, enable, 4);
    command(&b, HB_GLOVE_SET_ASSIST, level, 2);
    take();
    int quiet = 1;
    for (int i = 0; i < 10; i++) {
        run_until(&b, fake.now + 300000, 1000);
        command(&b, HB_HEARTBEAT, NULL, 0);
        k = take();
        quiet = quiet && last_applied(k - 1) == 500;
    }
    CHECK(g.trips == 1 && quiet);
    /* DISABLE ramps down, then unpowers */
    command(&b, HB_GLOVE_DISABLE, NULL, 0);
    run_until(&b, fake.now + 300000, 1000);
    k = take();
    CHECK(last_applied(k) == 0 && got[k - 1].payload[4] == 0 && g.trips == 1);
    uint8_t too_much[2] = {0xE9, 0x03}; /* 1001 permille */
    command(&b, HB_GLOVE_SET_ASSIST, too_much, 2);
    CHECK(take() == 1 && got[0].payload[2] == HB_ACK_OUT_OF_RANGE);
    uint8_t long_wd[4] = {0x89, 0x13, 0xD0, 0x07}; /* 5001 ms > the longest watchdog */
    command(&b, HB_GLOVE_ENABLE, long_wd, 4);
    CHECK(take() == 1 && got[0].payload[2] == HB_ACK_OUT_OF_RANGE);
}

/* -- EMG ----------------------------------------------------------------------------- */
static void test_emg(void) {
    static hb_bridge_t b;
    static hb_emg_t e;
    hb_device_t dev;
    memset(&fake, 0, sizeof fake);
    hb_decoder_init(&host, HB_HELLO);
    host_seq = 0;
    fake.adc[0] = 2048 + 100; /* channel 0: +100 counts about mid-rail */
    fake.adc[1] = 2048 - 7;
    hb_emg_defaults(&e, 2, 12, 250);
    hb_emg_device(&e, &dev);
    hb_bridge_boot(&b, &hal, &dev, 9, "EMGTEST1");
    CHECK(take() == 1 && got[0].payload[0] == HB_KIND_EMG);
    /* layout of codec.py: channels, bits, vref u32, gain x100 u16, min period u16, max spp, n gains, gains */
    static const uint8_t lay[] = {2, 12, 0xA0, 0x25, 0x26, 0x00, 0x30, 0x75, 0xFA, 0x00, 64, 1, 1};
    CHECK(got[0].len == 15 + sizeof lay && !memcmp(got[0].payload + 15, lay, sizeof lay));
    uint8_t cfg[4] = {0xF4, 0x01, 4, 1}; /* 500 us, 4 samples per packet, gain 1 */
    command(&b, HB_EMG_CONFIGURE, cfg, 4);
    CHECK(take() == 1 && got[0].payload[2] == HB_ACK_OK && hb_get_u16(got[0].payload + 3) == 500);
    uint8_t gain2[4] = {0xF4, 0x01, 4, 2}; /* no PGA: gain 2 is refused */
    command(&b, HB_EMG_CONFIGURE, gain2, 4);
    CHECK(take() == 1 && got[0].payload[2] == HB_ACK_OUT_OF_RANGE);
    uint8_t too_many[4] = {0xF4, 0x01, 62, 1}; /* 62 x 2 = 124 values > 122 per packet */
    command(&b, HB_EMG_CONFIGURE, too_many, 4);
    CHECK(take() == 1 && got[0].payload[2] == HB_ACK_OUT_OF_RANGE);
    uint8_t wrong[4] = {0xE8, 0x03, 0, 0}; /* 1000 us is not 4 x 500 us */
    command(&b, HB_START_STREAM, wrong, 4);
    CHECK(take() == 1 && got[0].payload[2] == HB_ACK_OUT_OF_RANGE);
    uint8_t packet[4] = {0xD0, 0x07, 0, 0}; /* 2000 us */
    fake.now = 100;
    command(&b, HB_START_STREAM, packet, 4);
    CHECK(take() == 1 && got[0].payload[2] == HB_ACK_OK);
    run_until(&b, 6500, 50);
    int k = take();
    CHECK(k == 3);
    for (int i = 0; i < k; i++) {
        const uint8_t *p = got[i].payload;
        CHECK(got[i].type == HB_EMG_SAMPLES && got[i].len == 10 + 4 * 2 * 2 && p[9] == 4 && p[8] == 0);
        CHECK(hb_get_u32(p + 4) == (uint32_t)(4 * i));                          /* first_sample */
        CHECK(hb_get_u32(p) == (uint32_t)(2000 * (i + 1) - 3 * 500));           /* tick of the first sample */
        CHECK((int16_t)hb_get_u16(p + 10) == 100 && (int16_t)hb_get_u16(p + 12) == -7);
    }
    fake.adc[1] = 4095; /* a rail */
    run_until(&b, 8500, 50);
    /* the packet due at 8000 holds the samples of 6500 (taken before the change) .. 8000 */
    CHECK(take() == 1 && got[0].payload[8] == HB_EMG_STATUS_CLIPPED && (int16_t)hb_get_u16(got[0].payload + 16) == 2047);
    /* a new configuration stops the stream */
    command(&b, HB_EMG_CONFIGURE, cfg, 4);
    take();
    run_until(&b, 20000, 50);
    CHECK(take() == 0);
}

int main(void) {
    test_crc();
    test_cobs();
    test_documented_frame();
    test_every_single_bit_flip_is_rejected();
    test_decoder_sequence_rules();
    test_fsrband();
    test_semglove();
    test_emg();
    printf("%d checks, %d failed\n", checks, failures);
    return failures ? 1 : 0;
}
