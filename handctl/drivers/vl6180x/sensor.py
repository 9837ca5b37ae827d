"""One VL6180X: identification, ST initialisation, ranging, calibration, addressing.

The driver keeps track of whether it set the sensor ranging continuously
(:attr:`VL6180X.continuous`): ``SYSRANGE__START`` cannot say. Its bit 0
(``sysrange__startstop``) is "auto-cleared in both modes of operation" (datasheet
DocID026171 section 6.2.9 [SYSRANGE__START]), so a continuously ranging sensor reads 0x02
and a stopped one 0x00 or 0x02 alike.

All register traffic goes through an :class:`~handctl.drivers.i2c.I2CBus`; reads are one
combined write-then-read transaction (repeated START). When the sensor sits behind a
TCA9548A, the caller selects its channel (see :class:`VL6180X.select`) once per group of
accesses; the driver never wraps each register access in a select/deselect pair.
"""

from __future__ import annotations

from ...clock import Clock
from ...errors import ConfigError, DeviceNotFoundError, DeviceTimeoutError, ProtocolError
from ..i2c.bus import I2CBus, check_address
from ..i2c.tca9548a import ChannelSelector
from .codec import (
    DEFAULT_ADDRESS,
    ENABLE_EARLY_CONVERGENCE,
    FRESH_OUT_OF_RESET,
    INT_CLEAR_ALL,
    INT_ERROR,
    INT_RANGE,
    MODEL_ID_VALUE,
    PRIVATE_SETTINGS,
    PUBLIC_SETTINGS,
    RANGE_DEVICE_READY,
    RANGE_ERROR_CODE,
    SCALER_VALUES,
    SYSRANGE_MODE_SELECT,
    SYSRANGE_STARTSTOP,
    RangeReading,
    RangeStatus,
    Reg,
    StatusBlock,
    decode_reading,
    decode_status_block,
    encode_write,
    group_settings,
    index_bytes,
    offset_register,
    period_register,
)

__all__ = ["VL6180X"]

# SYSRANGE__START commands: start/stop with single-shot or continuous mode selected.
_START_SINGLE = SYSRANGE_STARTSTOP.put(1, SYSRANGE_MODE_SELECT.put(0))  # 0x01
_START_CONTINUOUS = SYSRANGE_STARTSTOP.put(1, SYSRANGE_MODE_SELECT.put(1))  # 0x03
# A stop may have started a single shot (on a stopped sensor) or let the measurement under
# way finish: at most pre-calibration + the longest convergence (63 ms) + averaging.
_STOP_TIMEOUT_S = 0.1
_POLL_S = 1e-3
_BOOT_POLL_S = 2.5e-4
# A measurement never takes less than pre-calibration + readout averaging (~7.6 ms at the
# recommended averaging period), so a single shot sleeps that long before polling.
_MIN_MEASUREMENT_S = 3.2e-3 + 1.3e-3 + 64.5e-6 * 48
# The bytes of the polling transactions, made once (a poll runs for every sensor every frame).
_IDX_INT_STATUS = index_bytes(Reg.RESULT__INTERRUPT_STATUS_GPIO)
_IDX_RANGE_VAL = index_bytes(Reg.RESULT__RANGE_VAL)
_WRITE_CLEAR_ALL = encode_write(Reg.SYSTEM__INTERRUPT_CLEAR, [INT_CLEAR_ALL])
_RANGE_SHIFT, _RANGE_MAX = INT_RANGE.lowest_bit, INT_RANGE.max
_ERROR_SHIFT, _ERROR_MAX = INT_ERROR.lowest_bit, INT_ERROR.max


