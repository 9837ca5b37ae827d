"""``vl6180x+i2c``: N VL6180X sensors read together as a :class:`ProximityArray`.

Every sensor ranges on its own in continuous mode; a frame (one per ``period_ms``) visits
each one once: the one-byte interrupt status (0x04F) when it has nothing new, status +
range + clear when it has. With GPIO1 interrupt lines (``irq_pins``) a sensor whose line is
idle costs nothing and a ready one costs the range read and the clear. Sensors behind
multiplexers are visited channel by channel, one select per channel. A sample that
completes just after its sensor's turn is read in the next frame (it stays latched until
cleared), so a frame holds each sensor's newest sample at most one period old.

Fault handling, per sensor, never stopping the others: a sensor that NACKs or errors is
reported invalid (status 255) in that frame and retried with exponential back-off; on a
retry it is re-initialised when it came back fresh out of reset, and re-addressed over
its CE pin when it fell back to 0x29. A sensor with no new sample for ``stale_s`` is
reported invalid too and checked for a silent reset.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field

from ...clock import Clock, WallClock
from ...config import BackendConfig
from ...errors import ConfigError, DeviceError, DeviceNotFoundError, DeviceTimeoutError, ProtocolError
from ...lifecycle import SensorBase
from ...registry import BackendURL, config_from_url, url_form_of
from ...types import DeviceInfo, ProximityFrame
from ..i2c.bus import I2CBus, SMBus2Bus, is_nack
from ..i2c.gpio import InputPin, OutputPin
from ..i2c.tca9548a import ChannelSelector
from .codec import (
    DEFAULT_ADDRESS,
    INT_CLEAR_ALL,
    RANGE_LIMIT_MM,
    RangeReading,
    RangeStatus,
    Reg,
    decode_reading,
    decode_status_block,
)
from .layout import Address, SensorSlot, VL6180XLayout, parse_int
from .sensor import VL6180X

__all__ = ["VL6180XArray", "VL6180XArrayConfig"]


def _describe(exc: BaseException) -> str:
    """One line for a bus error: the kernel's words once, the errno once, what it means."""
    if isinstance(exc, OSError) and exc.errno is not None and not isinstance(exc, DeviceError):
        nack = " (no acknowledge)" if is_nack(exc) else ""
        return f"{exc.strerror or 'I/O error'}, errno {exc.errno}{nack}"
    return str(exc)

log = logging.getLogger(__name__)
NO_ANSWER = int(RangeStatus.NO_ANSWER)
_CE_LOW_S = 1e-3  # CE held low this long puts every sensor in standby


class VL6180XArrayConfig(BackendConfig):
    """Options of ``vl6180x+i2c:///dev/i2c-1?...``.

    The layout comes from ``layout`` (a JSON file), or is generated: ``sensors=N`` with
    ``mux=0x70[,0x71...]`` puts sensor i at 0x29 on channel i % 8 of mux i // 8; without
    ``mux``, sensor i is on CE pin i (``pins=`` argument) and moved to ``first_address + i``.
    """

    bus: str = "/dev/i2c-1"
    layout: str | None = None
    sensors: int | None = Field(default=None, ge=1, le=64)
    first_address: Address = 0x30
    mux: str | None = None
    period_ms: int = Field(20, ge=10, le=2560, multiple_of=10, description="inter-measurement period, ms")
    scaling: Literal[1, 2, 3] = 1
    settings: Literal["st-api", "an4545-rev2"] = "st-api"
    readout: Literal["lean", "split", "block"] = Field(
        "lean", description="lean: 0x04F, range, clear (the default); split: 0x04D..0x04F, range, clear; "
                            "block: 0x04D..0x062 in one read, clear")
    backoff_s: float = Field(0.02, gt=0, description="first retry delay after a failure, s (doubles)")
    max_backoff_s: float = Field(1.0, gt=0)
    stale_s: float = Field(0.25, gt=0, description="no new sample for this long (at least 3 periods) -> invalid + reset check")

    def build_layout(self) -> VL6180XLayout:
        if self.layout is not None:
            if self.sensors is not None or self.mux is not None:
                raise ConfigError("give layout= or sensors=/mux=, not both")
            return VL6180XLayout.load(self.layout)
        n = self.sensors if self.sensors is not None else 1
        if self.mux is not None:
            try:
                muxes = tuple(int(parse_int(m)) for m in self.mux.split(","))
                return VL6180XLayout.behind_muxes(n, muxes)
            except (TypeError, ValueError) as exc:
                raise ConfigError(f"mux={self.mux!r}: {exc}") from exc
        if n == 1:
            return VL6180XLayout(sensors=[SensorSlot(name="p0")])
        return VL6180XLayout.addressed(n, self.first_address)


