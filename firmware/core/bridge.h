/* The bridge's protocol engine: HELLO / IDENTIFY, acknowledged commands, the boot counter
 * in every header, and the fixed-rate sampling scheduler. A device (fsrband.c,
 * semglove.c) plugs in through hb_device_t. */
#ifndef HB_BRIDGE_H
#define HB_BRIDGE_H

#include <stdint.h>

#include "frame.h"
#include "hal.h"

typedef struct hb_device {
    uint8_t kind;        /* HB_KIND_* */
    uint8_t stream_type; /* the periodic frame's type */
    uint32_t min_period_us;
    /* HELLO's device layout part; returns its length */
    uint8_t (*layout)(void *self, uint8_t *out);
    /* the periodic payload for the sample due at `tick`; returns its length */
    uint8_t (*sample)(void *self, const hb_hal_t *hal, uint32_t tick, uint8_t *out);
    /* a device command; sets *status (HB_ACK_*) and *value */
    void (*command)(void *self, const hb_hal_t *hal, const hb_frame_t *f, uint32_t tick, uint8_t *status, uint16_t *value);
    /* HEARTBEAT arrived (feeds a command watchdog); may be NULL */
    void (*heartbeat)(void *self, uint32_t tick);
    /* called on every pass of the main loop (watchdog ramps, outputs); may be NULL */
    void (*poll)(void *self, const hb_hal_t *hal, uint32_t tick);
    /* START_STREAM with `period_us`, first sample due at `first_tick`: returns HB_ACK_OK
     * or a refusal (nothing started); may be NULL (any period the bridge accepts) */
    uint8_t (*start)(void *self, uint32_t period_us, uint32_t first_tick);
    /* power-up state */
    void (*boot)(void *self, const hb_hal_t *hal);
    void *self;
} hb_device_t;

typedef struct hb_bridge {
    const hb_hal_t *hal;
    const hb_device_t *dev;
    hb_decoder_t dec;
    uint16_t seq;
    uint8_t boot;     /* boot counter (from EEPROM on a board) */
    char serial[8];   /* ASCII, NUL padded */
    uint8_t streaming;
    uint32_t period_ticks;
    uint32_t next_tick;
    uint32_t overruns; /* samples skipped because the loop fell a whole period behind */
    uint8_t wire[HB_MAX_WIRE_SIZE];
    uint8_t payload[HB_MAX_PAYLOAD];
} hb_bridge_t;

/* a device's command may add this to its status: the bridge stops the stream (e.g. a
 * new EMG configuration) and sends the status without it */
#define HB_STATUS_STOP_STREAM 0x80

/* power-up: reset state, send HELLO; `boot` is this boot's counter value */
void hb_bridge_boot(hb_bridge_t *b, const hb_hal_t *hal, const hb_device_t *dev, uint8_t boot, const char *serial);
/* one byte from the host's UART */
void hb_bridge_rx(hb_bridge_t *b, uint8_t byte);
/* run the scheduler and the device (call as often as possible) */
void hb_bridge_poll(hb_bridge_t *b);
/* send a frame under the next sequence number */
void hb_bridge_send(hb_bridge_t *b, uint8_t type, const uint8_t *payload, uint8_t len);

#endif