class VL6180X:
    """Driver for one sensor. Constructing does no I/O.

    :param bus: the I2C bus.
    :param address: 7-bit address the sensor answers at now (0x29 out of reset).
    :param clock: time source for polling and timeouts.
    :param selector: multiplexer selector when the sensor is behind a TCA9548A.
    :param mux: ``(mux address, channel)`` of the sensor, with ``selector``.
    """

    def __init__(self, bus: I2CBus, address: int = DEFAULT_ADDRESS, *, clock: Clock,
                 selector: ChannelSelector | None = None, mux: tuple[int, int] | None = None) -> None:
        self.bus = bus
        self.address = check_address(address)
        self.clock = clock
        self.selector = selector
        self.mux = mux
        if (mux is None) != (selector is None):
            raise ConfigError("pass both selector= and mux=(address, channel) for a sensor behind a multiplexer")
        self.scale = 1
        self.offset_mm = 0.0
        #: True from :meth:`start_continuous` until :meth:`stop_continuous` (or a fresh
        #: initialisation): what the driver set the chip doing, which no register shows.
        self.continuous = False

    # -- register access ---------------------------------------------------------------
    def select(self) -> None:
        """Connect this sensor's multiplexer channel (no transaction when already connected)."""
        if self.selector is not None and self.mux is not None:
            self.selector.select(*self.mux)

    def read(self, register: int, n: int = 1) -> bytes:
        """Read ``n`` bytes from ``register`` (one repeated-START transaction)."""
        data = self.bus.write_read(self.address, index_bytes(register), n)
        if len(data) != n:
            raise ProtocolError(f"asked {n} bytes from {register:#05x}, got {len(data)}")
        return data

    def write(self, register: int, data: bytes | list[int]) -> None:
        """Write bytes from ``register`` on (auto-increment)."""
        self.bus.write(self.address, encode_write(register, data))

    # -- bring-up ----------------------------------------------------------------------
    def identify(self) -> None:
        """Check the model id.

        :raises DeviceNotFoundError: when another chip answers.
        :raises OSError: when nothing answers (``EREMOTEIO``).
        """
        self.select()
        model = self.read(Reg.IDENTIFICATION__MODEL_ID)[0]
        if model != MODEL_ID_VALUE:
            raise DeviceNotFoundError(
                f"device at {self.address:#04x} has model id {model:#04x}, not a VL6180X ({MODEL_ID_VALUE:#04x})")

    def wait_booted(self, timeout: float = 0.005) -> None:
        """After raising CE: poll ``SYSTEM__FRESH_OUT_OF_RESET`` until it reads 1 (a booting
        chip may not acknowledge yet, or acknowledge and read 0), as ST's API does.

        :raises DeviceTimeoutError: when it does not read 1 within ``timeout`` s.
        """
        deadline = self.clock.now() + timeout
        while True:
            try:
                if self.fresh_out_of_reset():
                    return
            except OSError:
                pass
            if self.clock.now() >= deadline:
                raise DeviceTimeoutError(f"VL6180X at {self.address:#04x} did not boot within {timeout} s of CE high")
            self.clock.sleep(_BOOT_POLL_S)

    def fresh_out_of_reset(self) -> bool:
        self.select()
        return bool(FRESH_OUT_OF_RESET.get(self.read(Reg.SYSTEM__FRESH_OUT_OF_RESET)[0]))

    def initialize(self, settings: str = "st-api", *, force: bool = False) -> bool:
        """Identify, then load ST's private and public settings if the chip is fresh out
        of reset (or ``force``), and mark it initialised. Returns True when it loaded them.

        :param settings: ``"st-api"`` (ST's API / Adafruit values) or ``"an4545-rev2"`` (Pololu).
        """
        if settings not in PRIVATE_SETTINGS:
            raise ConfigError(f"settings must be one of {sorted(PRIVATE_SETTINGS)}, got {settings!r}")
        self.identify()
        if not (force or self.fresh_out_of_reset()):
            # Configured earlier, by us or by another program: it may be ranging, and no
            # register says so, hence the unconditional stop.
            self.stop_continuous()
            return False
        for addr, data in group_settings(PRIVATE_SETTINGS[settings]) + group_settings(PUBLIC_SETTINGS):
            self.write(addr, data)
        self.write(Reg.SYSTEM__FRESH_OUT_OF_RESET, [FRESH_OUT_OF_RESET.put(0)])
        self.scale = 1
        self.continuous = False
        return True

    def set_address(self, new_address: int) -> None:
        """Move the sensor to ``new_address`` (kept until CE goes low or power is lost).

        :raises DeviceError: when the sensor does not answer at the new address.
        """
        check_address(new_address)
        self.select()
        self.write(Reg.I2C_SLAVE__DEVICE_ADDRESS, [new_address])
        self.address = new_address
        got = self.read(Reg.I2C_SLAVE__DEVICE_ADDRESS)[0]
        if got != new_address:
            raise ProtocolError(f"sensor reports address {got:#04x} after being set to {new_address:#04x}")

    def set_offset(self, offset_mm: float) -> None:
        """Write the part-to-part offset (mm, at 1x) for the current scaling."""
        self.select()
        self.write(Reg.SYSRANGE__PART_TO_PART_RANGE_OFFSET, [offset_register(offset_mm, self.scale)])
        self.offset_mm = float(offset_mm)

    def set_scaling(self, scale: int) -> None:
        """Range scaling 1x (0..255 mm), 2x (to ~510 mm), 3x (to ~765 mm), with 1/scale
        resolution. Rewrites the offset and crosstalk height in scaled units and enables
        the early-convergence check only at 1x (as ST's API does)."""
        if scale not in SCALER_VALUES:
            raise ConfigError(f"range scaling is 1, 2 or 3, got {scale!r}")
        self.select()
        value = SCALER_VALUES[scale]
        self.write(Reg.RANGE_SCALER, [value >> 8, value & 0xFF])
        self.scale = scale
        self.write(Reg.SYSRANGE__PART_TO_PART_RANGE_OFFSET, [offset_register(self.offset_mm, scale)])
        self.write(Reg.SYSRANGE__CROSSTALK_VALID_HEIGHT, [20 // scale])
        checks = self.read(Reg.SYSRANGE__RANGE_CHECK_ENABLES)[0]
        self.write(Reg.SYSRANGE__RANGE_CHECK_ENABLES, [ENABLE_EARLY_CONVERGENCE.put(int(scale == 1), checks)])

    # -- ranging -----------------------------------------------------------------------
    def start_continuous(self, period_ms: int = 20) -> None:
        """Range every ``period_ms`` (10..2560, steps of 10; must exceed the measurement
        time, ~8-12 ms with a target, ~57 ms without, or samples come a period later).

        :raises OSError: on a bus error (the sensor is then in an unknown state).
        """
        reg = period_register(period_ms)
        self.select()
        if self.continuous:
            self.stop_continuous()
        self.write(Reg.SYSRANGE__INTERMEASUREMENT_PERIOD, [reg])
        self.write(Reg.SYSTEM__INTERRUPT_CLEAR, [INT_CLEAR_ALL])
        self.write(Reg.SYSRANGE__START, [_START_CONTINUOUS])
        self.continuous = True

    def stop_continuous(self, timeout: float = _STOP_TIMEOUT_S) -> None:
        """Stop ranging, whatever the sensor was doing, and leave it ready and cleared.

        The sequence: write 0x01 to ``SYSRANGE__START`` (start/stop with single-shot mode
        selected: it halts continuous operation, datasheet section 6.2.9), wait until
        ``RESULT__RANGE_STATUS`` says the device is ready (bit 0, as ST's API
        ``VL6180x_RangeWaitDeviceReady`` does), then clear every interrupt (a left-over
        interrupt would block the next poll, ST API ``VL6180X_SAFE_POLLING_ENTER``). It is
        unconditional because the register cannot tell whether the sensor is ranging; on a
        sensor that was not, the write starts a single shot, which the wait lets finish
        (as Pololu's ``stopContinuous()`` notes).

        :raises DeviceTimeoutError: when the sensor is not ready within ``timeout`` s.
        :raises OSError: on a bus error.
        """
        self.select()
        self.write(Reg.SYSRANGE__START, [_START_SINGLE])
        self.continuous = False
        deadline = self.clock.now() + timeout
        while not RANGE_DEVICE_READY.get(self.read(Reg.RESULT__RANGE_STATUS)[0]):
            now = self.clock.now()
            if now >= deadline:
                raise DeviceTimeoutError(f"VL6180X at {self.address:#04x} not ready {timeout} s after the stop command")
            self.clock.sleep(min(_POLL_S, deadline - now))
        self.write(Reg.SYSTEM__INTERRUPT_CLEAR, [INT_CLEAR_ALL])

    def status(self) -> StatusBlock:
        """0x04D..0x04F in one transaction."""
        return decode_status_block(self.read(Reg.RESULT__RANGE_STATUS, 3))

    def poll(self, ready: bool | None = None) -> RangeReading | None:
        """The new sample if one is ready (then cleared), else ``None``.

        Reads the one-byte ``RESULT__INTERRUPT_STATUS_GPIO`` (or nothing when ``ready``
        comes from the GPIO1 interrupt line), then ``RESULT__RANGE_VAL``, then clears the
        interrupt: one transaction when nothing is ready, three when a sample is (two with
        ``ready``). The error code (``RESULT__RANGE_STATUS``) is read only when the range is
        0 or 255 or an error interrupt is raised: a failed measurement reads 255, or 0 for
        the underflows 12 and 14 (AN4545 Table 1), so any other value is a valid range.
        """
        self.select()
        bus, address = self.bus, self.address
        errors = 0
        if ready is None:
            data = bus.write_read(address, _IDX_INT_STATUS, 1)
            if len(data) != 1:
                raise ProtocolError(f"asked 1 byte from {Reg.RESULT__INTERRUPT_STATUS_GPIO:#05x}, got {len(data)}")
            status = data[0]
            errors = (status >> _ERROR_SHIFT) & _ERROR_MAX  # INT_ERROR.get(status)
            ready = bool((status >> _RANGE_SHIFT) & _RANGE_MAX or errors)  # INT_RANGE.get(status)
        if not ready:
            return None
        data = bus.write_read(address, _IDX_RANGE_VAL, 1)
        if len(data) != 1:
            raise ProtocolError(f"asked 1 byte from {Reg.RESULT__RANGE_VAL:#05x}, got {len(data)}")
        value = data[0]
        if value in (0, 255) or errors:
            code = RangeStatus(RANGE_ERROR_CODE.get(self.read(Reg.RESULT__RANGE_STATUS)[0]))
            bus.write(address, _WRITE_CLEAR_ALL)
            return decode_reading(code, value, self.scale, self.clock.now())
        bus.write(address, _WRITE_CLEAR_ALL)
        scale = self.scale
        if scale not in SCALER_VALUES:  # what decode_reading checks (the value is a byte)
            return decode_reading(RangeStatus.VALID, value, scale, self.clock.now())
        return RangeReading(float(value * scale), value, RangeStatus.VALID, self.clock.now())

    def poll_status_block(self) -> RangeReading | None:
        """Like :meth:`poll` but reading the three status bytes 0x04D..0x04F every time
        (error code, device ready, interrupt status): the readout before the lean one,
        kept as ``readout="split"``."""
        self.select()
        block = self.status()
        if not (block.sample_ready or block.error_interrupt):
            return None
        value = self.read(Reg.RESULT__RANGE_VAL)[0]
        self.write(Reg.SYSTEM__INTERRUPT_CLEAR, [INT_CLEAR_ALL])
        return decode_reading(block.status, value, self.scale, self.clock.now())

    def poll_lean(self, ready: bool | None = None) -> RangeReading | None:
        """Alias of :meth:`poll` (the lean readout is the default now)."""
        return self.poll(ready)

    def range_single(self, timeout: float = 0.1) -> RangeReading:
        """One single-shot measurement: wait ready, start, wait, poll, read, clear.

        :raises DeviceTimeoutError: when no result arrives within ``timeout`` s.
        """
        if self.continuous:
            raise ConfigError("the sensor is in continuous mode: use poll(), or stop_continuous() first")
        self.select()
        deadline = self.clock.now() + timeout
        while not RANGE_DEVICE_READY.get(self.read(Reg.RESULT__RANGE_STATUS)[0]):
            self._wait(deadline)
        self.write(Reg.SYSRANGE__START, [_START_SINGLE])
        self.clock.sleep(_MIN_MEASUREMENT_S)
        while True:
            reading = self.poll()
            if reading is not None:
                return reading
            self._wait(deadline)

    def calibrate_offset(self, target_mm: float = 50.0, samples: int = 10, timeout: float = 0.2) -> float:
        """ST's offset calibration: with a white target at ``target_mm`` (50 mm in AN4545),
        zero the offset, average ``samples`` single shots at 1x and store
        ``target - mean``. Returns the offset in mm.

        :raises DeviceError: when a calibration measurement is not valid.
        """
        scale = self.scale
        if scale != 1:
            self.set_scaling(1)
        self.offset_mm = 0.0
        self.set_offset(0.0)
        values = []
        for _ in range(samples):
            r = self.range_single(timeout)
            if not r.valid:
                from ...errors import DeviceError

                raise DeviceError(f"offset calibration measurement failed: {r.status.name}; is the target at {target_mm} mm?")
            values.append(r.distance_mm)
        offset = target_mm - sum(values) / len(values)
        self.set_offset(offset)
        if scale != 1:
            self.set_scaling(scale)
        return offset

    def _wait(self, deadline: float) -> None:
        now = self.clock.now()
        if now >= deadline:
            raise DeviceTimeoutError(f"VL6180X at {self.address:#04x}: no result before the timeout")
        self.clock.sleep(min(_POLL_S, max(deadline - now, 0.0)) or _POLL_S)

    def __repr__(self) -> str:
        where = f" on mux {self.mux[0]:#04x} ch {self.mux[1]}" if self.mux else ""
        return f"VL6180X({self.address:#04x}{where})"

