"""Where each VL6180X of an array sits: on the bus (address, multiplexer channel, CE pin)
and on the hand (mounting link and pose). Saved as JSON (schema ``vl6180x-layout``)."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BeforeValidator, Field, model_validator

from ...config import VersionedModel
from ...errors import ConfigError
from ...hands.mount import SensorMount

__all__ = ["SensorSlot", "VL6180XLayout", "Address", "parse_int"]


def parse_int(value: Any) -> Any:
    """Accept ``0x70`` / ``"0x70"`` / ``"112"`` (query strings and JSON alike)."""
    if isinstance(value, str):
        try:
            return int(value.strip(), 0)
        except ValueError:
            return value  # pydantic reports it
    return value


Address = Annotated[int, BeforeValidator(parse_int), Field(ge=0x08, le=0x77)]


class SensorSlot(SensorMount):
    """One sensor: its place on the bus, and (inherited from
    :class:`handctl.hands.SensorMount`, the one mount type of handctl) its place on the hand.

    :ivar name: channel name in ``info.channels`` and frames.
    :ivar address: 7-bit address it is read at (0x29 unless reassigned over its CE pin).
    :ivar mux: TCA9548A address when it sits behind one, with ``channel`` 0..7.
    :ivar ce_pin: index into the ``pins=`` sequence for the GPIO driving its GPIO0/CE.
    :ivar irq_pin: index into the ``irq_pins=`` sequence for the GPIO reading its GPIO1
        interrupt line (active low); a sensor whose line is high is not polled.
    :ivar link: the hand link it is mounted on (e.g. ``"index_2"``, ``"palm"``).
    :ivar position_mm: sensor origin in the link frame, mm.
    :ivar orientation_xyzw: sensor frame in the link frame (scalar last); the beam is +z.
    :ivar offset_mm: calibrated part-to-part offset to write at start (None: factory value).
    """

    address: Address = 0x29
    mux: Annotated[int, BeforeValidator(parse_int), Field(ge=0x70, le=0x77)] | None = None
    channel: int | None = Field(default=None, ge=0, le=7)
    ce_pin: int | None = Field(default=None, ge=0)
    irq_pin: int | None = Field(default=None, ge=0)
    offset_mm: float | None = Field(default=None, ge=-128, le=127)

    def mount(self) -> SensorMount:
        """Only the hand-side part (what an algorithm needs to place the sensor's rays)."""
        return SensorMount(name=self.name, link=self.link, position_mm=self.position_mm,
                           orientation_xyzw=self.orientation_xyzw)

    @model_validator(mode="after")
    def _mux_pair(self) -> SensorSlot:
        if (self.mux is None) != (self.channel is None):
            raise ValueError("give both mux and channel for a sensor behind a multiplexer, or neither")
        return self


class VL6180XLayout(VersionedModel):
    """The sensors of one array, in frame order."""

    SCHEMA = "vl6180x-layout"
    SCHEMA_VERSION = 1

    sensors: list[SensorSlot] = Field(min_length=1)

    @model_validator(mode="after")
    def _unique(self) -> VL6180XLayout:
        names = [s.name for s in self.sensors]
        if len(set(names)) != len(names):
            raise ValueError(f"sensor names must be unique, got {names}")
        where = [(s.mux, s.channel, s.address) for s in self.sensors]
        if len(set(where)) != len(where):
            raise ValueError("two sensors share a bus position (mux, channel, address)")
        # A sensor on the main bus is visible from every multiplexer channel.
        main = {s.address for s in self.sensors if s.mux is None}
        clash = sorted({s.address for s in self.sensors if s.mux is not None} & main)
        if clash:
            raise ValueError(f"addresses {[hex(a) for a in clash]} are used on the main bus and behind a multiplexer")
        pins = [s.ce_pin for s in self.sensors if s.ce_pin is not None]
        if len(set(pins)) != len(pins):
            raise ValueError("two sensors share a CE pin")
        return self

    @property
    def muxes(self) -> tuple[int, ...]:
        return tuple(sorted({s.mux for s in self.sensors if s.mux is not None}))

    @classmethod
    def addressed(cls, n: int, first_address: int = 0x30) -> VL6180XLayout:
        """``n`` sensors on the main bus, sensor i on CE pin i, moved to ``first_address + i``."""
        if first_address + n - 1 > 0x77:
            raise ConfigError(f"{n} addresses from {first_address:#x} run past 0x77")
        return cls(sensors=[SensorSlot(name=f"p{i}", address=first_address + i, ce_pin=i) for i in range(n)])

    @classmethod
    def behind_muxes(cls, n: int, muxes: tuple[int, ...] = (0x70,)) -> VL6180XLayout:
        """``n`` sensors at 0x29, sensor i on channel ``i % 8`` of ``muxes[i // 8]``."""
        if n > 8 * len(muxes):
            raise ConfigError(f"{n} sensors need {(n + 7) // 8} multiplexers, got {len(muxes)}")
        return cls(sensors=[SensorSlot(name=f"p{i}", mux=muxes[i // 8], channel=i % 8) for i in range(n)])
