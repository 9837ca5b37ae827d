# handctl reference bridge firmware.
#   make host     the core + a simulated board on a pty (build/handctl-bridge)
#   make test     the C unit tests of the core
#   make avr      ATmega2560 images (build/avr/{fsrband,semglove,emg}.{elf,hex}), needs gcc-avr avr-libc
#   make simavr   the simavr harness (build/avr-harness), needs libsimavr-dev libelf-dev
#   make flash-fsrband PORT=/dev/ttyACM0   avrdude onto an Arduino Mega 2560
CC ?= gcc
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Werror -pedantic
BUILD ?= build
CORE := core/frame.c core/bridge.c core/fsrband.c core/semglove.c core/emg.c
CORE_H := $(wildcard core/*.h)

AVR_CC ?= avr-gcc
AVR_OBJCOPY ?= avr-objcopy
AVR_MCU ?= atmega2560
AVR_F_CPU ?= 16000000UL
AVR_BAUD ?= 1000000
AVR_CFLAGS := -std=c99 -Os -Wall -Wextra -Werror -mmcu=$(AVR_MCU) -DF_CPU=$(AVR_F_CPU) -DHB_BAUD=$(AVR_BAUD) \
  -ffunction-sections -fdata-sections -Wl,--gc-sections
PORT ?= /dev/ttyACM0

.PHONY: all host test avr simavr clean flash-fsrband flash-semglove
all: host test

host: $(BUILD)/handctl-bridge $(BUILD)/decode_stdin
test: $(BUILD)/test_core
	$(BUILD)/test_core

$(BUILD)/handctl-bridge: host/main.c $(CORE) $(CORE_H)
	@mkdir -p $(BUILD)
	$(CC) $(CFLAGS) -o $@ host/main.c $(CORE) -lm

$(BUILD)/decode_stdin: tests/decode_stdin.c core/frame.c $(CORE_H)
	@mkdir -p $(BUILD)
	$(CC) $(CFLAGS) -o $@ tests/decode_stdin.c core/frame.c

$(BUILD)/test_core: tests/test_core.c $(CORE) $(CORE_H)
	@mkdir -p $(BUILD)
	$(CC) $(CFLAGS) -o $@ tests/test_core.c $(CORE)

avr: $(BUILD)/avr/fsrband.hex $(BUILD)/avr/semglove.hex $(BUILD)/avr/emg.hex
.SECONDARY: $(BUILD)/avr/fsrband.elf $(BUILD)/avr/semglove.elf $(BUILD)/avr/emg.elf
$(BUILD)/avr/%.elf: avr/main.c avr/hal_avr.c avr/hal_avr.h $(CORE) $(CORE_H)
	@mkdir -p $(BUILD)/avr
	$(AVR_CC) $(AVR_CFLAGS) -DHB_DEVICE_$(shell echo $* | tr a-z A-Z) -o $@ avr/main.c avr/hal_avr.c $(CORE)
$(BUILD)/avr/%.hex: $(BUILD)/avr/%.elf
	$(AVR_OBJCOPY) -O ihex -R .eeprom $< $@

simavr: $(BUILD)/avr-harness
$(BUILD)/avr-harness: simavr/harness.c
	@mkdir -p $(BUILD)
	$(CC) -std=gnu99 -O2 -Wall -Wextra -I/usr/include/simavr -o $@ simavr/harness.c -lsimavr -lelf -lpthread -lutil

flash-%: $(BUILD)/avr/%.hex
	avrdude -p m2560 -c wiring -P $(PORT) -b 115200 -D -U flash:w:$<:i

clean:
	rm -rf $(BUILD)
