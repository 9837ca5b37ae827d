"""Register-file model of the ST VL6180X time-of-flight ranging sensor.

It follows the datasheet (DocID026171) and application note AN4545, not handctl's
driver, so any VL6180X driver can run against it through
:class:`~handctl.sim.i2c.SimI2CBus`. What is modelled:

* the register file with its reset values (model id 0xB4, ``SYSTEM__FRESH_OUT_OF_RESET``
  = 1, default I2C address 0x29, max convergence 49 ms, averaging period 48...), 16-bit
  big-endian indices and auto-increment (the bus does the index, this class the bytes);
* GPIO0/CE: low = hardware standby (no acknowledge, registers lost); raising it boots the
  chip in ``boot_s`` and it comes back fresh out of reset at 0x29. While booting it either
  does not acknowledge, or (``boot_acks=True``) acknowledges but reads 0 everywhere, so
  ``SYSTEM__FRESH_OUT_OF_RESET`` only "starts reading 1 when the device is ready", as ST's
  API puts it (drivers should poll it rather than wait a fixed time);
* ``I2C_SLAVE__DEVICE_ADDRESS`` (0x212): the chip answers at the new address from the
  next transaction on;
* single-shot and continuous ranging (``SYSRANGE__START``; its start/stop bit 0 is
  auto-cleared in both modes, so the register reads back only the mode bit: 0x02 while
  ranging continuously, as the datasheet's register description says), the inter-measurement period
  ``(value + 1) x 10 ms``, measurement time = 3.2 ms pre-calibration + convergence (set
  by the return signal rate, capped at ``SYSRANGE__MAX_CONVERGENCE_TIME``) + readout
  averaging ``1.3 ms + 64.5 us x READOUT__AVERAGING_SAMPLE_PERIOD``: ~8-12 ms with a
  target, ~57 ms without;
* the range interrupt (``SYSTEM__INTERRUPT_CONFIG_GPIO`` modes 1-4 with the thresholds),
  ``RESULT__INTERRUPT_STATUS_GPIO``, ``SYSTEM__INTERRUPT_CLEAR``; a result is not latched
  into the result registers while the range interrupt is still pending;
* every ``RESULT__RANGE_STATUS`` error code: 1-5 by fault injection (:meth:`inject_fault`),
  6 early convergence, 7 max convergence (no target), 8 range ignore threshold, 11 SNR
  (ambient light), 12/13 raw underflow/overflow, 14/15 range underflow/overflow;
* the range scaler (``RANGE_SCALER`` 253/127/84 -> 1x/2x/3x), the part-to-part offset, the
  range history buffer and the GPIO1 interrupt output pin.

* single-shot ambient light (ALS) measurements: ``SYSALS__START`` = 0x01, integration
  ``SYSALS__INTEGRATION_PERIOD`` + 1 ms, ``RESULT__ALS_VAL`` counts for ``ambient_lux`` at
  the gain of ``SYSALS__ANALOGUE_GAIN`` (0.32 lux/count at gain 1 over 100 ms), the ALS
  interrupt bits 5:3 (mode 4, new sample) and their clear bit.

Not modelled: continuous or interleaved ALS, crosstalk, VHV temperature drift.

Timing is lazy: every access first brings the chip up to ``clock.now()``, completing the
measurements that ended in between in order, so it works on any :class:`Clock`. A
measurement sees the target as it is when its convergence window opens (after the 3.2 ms
pre-calibration), not when it was scheduled: in continuous mode the next start is known as
soon as one measurement ends, but the target it ranges is sampled only when that time comes.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from ...clock import Clock
from ...errors import ConfigError
from ..fakes.base import counter_rng
from .ranging import PRECAL_S, range_measurement

__all__ = ["SimVL6180X", "SimCEPin", "SimInterruptPin", "ST_PRIVATE_SETTINGS"]

# Register addresses used below (datasheet names).
MODEL_ID = 0x000
MODE_GPIO0, MODE_GPIO1, HISTORY_CTRL = 0x010, 0x011, 0x012
INTERRUPT_CONFIG, INTERRUPT_CLEAR, FRESH_OUT_OF_RESET = 0x014, 0x015, 0x016
SYSRANGE_START, THRESH_HIGH, THRESH_LOW, INTERMEASUREMENT = 0x018, 0x019, 0x01A, 0x01B
MAX_CONVERGENCE, EARLY_CONVERGENCE_ESTIMATE, PART_TO_PART_OFFSET = 0x01C, 0x022, 0x024
RANGE_IGNORE_THRESHOLD, MAX_AMBIENT_LEVEL_MULT, RANGE_CHECK_ENABLES = 0x026, 0x02C, 0x02D
RANGE_STATUS, INTERRUPT_STATUS, HISTORY_BUFFER, RANGE_VAL = 0x04D, 0x04F, 0x052, 0x062
RANGE_RAW, RETURN_RATE = 0x064, 0x066
RANGE_SCALER, AVERAGING_PERIOD, DEVICE_ADDRESS = 0x096, 0x10A, 0x212
ALS_START, ALS_GAIN, ALS_INTEGRATION, ALS_STATUS, ALS_VAL = 0x038, 0x03F, 0x040, 0x04E, 0x050
# SYSALS__ANALOGUE_GAIN bits 2:0 -> gain (datasheet table)
_ALS_GAINS = (20.0, 10.32, 5.21, 2.60, 1.72, 1.28, 1.01, 40.0)

_RESET_IMAGE: dict[int, int] = {
    MODEL_ID: 0xB4, 0x001: 0x01, 0x002: 0x03, 0x003: 0x01, 0x004: 0x02,
    MODE_GPIO0: 0x60, MODE_GPIO1: 0x20, FRESH_OUT_OF_RESET: 0x01,
    THRESH_HIGH: 0xFF, INTERMEASUREMENT: 0xFF, MAX_CONVERGENCE: 0x31, 0x021: 0x14,
    MAX_AMBIENT_LEVEL_MULT: 0xA0, RANGE_CHECK_ENABLES: 0x11,
    RANGE_STATUS: 0x01, ALS_STATUS: 0x01, ALS_GAIN: 0x06, RANGE_SCALER: 0x00, RANGE_SCALER + 1: 0xFD,
    AVERAGING_PERIOD: 0x30, DEVICE_ADDRESS: 0x29,
}
_READ_ONLY = frozenset([MODEL_ID, 0x001, 0x002, 0x003, 0x004, *range(RANGE_STATUS, 0x070)])

#: ST's recommended private settings (AN4545; ST API and Adafruit values); AN4545 rev 2
#: has 0x0E3=0x01, 0x0E4=0x03 instead, which the model also accepts.
ST_PRIVATE_SETTINGS: dict[int, int] = {
    0x207: 0x01, 0x208: 0x01, 0x096: 0x00, 0x097: 0xFD, 0x0E3: 0x00, 0x0E4: 0x04, 0x0E5: 0x02,
    0x0E6: 0x01, 0x0E7: 0x03, 0x0F5: 0x02, 0x0D9: 0x05, 0x0DB: 0xCE, 0x0DC: 0x03, 0x0DD: 0xF8,
    0x09F: 0x00, 0x0A3: 0x3C, 0x0B7: 0x00, 0x0BB: 0x3C, 0x0B2: 0x09, 0x0CA: 0x09, 0x198: 0x01,
    0x1B0: 0x17, 0x1AD: 0x00, 0x0FF: 0x05, 0x100: 0x05, 0x199: 0x05, 0x1A6: 0x1B, 0x1AC: 0x3E,
    0x1A7: 0x1F, 0x030: 0x00,
}
_ALTERNATIVES = {0x0E3: (0x00, 0x01), 0x0E4: (0x04, 0x03)}

SYSTEM_FAULTS = (1, 2, 3, 4, 5)


class SimVL6180X:
    """One VL6180X on a simulated bus (attach it with ``SimI2CBus.attach``).

    :param clock: time source (a :class:`~handctl.clock.SimClock` in tests).
    :param seed: seed of the ranging noise.
    :param distance_mm: true distance to the target, mm (``None``: nothing in the field).
    :param reflectance: target reflectance 0..1 (0.17 grey card, 0.88 white).
    :param ambient_mcps: ambient light seen by the ranging SPAD, Mcps (sunlight ~ 1).
    :param ambient_lux: illuminance the ALS measures, lux.
    :param noise_mm: standard deviation of the ranging noise, mm.
    :param bias_mm: the part's uncorrected ranging error (e.g. a cover glass), mm.
    :param nvm_offset: the factory ``PART_TO_PART_RANGE_OFFSET`` loaded at boot (signed).
    :param ce_high: initial level of GPIO0/CE (True: powered and booted at t = 0).
    :param boot_s: firmware boot time after CE rises, s.
    :param boot_acks: acknowledge (reading zeros, ignoring writes) while booting.
    :param target: optional ``t -> distance_mm or None``, overriding ``distance_mm``.
    """

    def __init__(self, clock: Clock, *, seed: int = 0, distance_mm: float | None = None, reflectance: float = 0.17,
                 ambient_mcps: float = 0.0, ambient_lux: float = 100.0, noise_mm: float = 1.0, bias_mm: float = 0.0, nvm_offset: int = 0,
                 ce_high: bool = True, boot_s: float = 1e-3, boot_acks: bool = False,
                 target: Callable[[float], float | None] | None = None) -> None:
        self.clock = clock
        self._key = (seed * 0x9E3779B97F4A7C15 + 0x6C8E9CF570932BD5) % 2**63
        self._distance_mm = distance_mm
        self.reflectance = reflectance
        self.ambient_mcps = ambient_mcps
        self.ambient_lux = ambient_lux
        self.noise_mm = noise_mm
        self.bias_mm = bias_mm
        self.nvm_offset = nvm_offset
        self.boot_s = boot_s
        self.boot_acks = boot_acks
        self.target = target
        self.fault: int | None = None
        self.measurements = 0  # completed measurements (counter of the noise stream)
        self.dropped = 0  # results not latched because the range interrupt was pending
        self._ce = bool(ce_high)
        self._powered = True
        self._booted_at = clock.now() if ce_high else math.inf
        self._reset_registers()

    # -- physical inputs ---------------------------------------------------------------
    @property
    def distance_mm(self) -> float | None:
        return self._distance_mm

    @distance_mm.setter
    def distance_mm(self, value: float | None) -> None:
        self._update()  # measurements started before the change saw the old target
        self._distance_mm = value

    def set_ce(self, high: bool) -> None:
        """Drive GPIO0/CE. Low: standby, registers lost. High: boot, fresh out of reset."""
        self._set_enable(bool(high), self._powered)

    def set_power(self, on: bool) -> None:
        """Connect or cut the supply (an unplugged sensor): off, it answers nothing
        whatever its CE pin does; back on (with CE high) it boots fresh out of reset."""
        self._set_enable(self._ce, bool(on))

    def _set_enable(self, ce: bool, powered: bool) -> None:
        self._update()
        was = self._ce and self._powered
        self._ce, self._powered = ce, powered
        now = ce and powered
        if now and not was:
            self._booted_at = self.clock.now() + self.boot_s
            self._reset_registers()
        elif was and not now:
            self._booted_at = math.inf
            self._reset_registers()

    @property
    def ce_high(self) -> bool:
        return self._ce

    @property
    def powered(self) -> bool:
        return self._powered

    def power_cycle(self) -> None:
        """Lose power and get it back (a brown-out): back at 0x29, fresh out of reset."""
        self.set_power(False)
        self.set_power(True)

    def inject_fault(self, code: int | None) -> None:
        """Make every following measurement fail with system error ``code`` (1..5:
        VCSEL continuity, VCSEL watchdog test, VCSEL watchdog, PLL1 lock, PLL2 lock), or
        clear the fault with ``None``."""
        if code is not None and code not in SYSTEM_FAULTS:
            raise ConfigError(f"system error codes are 1..5, got {code}")
        self._update()
        self.fault = code

    # -- the bus side ------------------------------------------------------------------
    def acks(self, address: int) -> bool:
        """Whether the chip acknowledges ``address`` now (powered, booted, its address)."""
        self._update()
        if not (self._ce and self._powered):
            return False
        if self.clock.now() < self._booted_at and not self.boot_acks:
            return False
        return address == (self._reg[DEVICE_ADDRESS] & 0x7F)

    def _booting(self) -> bool:
        return self.clock.now() < self._booted_at

    def read(self, register: int, n: int) -> bytes:
        self._update()
        if self._booting():
            return bytes(n)
        return bytes(self._reg[(register + i) & 0x3FF] if register + i < 0x400 else 0 for i in range(n))

    def write(self, register: int, data: bytes) -> None:
        self._update()
        if self._booting():
            return  # the firmware is not listening yet
        for i, value in enumerate(data):
            self._write_byte(register + i, value)

    @property
    def address(self) -> int:
        return self._reg[DEVICE_ADDRESS] & 0x7F

    @property
    def gpio1_high(self) -> bool:
        """Level of the GPIO1 pin (interrupt output when SYSTEM__MODE_GPIO1 selects it)."""
        self._update()
        mode = self._reg[MODE_GPIO1]
        if (mode >> 1) & 0x0F != 0x08:
            return False
        active = self._reg[INTERRUPT_STATUS] != 0
        return active if mode & 0x20 else not active

    def private_settings_mismatch(self) -> list[int]:
        """Addresses whose value differs from ST's recommended private settings."""
        bad = []
        for addr, value in ST_PRIVATE_SETTINGS.items():
            ok = _ALTERNATIVES.get(addr, (value,))
            if self._reg[addr] not in ok:
                bad.append(addr)
        return bad

    # -- internals -----------------------------------------------------------------------
    def _reset_registers(self) -> None:
        self._reg = bytearray(0x400)
        for addr, value in _RESET_IMAGE.items():
            self._reg[addr] = value
        self._reg[PART_TO_PART_OFFSET] = self.nvm_offset & 0xFF
        self._continuous = False
        self._measuring = False
        self._start_s = 0.0
        self._end_s = 0.0
        self._pending: tuple[int, int, int, int] | None = None
        self._sample_s = 0.0  # when the measurement under way samples the target
        self._mode_bit = 0
        self._als_end: float | None = None

    def _write_byte(self, addr: int, value: int) -> None:
        if addr >= 0x400 or addr in _READ_ONLY:
            return
        if addr == SYSRANGE_START:
            self._start_stop(value)
        elif addr == INTERRUPT_CLEAR:
            status = self._reg[INTERRUPT_STATUS]
            if value & 0x01:
                status &= ~0x07
            if value & 0x02:
                status &= ~0x38
            if value & 0x04:
                status &= ~0xC0
            self._reg[INTERRUPT_STATUS] = status & 0xFF
        elif addr == ALS_START:
            if value & 0x01 and self._als_end is None:
                period_ms = ((self._reg[ALS_INTEGRATION] << 8) | self._reg[ALS_INTEGRATION + 1]) + 1
                self._als_end = self.clock.now() + period_ms * 1e-3
                self._reg[ALS_STATUS] &= 0xFE
        elif addr == HISTORY_CTRL:
            if value & 0x04:  # clear bit: empties the buffer, does not stick
                for i in range(16):
                    self._reg[HISTORY_BUFFER + i] = 0
            self._reg[addr] = value & 0x03
        elif addr == FRESH_OUT_OF_RESET:
            self._reg[addr] = value & 0x01
        elif addr == DEVICE_ADDRESS:
            self._reg[addr] = value & 0x7F
        else:
            self._reg[addr] = value

    def _start_stop(self, value: int) -> None:
        now = self.clock.now()
        self._mode_bit = value & 0x02
        if value & 0x01:
            if self._continuous:
                # 0x01 while continuous stops it; the measurement under way is abandoned.
                self._continuous = False
                self._measuring = False
                self._reg[RANGE_STATUS] |= 0x01
            elif not self._measuring:
                self._continuous = bool(value & 0x02)
                self._begin(now)
            # a start while a single shot runs is ignored (device not ready)
        # bit 0 (startstop) is auto-cleared in both modes: only the mode bit reads back
        self._reg[SYSRANGE_START] = self._mode_bit

    def _period_s(self) -> float:
        return (self._reg[INTERMEASUREMENT] + 1) * 0.01

    def _scale(self) -> float:
        scaler = (self._reg[RANGE_SCALER] << 8) | self._reg[RANGE_SCALER + 1]
        return {253: 1.0, 127: 2.0, 84: 3.0}.get(scaler, 253.0 / max(scaler, 1))

    def _begin(self, t: float) -> None:
        """Start a measurement at ``t``; its result is fixed when its convergence window
        opens (:meth:`_resolve`)."""
        self._pending = None
        self._measuring = True
        self._start_s = t
        self._sample_s = t + PRECAL_S
        self._end_s = math.inf  # known once resolved
        self._reg[RANGE_STATUS] &= 0xFE  # not ready while ranging

    def _resolve(self) -> None:
        """Sample the target at the start of the convergence window; fix result and end."""
        t = self._sample_s
        d = self.target(t) if self.target is not None else self._distance_mm
        noise = 0.0
        if self.noise_mm > 0:
            noise = float(counter_rng(self._key, self.measurements).normal(0.0, self.noise_mm))
        reg = self._reg
        offset = reg[PART_TO_PART_OFFSET]
        code, value, raw_val, rate_reg, duration = range_measurement(
            d, self.reflectance, self.ambient_mcps, bias_mm=self.bias_mm + noise, fault=self.fault,
            scale=self._scale(), offset=offset - 256 if offset > 127 else offset,
            max_convergence_ms=reg[MAX_CONVERGENCE], averaging_period=reg[AVERAGING_PERIOD],
            checks=reg[RANGE_CHECK_ENABLES], early_threshold=(reg[EARLY_CONVERGENCE_ESTIMATE] << 8) | reg[EARLY_CONVERGENCE_ESTIMATE + 1],
            ignore_threshold=(reg[RANGE_IGNORE_THRESHOLD] << 8) | reg[RANGE_IGNORE_THRESHOLD + 1],
            ambient_mult=reg[MAX_AMBIENT_LEVEL_MULT])
        self._pending = (code, value, raw_val, rate_reg)
        self._end_s = self._start_s + duration

    def _complete(self) -> None:
        assert self._pending is not None
        code, value, raw_val, rate_reg = self._pending
        self.measurements += 1
        self._measuring = False
        # Ready again; the error code stays that of the latched result until a new one is
        # latched (it belongs with RESULT__RANGE_VAL, which a dropped sample leaves alone).
        self._reg[RANGE_STATUS] |= 0x01
        status = self._reg[INTERRUPT_STATUS]
        if status & 0x07:
            self.dropped += 1  # previous result not yet cleared: this one is not reported
        else:
            self._latch(code, value, raw_val, rate_reg)
        if code in SYSTEM_FAULTS:
            # bits 7:6: 1 laser safety (VCSEL errors), 2 PLL lock errors
            self._reg[INTERRUPT_STATUS] |= (1 if code <= 3 else 2) << 6

    def _latch(self, code: int, value: int, raw_val: int, rate_reg: int) -> None:
        self._reg[RANGE_STATUS] = (code << 4) | 0x01
        self._reg[RANGE_VAL] = value
        self._reg[RANGE_RAW] = raw_val
        self._reg[RETURN_RATE], self._reg[RETURN_RATE + 1] = rate_reg >> 8, rate_reg & 0xFF
        if self._reg[HISTORY_CTRL] & 0x01 and not self._reg[HISTORY_CTRL] & 0x02:
            buf = self._reg[HISTORY_BUFFER:HISTORY_BUFFER + 15]
            self._reg[HISTORY_BUFFER + 1:HISTORY_BUFFER + 16] = buf
            self._reg[HISTORY_BUFFER] = value
        mode = self._reg[INTERRUPT_CONFIG] & 0x07
        low, high = self._reg[THRESH_LOW], self._reg[THRESH_HIGH]
        fired = {1: value < low, 2: value > high, 3: value < low or value > high, 4: True}.get(mode, False)
        if fired:
            self._reg[INTERRUPT_STATUS] = (self._reg[INTERRUPT_STATUS] & ~0x07) | mode

    def _complete_als(self) -> None:
        self._als_end = None
        period_ms = ((self._reg[ALS_INTEGRATION] << 8) | self._reg[ALS_INTEGRATION + 1]) + 1
        gain = _ALS_GAINS[self._reg[ALS_GAIN] & 0x07]
        count = min(int(self.ambient_lux * gain * period_ms / (0.32 * 100.0)), 0xFFFF)
        self._reg[ALS_STATUS] = 0x01
        if not self._reg[INTERRUPT_STATUS] & 0x38:
            self._reg[ALS_VAL], self._reg[ALS_VAL + 1] = count >> 8, count & 0xFF
        if (self._reg[INTERRUPT_CONFIG] >> 3) & 0x07 == 4:
            self._reg[INTERRUPT_STATUS] = (self._reg[INTERRUPT_STATUS] & ~0x38) | (4 << 3)

    def _update(self) -> None:
        now = self.clock.now()
        if self._als_end is not None and self._als_end <= now:
            self._complete_als()
        while self._measuring:
            if self._pending is None:
                if self._sample_s > now:
                    break
                self._resolve()
            if self._end_s > now:
                break
            end, start = self._end_s, self._start_s
            self._complete()
            if self._continuous:
                # The next measurement starts on the next period boundary after this one ended.
                period = self._period_s()
                nxt = start + period * max(1, math.ceil((end - start) / period - 1e-12))
                self._begin(nxt)
        self._reg[SYSRANGE_START] = self._mode_bit


class SimCEPin:
    """A GPIO output wired to a :class:`SimVL6180X`'s GPIO0/CE (implements the driver's
    ``OutputPin`` protocol)."""

    def __init__(self, sensor: SimVL6180X) -> None:
        self.sensor = sensor

    def set(self, high: bool) -> None:
        self.sensor.set_ce(bool(high))

    def __repr__(self) -> str:
        return f"SimCEPin(ce={'high' if self.sensor.ce_high else 'low'})"


class SimInterruptPin:
    """A GPIO input wired to a :class:`SimVL6180X`'s GPIO1 (implements the driver's
    ``InputPin`` protocol)."""

    def __init__(self, sensor: SimVL6180X) -> None:
        self.sensor = sensor

    def is_high(self) -> bool:
        return self.sensor.gpio1_high
