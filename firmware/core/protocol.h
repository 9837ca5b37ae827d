/*
 * handctl serial bridge protocol, version 2: the numbers both sides agree on.
 *
 * The byte-level specification is docs/backends/serial-bridge.md. The Python side
 * (handctl/drivers/bridge/framing.py and the *Protocol classes of the codecs) must agree
 * with every HB_ constant below: tests/firmware/test_protocol_constants.py parses this
 * file and compares, so neither side can change without the other.
 */
#ifndef HB_PROTOCOL_H
#define HB_PROTOCOL_H

/* framing */
#define HB_PROTOCOL_VERSION 2
#define HB_HEADER_SIZE 6 /* version, type, seq lo, seq hi, boot, length */
#define HB_TRAILER_SIZE 4
#define HB_MAX_PAYLOAD 255
#define HB_MAX_STUFFED_SIZE (HB_HEADER_SIZE + HB_MAX_PAYLOAD + 2)
#define HB_MAX_WIRE_SIZE (HB_MAX_STUFFED_SIZE + HB_TRAILER_SIZE + 1)
#define HB_DUPLICATE_WINDOW 16

/* common frames */
#define HB_IDENTIFY 0x01
#define HB_HELLO 0x02
#define HB_ACK 0x03
#define HB_START_STREAM 0x04
#define HB_STOP_STREAM 0x05
#define HB_HEARTBEAT 0x06

/* ACK status */
#define HB_ACK_OK 0
#define HB_ACK_OUT_OF_RANGE 1
#define HB_ACK_UNKNOWN_COMMAND 2
#define HB_ACK_BAD_PAYLOAD 3
#define HB_ACK_NOT_ENABLED 4
#define HB_ACK_WATCHDOG_TRIPPED 5

/* device kinds (HELLO) */
#define HB_KIND_FSRBAND 1
#define HB_KIND_SEMGLOVE 2
#define HB_KIND_EMG 3

/* FSR bands (device kind 1) */
#define HB_FSR_SAMPLES 0x20
#define HB_FSR_SET_EXCITATION 0x21

/* SEM Glove bridge (device kind 2) */
#define HB_GLOVE_STATE 0x40
#define HB_GLOVE_ENABLE 0x41
#define HB_GLOVE_DISABLE 0x42
#define HB_GLOVE_SET_ASSIST 0x43
#define HB_GLOVE_FLAG_ENABLED 0x01
#define HB_GLOVE_FLAG_WATCHDOG 0x02
#define HB_GLOVE_FLAG_SENSOR_FAULT 0x04

/* serial EMG bridge (device kind 3; message set of handctl/drivers/emg/codec.py, version 1) */
#define HB_EMG_SAMPLES 0x30
#define HB_EMG_CONFIGURE 0x31
#define HB_EMG_STATUS_CLIPPED 0x01
#define HB_EMG_STATUS_LEAD_OFF 0x02
#define HB_EMG_MESSAGE_SET_VERSION 1
#define HB_EMG_MIN_SAMPLE_PERIOD_US 250
#define HB_EMG_MAX_SAMPLE_PERIOD_US 1000
#define HB_EMG_MAX_SAMPLE_VALUES 122 /* (255 - 10) / 2 i16 values beside the 10-byte packet header */

/* the firmware's own version, reported in HELLO */
#define HB_FIRMWARE_MAJOR 2
#define HB_FIRMWARE_MINOR 0

#endif
