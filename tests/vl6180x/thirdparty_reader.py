"""An independent VL6180X reader, written for the tests in the style of Adafruit's
CircuitPython driver (adafruit_vl6180x): index write and data read as two separate
transactions with a STOP between, busy-polling, single shot. It deliberately shares no
code or tables with handctl.drivers: it exists to show that the register model follows
the datasheet, not handctl's driver.
"""

from __future__ import annotations


class TinyI2CDevice:
    """The two calls a CircuitPython I2CDevice offers, over a simulated bus."""

    def __init__(self, bus, address=0x29):
        self.bus = bus
        self.address = address

    def write(self, buf):
        self.bus.write(self.address, bytes(buf))

    def readinto(self, buf):
        data = self.bus.read(self.address, len(buf))
        buf[:] = data


class ThirdPartyVL6180X:
    """Single-shot ranging the way a hobbyist driver does it."""

    # ST's tuning values, transcribed again here on purpose (not imported).
    TUNING = [
        (0x0207, 0x01), (0x0208, 0x01), (0x0096, 0x00), (0x0097, 0xFD), (0x00E3, 0x00),
        (0x00E4, 0x04), (0x00E5, 0x02), (0x00E6, 0x01), (0x00E7, 0x03), (0x00F5, 0x02),
        (0x00D9, 0x05), (0x00DB, 0xCE), (0x00DC, 0x03), (0x00DD, 0xF8), (0x009F, 0x00),
        (0x00A3, 0x3C), (0x00B7, 0x00), (0x00BB, 0x3C), (0x00B2, 0x09), (0x00CA, 0x09),
        (0x0198, 0x01), (0x01B0, 0x17), (0x01AD, 0x00), (0x00FF, 0x05), (0x0100, 0x05),
        (0x0199, 0x05), (0x01A6, 0x1B), (0x01AC, 0x3E), (0x01A7, 0x1F), (0x0030, 0x00),
        # the "public" part
        (0x0011, 0x10), (0x010A, 0x30), (0x003F, 0x46), (0x0031, 0xFF), (0x0040, 0x63),
        (0x002E, 0x01), (0x001B, 0x09), (0x003E, 0x31), (0x0014, 0x24),
    ]

    def __init__(self, device, sleep):
        self.dev = device
        self.sleep = sleep  # lets simulated time pass while busy-waiting
        if self.read8(0x000) != 0xB4:
            raise RuntimeError("Could not find VL6180X, is it connected and powered?")
        for reg, val in self.TUNING:
            self.write8(reg, val)
        self.write8(0x016, 0x00)

    def write8(self, reg, val):
        self.dev.write(bytes([reg >> 8, reg & 0xFF, val]))

    def read8(self, reg):
        self.dev.write(bytes([reg >> 8, reg & 0xFF]))
        out = bytearray(1)
        self.dev.readinto(out)
        return out[0]

    @property
    def range(self):
        """mm, polled single shot (255 when the sensor reports an error)."""
        while not self.read8(0x04D) & 0x01:
            self.sleep(0.0005)
        self.write8(0x018, 0x01)
        while not self.read8(0x04F) & 0x04:
            self.sleep(0.0005)
        value = self.read8(0x062)
        self.write8(0x015, 0x07)
        return value

    @property
    def range_status(self):
        return self.read8(0x04D) >> 4

    def start_continuous(self, period_ms):
        self.write8(0x01B, period_ms // 10 - 1)
        self.write8(0x018, 0x03)

    def read_continuous(self):
        while not self.read8(0x04F) & 0x04:
            self.sleep(0.0005)
        value = self.read8(0x062)
        self.write8(0x015, 0x07)
        return value

    @property
    def continuous_mode_enabled(self):
        # as Adafruit's driver: SYSRANGE__START > 1, i.e. the mode bit (bit 1) set; bit 0
        # (start/stop) is auto-cleared, so it never reads 0x03
        return self.read8(0x018) > 1

    def read_lux(self, gain_code=0x06):
        """Single-shot ALS at 100 ms integration; lux (0.32 lux/count at gain 1.01)."""
        gains = {0x06: 1.01, 0x05: 1.28, 0x04: 1.72, 0x03: 2.60, 0x02: 5.21, 0x01: 10.32, 0x00: 20.0, 0x07: 40.0}
        self.write8(0x03F, 0x40 | gain_code)
        self.write8(0x040, 0x00)
        self.write8(0x041, 100)
        self.write8(0x038, 0x01)
        while (self.read8(0x04F) >> 3) & 0x07 != 4:
            self.sleep(0.001)
        self.dev.write(bytes([0x00, 0x50]))
        raw = bytearray(2)
        self.dev.readinto(raw)
        self.write8(0x015, 0x07)
        return ((raw[0] << 8) | raw[1]) * 0.32 * 100 / (gains[gain_code] * 100)