@dataclass
class _Slot:
    name: str
    driver: VL6180X
    target_address: int
    ce_pin: OutputPin | None
    offset_mm: float | None
    irq: InputPin | None = None
    up: bool = False
    failures: int = 0
    retry_at: float = -math.inf
    last: RangeReading | None = None
    last_new_s: float = 0.0
    recoveries: int = 0


class VL6180XArray(SensorBase[ProximityFrame]):
    """A :class:`~handctl.interfaces.ProximityArray` of VL6180X sensors.

    :param config: options (or give them as keywords).
    :param bus: an :class:`~handctl.drivers.i2c.I2CBus` to use instead of opening
        ``config.bus`` (e.g. a :class:`~handctl.sim.i2c.SimI2CBus` in tests).
    :param pins: CE pins (``set(high)``), indexed by each slot's ``ce_pin``.
    :param irq_pins: GPIO1 interrupt inputs (``is_high()``), indexed by each slot's
        ``irq_pin``, or one per sensor in order; a sensor whose line is high (idle, the
        line is active low) costs no transaction in a frame.
    :param layout: a layout object instead of ``config.layout`` / generated ones.
    :param clock: time source (``WallClock`` by default).
    :param backend: the name reported in ``info.backend`` (default ``vl6180x+i2c://<bus>``;
        ``sim://vl6180x`` for the simulated bus).
    """

    interface: ClassVar[str] = "ProximityArray"
    url_form: ClassVar[str] = url_form_of("vl6180x+i2c")
    description: ClassVar[str] = "VL6180X time-of-flight sensors over Linux i2c-dev (CE addressing or TCA9548A)"

    def __init__(self, config: VL6180XArrayConfig | None = None, *, bus: I2CBus | None = None,
                 pins: Sequence[OutputPin] | None = None, irq_pins: Sequence[InputPin] | None = None,
                 layout: VL6180XLayout | None = None,
                 clock: Clock | None = None, backend: str | None = None, **options: Any) -> None:
        super().__init__(clock=clock if clock is not None else WallClock())
        self.config = config if config is not None else VL6180XArrayConfig(**options)
        self.layout = layout if layout is not None else self.config.build_layout()
        self.pins = tuple(pins or ())
        for s in self.layout.sensors:
            if s.ce_pin is not None and s.ce_pin >= len(self.pins):
                raise ConfigError(f"sensor {s.name} uses CE pin {s.ce_pin} but only {len(self.pins)} pins= were given")
        self.irq_pins = tuple(irq_pins or ())
        positional = len(self.irq_pins) == len(self.layout.sensors)
        if self.irq_pins and not positional and any(s.irq_pin is None for s in self.layout.sensors):
            raise ConfigError(f"give one irq_pins= entry per sensor ({len(self.layout.sensors)}) or an irq_pin index in the layout")
        for s in self.layout.sensors:
            if s.irq_pin is not None and s.irq_pin >= len(self.irq_pins):
                raise ConfigError(f"sensor {s.name} uses interrupt pin {s.irq_pin} but only {len(self.irq_pins)} irq_pins= were given")
        self._irq_for = [self.irq_pins[s.irq_pin] if s.irq_pin is not None else (self.irq_pins[i] if positional else None)
                         for i, s in enumerate(self.layout.sensors)]
        self._given_bus = bus
        self.bus: I2CBus | None = bus
        self.period_s = self.config.period_ms / 1000.0
        # Without a target a sample takes ~57 ms, so "stale" must allow a few of those.
        self._stale_s = max(self.config.stale_s, 3 * max(self.period_s, 0.06))
        c = self.config
        self._info = DeviceInfo(
            interface="ProximityArray", backend=backend or f"vl6180x+i2c://{c.bus}", model="ST VL6180X",
            channels=tuple(s.name for s in self.layout.sensors), units="mm", sample_rate_hz=1.0 / self.period_s,
            limits={"distance_mm": (0.0, float(RANGE_LIMIT_MM[c.scaling]))},
            extra={"mounts": [{"name": s.name, "link": s.link, "position_mm": list(s.position_mm),
                               "orientation_xyzw": list(s.orientation_xyzw)} for s in self.layout.sensors],
                   "muxes": [hex(m) for m in self.layout.muxes], "settings": c.settings, "readout": c.readout},
        )
        self._slots: list[_Slot] = []
        self._lean = c.readout == "lean"
        self.sim_bus: Any = None  # set by sim://vl6180x: the simulated bus and chips
        self.sim_chips: list[Any] = []

    @classmethod
    def from_url(cls, url: BackendURL, **kwargs: Any) -> VL6180XArray:
        if not url.path or url.path == "/":
            raise ConfigError(f"{url.raw!r}: give the i2c-dev path; expected {cls.url_form}")
        config = config_from_url(VL6180XArrayConfig, url, cls.url_form, bus=url.path)
        return cls(config, **kwargs)

    # -- lifecycle -----------------------------------------------------------------------
    def _open(self) -> None:
        try:
            self._open_sensors()
        except BaseException:
            self._release()  # a failed open() leaves no bus device or channel behind
            raise

    def _open_sensors(self) -> None:
        if self.bus is None:
            own = SMBus2Bus(self.config.bus)
            self.bus = own
            own.open()  # a missing or forbidden /dev/i2c-N is that error, not "no sensor"
        bus = self.bus
        self.selector = ChannelSelector(bus, self.layout.muxes)
        # Visit sensors channel by channel so a frame switches each multiplexer once.
        order = sorted(range(len(self.layout.sensors)),
                       key=lambda i: (self.layout.sensors[i].mux or 0, self.layout.sensors[i].channel or 0))
        self._order = order
        self._slots = []
        for k, s in enumerate(self.layout.sensors):
            mux = (s.mux, s.channel) if s.mux is not None and s.channel is not None else None
            start_addr = DEFAULT_ADDRESS if s.ce_pin is not None else s.address
            drv = VL6180X(bus, start_addr, clock=self.clock, selector=self.selector if mux else None, mux=mux)
            pin = self.pins[s.ce_pin] if s.ce_pin is not None else None
            self._slots.append(_Slot(s.name, drv, s.address, pin, s.offset_mm, self._irq_for[k]))
        if any(slot.ce_pin is not None for slot in self._slots):
            for slot in self._slots:  # every CE low: all sensors off the bus
                if slot.ce_pin is not None:
                    slot.ce_pin.set(False)
            self.clock.sleep(_CE_LOW_S)
        first_error: tuple[_Slot, BaseException] | None = None
        for i in order:
            slot = self._slots[i]
            try:
                self._bring_up(slot, raise_ce=True)
            except (OSError, ProtocolError) as exc:
                if slot.ce_pin is not None:
                    slot.ce_pin.set(False)  # keep it off 0x29 while the next one comes up
                self._fail(slot, exc)
                first_error = first_error or (slot, exc)
        if not any(slot.up for slot in self._slots):
            assert first_error is not None
            failed, cause = first_error
            raise DeviceNotFoundError(
                f"{self._info.backend}: none of the {len(self._slots)} VL6180X sensors answered "
                f"(first, {failed.name} at {failed.driver.address:#04x}{self._where(failed)}: {_describe(cause)}); "
                f"check power, wiring and CE pins, and list what answers on the bus with {self._i2cdetect()}") from cause
        self._t0 = self.clock.now()
        self._k = 0
        self._early = [False] * len(self._slots)

    def _where(self, slot: _Slot) -> str:
        mux = slot.driver.mux
        return f" behind mux {mux[0]:#04x} channel {mux[1]}" if mux else ""

    def _i2cdetect(self) -> str:
        digits = self.config.bus.rsplit("-", 1)[-1]
        return f"`i2cdetect -y {digits}`" if digits.isdigit() else "`i2cdetect -l` and `i2cdetect -y N`"

    def _close(self) -> None:
        for slot in self._slots:
            if slot.up or slot.driver.continuous:
                try:
                    slot.driver.stop_continuous()
                except (OSError, ProtocolError):
                    pass  # a sensor that vanished need not be stopped
        self._release()

    def _release(self) -> None:
        if self.bus is not None and hasattr(self, "selector"):
            self.selector.release()
        if self._given_bus is None and isinstance(self.bus, SMBus2Bus):
            self.bus.close()
            self.bus = None

    @property
    def sensors(self) -> tuple[VL6180X, ...]:
        """The per-sensor drivers in layout order (after ``open()``), e.g. for single
        shots: ``s.stop_continuous(); s.range_single()``. The array keeps polling them in
        :meth:`read`, so use one or the other at a time."""
        return tuple(slot.driver for slot in self._slots)

    # -- bring-up and recovery --------------------------------------------------------
    def _bring_up(self, slot: _Slot, *, raise_ce: bool, at_target: bool = False) -> None:
        """Configure a sensor and start it ranging. With a CE pin and not ``at_target``, it
        is expected at 0x29 (CE raised first when ``raise_ce``) and moved to its address."""
        drv, c = slot.driver, self.config
        if slot.ce_pin is not None and not at_target:
            drv.address = DEFAULT_ADDRESS
            if raise_ce:
                slot.ce_pin.set(True)
                drv.wait_booted()
            drv.initialize(c.settings)
            if slot.target_address != DEFAULT_ADDRESS:
                drv.set_address(slot.target_address)
        else:
            drv.address = slot.target_address
            drv.initialize(c.settings)
        if slot.offset_mm is not None:
            drv.set_offset(slot.offset_mm)
        if c.scaling != 1:
            drv.set_scaling(c.scaling)
        drv.start_continuous(c.period_ms)
        slot.up = True
        slot.failures = 0
        slot.last = None
        slot.last_new_s = self.clock.now()

    def _fail(self, slot: _Slot, exc: BaseException) -> None:
        slot.up = False
        slot.last = None
        slot.failures += 1
        delay = min(self.config.backoff_s * 2 ** (slot.failures - 1), self.config.max_backoff_s)
        slot.retry_at = self.clock.now() + delay
        self.selector.forget()  # the failure may have left a multiplexer in any state
        log.warning("%s: sensor %s failed (%s); retry in %.3f s", self._info.backend, slot.name, exc, delay)

    def _recover(self, slot: _Slot) -> None:
        """Bring a failed sensor back: where it should be, or at 0x29 after a reset."""
        drv = slot.driver
        drv.address = slot.target_address
        try:
            drv.identify()
            slot.recoveries += 1
            self._resume(slot)
            return
        except OSError:
            if slot.ce_pin is None:
                raise
            # Fell back to 0x29 (power loss or CE glitch): keep the other failed sensors
            # in standby so it is the only one answering there, then re-address it.
            for other in self._slots:
                if other is not slot and not other.up and other.ce_pin is not None:
                    other.ce_pin.set(False)
            drv.address = DEFAULT_ADDRESS
            try:
                drv.identify()
                raise_ce = False
            except OSError:
                slot.ce_pin.set(False)
                self.clock.sleep(_CE_LOW_S)
                raise_ce = True
        slot.recoveries += 1
        self._bring_up(slot, raise_ce=raise_ce)

    def _resume(self, slot: _Slot) -> None:
        """A sensor answering at its address again. Not fresh out of reset means it kept
        its registers, so it is still doing what the driver last set it doing (a NACK does
        not stop a chip): carry on when that was ranging. Otherwise configure it again.
        (``SYSRANGE__START`` cannot be asked: it reads 0x02 whether ranging or halted.)"""
        drv = slot.driver
        if drv.continuous and not drv.fresh_out_of_reset():
            slot.up, slot.failures, slot.last_new_s = True, 0, self.clock.now()
            return
        self._bring_up(slot, raise_ce=False, at_target=True)

    # -- frames -------------------------------------------------------------------------
    def _poll_sensor(self, slot: _Slot) -> RangeReading | None:
        drv = slot.driver
        ready = None
        if slot.irq is not None:
            ready = not slot.irq.is_high()  # GPIO1 is configured active low
            if not ready:
                return None
        if self.config.readout == "lean":
            return drv.poll(ready)
        if self.config.readout == "split":
            return drv.poll_status_block()
        drv.select()
        first, last = Reg.RESULT__RANGE_STATUS, Reg.RESULT__RANGE_VAL
        data = drv.read(first, last - first + 1)  # 0x04D..0x062 at once
        block = decode_status_block(data[:3])
        if not (block.sample_ready or block.error_interrupt):
            return None
        drv.write(Reg.SYSTEM__INTERRUPT_CLEAR, [INT_CLEAR_ALL])
        return decode_reading(block.status, data[-1], drv.scale, self.clock.now())

    def _due_s(self) -> float:
        """When the next frame is due on the clock, s."""
        return self._t0 + (self._k + 1) * self.period_s

    def _poll(self) -> ProximityFrame | None:
        # the one case where _read(0.0) raises: the next frame is not due yet
        if self._due_s() - self.clock.now() > 1e-9:
            return None
        return self._read(0.0)

    def _read(self, timeout: float | None) -> ProximityFrame:
        now = self.clock.now()
        due = self._due_s()
        if due > now:
            if timeout is not None and due - now > timeout + 1e-9:
                self.clock.sleep(timeout)
                raise DeviceTimeoutError(f"{self._info.backend}: next frame due in {due - now:.4f} s, beyond the timeout")
            self.clock.sleep(due - now)
        else:
            # A slow reader skips frames rather than queueing them (registers hold the newest).
            self._k = int((now - self._t0) / self.period_s + 1e-9) - 1
        self._k += 1
        # Each sensor has two turns in a frame: early (before every other sensor) or in
        # channel order. A sensor found with nothing new finished its sample just after its
        # turn; it moves to its other turn, and stays there while samples are found there.
        # Otherwise, with frame and sensor on the same period and a few hundred microseconds
        # of jitter in each turn, it would keep finding two samples done in one frame (or
        # one finishing during its read) and lose one: a result is not latched while the
        # previous one is pending.
        early = [i for i in self._order if self._early[i]]
        for i in early + [i for i in self._order if not self._early[i]]:
            slot = self._slots[i]
            if self._visit(slot):  # nothing new
                self._early[i] = not self._early[i]
            elif not slot.up:
                self._early[i] = False
        # the frame from Python lists, one array each (element-wise numpy stores cost more)
        distance, valid, status = [], [], []
        for slot in self._slots:
            last = slot.last
            if slot.up and last is not None:
                ok = last.status is RangeStatus.VALID
                distance.append(last.distance_mm if ok else math.nan)
                valid.append(ok)
                status.append(int(last.status))
            else:
                distance.append(math.nan)
                valid.append(False)
                status.append(NO_ANSWER)
        return ProximityFrame(timestamp=self.clock.now(), distance_mm=np.array(distance, dtype=np.float64),
                              valid=np.array(valid, dtype=bool), status=np.array(status, dtype=np.uint8))

    def _visit(self, slot: _Slot) -> bool:
        """Poll (or retry) one sensor; True when it is up and had nothing new."""
        t = self.clock.now()
        try:
            if not slot.up:
                # due within half a period: retry now rather than a whole frame late
                if t + self.period_s / 2 < slot.retry_at:
                    return False
                self._recover(slot)
                if not slot.up:
                    return False
                # back and still ranging: its pending sample belongs in this frame
            # the default lean readout without an interrupt line: straight to the sensor's poll
            reading = slot.driver.poll(None) if self._lean and slot.irq is None else self._poll_sensor(slot)
            if reading is not None:
                slot.last, slot.last_new_s = reading, t
                return False
            if t - slot.last_new_s <= self._stale_s:
                return True
            # Answers but reports nothing for several measurement periods (the slowest
            # measurement, no target, takes ~57 ms): silently reset, or something stopped
            # it. Configure it again if needed and restart it.
            slot.last = None
            slot.recoveries += 1
            self._bring_up(slot, raise_ce=False, at_target=True)
            return False
        except (OSError, ProtocolError, RuntimeError) as exc:
            # RuntimeError: what GPIO libraries (RPi.GPIO, some gpiod wrappers) raise from a
            # user-supplied CE or interrupt pin; one bad pin must not cost the other sensors
            # their frame.
            self._fail(slot, exc)
            return False

    def health(self) -> dict[str, dict[str, Any]]:
        """Per sensor: up, consecutive failures, recoveries, current address."""
        return {s.name: {"up": s.up, "failures": s.failures, "recoveries": s.recoveries, "address": s.driver.address}
                for s in self._slots}
