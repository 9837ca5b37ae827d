"""``sim://vl6180x``: the real ``vl6180x+i2c`` driver on a simulated I2C bus of register
models, whose targets come from the world's hand-object scene.

The same ray casting as ``sim://proximity`` (:mod:`handctl.sim.scene`, the 16-sensor P2GI
layout, cone rays, the table and the objects) gives each :class:`SimVL6180X` its true
distance at the moment a measurement's convergence window opens; the chip model turns it
into what a VL6180X reports (1 mm steps, noise, 8-12 ms measurements, no-target and
overflow codes past ~200 mm); the unmodified :class:`~handctl.drivers.vl6180x.VL6180XArray`
reads them over :class:`~handctl.sim.i2c.SimI2CBus` (CE addressing, or TCA9548As with
``wiring=mux``). Channel names are the scene's, so a script written on ``sim://proximity``
runs unchanged here, and then on ``vl6180x+i2c`` hardware.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Literal

from pydantic import Field

from ...clock import Clock
from ...errors import ConfigError
from ...registry import BackendURL, config_from_url, url_form_of
from ..fakes.base import SimConfig
from ..i2c.bus import SimI2CBus
from ..i2c.tca9548a import SimTCA9548A
from ..world import SimWorld
from .model import SimCEPin, SimInterruptPin, SimVL6180X

__all__ = ["SimVL6180XArray", "SimVL6180XConfig", "SceneRanges"]


class SimVL6180XConfig(SimConfig):
    """Options of ``sim://vl6180x?...``."""

    sensors: int = Field(16, ge=1, le=16, description="the first N sensors of the scene's layout")
    period_ms: int = Field(20, ge=10, le=2560, multiple_of=10, description="inter-measurement (and frame) period, ms")
    wiring: Literal["ce", "mux"] = Field("ce", description="ce: CE pins and new addresses; mux: TCA9548As at 0x70..")
    irq: bool = Field(False, description="wire every sensor's GPIO1 interrupt line to the driver")
    readout: Literal["lean", "split", "block"] = "lean"
    reflectance: float = Field(0.5, gt=0, le=1, description="target reflectance (0.17 grey card .. 0.88 white)")
    noise_mm: float = Field(1.0, ge=0, description="ranging noise of each chip, mm RMS")
    bus_hz: float = Field(400_000.0, gt=0, description="SCL frequency of the simulated bus, Hz")


class SceneRanges:
    """True distance (mm, ``None``: nothing hit) of each scene sensor at a time, one ray cast
    per distinct time shared by all sensors."""

    def __init__(self, scene: Any) -> None:
        self.scene = scene
        self._t: float | None = None
        self._mm: list[float | None] = []

    def distance_mm(self, index: int, t: float) -> float | None:
        if t != self._t:
            self._mm = [1e3 * float(d) if math.isfinite(d) else None for d in self.scene.true_distances(t)]
            self._t = t
        return self._mm[index]

    def target(self, index: int) -> Any:
        """``t -> distance_mm`` for :class:`SimVL6180X` ``target=``."""
        return lambda t: self.distance_mm(index, t)


class SimVL6180XArray:
    """``sim://vl6180x``: builds the bus, the chips and the real driver (unopened)."""

    interface: ClassVar[str] = "ProximityArray"
    url_form: ClassVar[str] = url_form_of("sim://vl6180x")
    description: ClassVar[str] = "real VL6180X driver on a simulated I2C bus of register models ray-casting the scene"

    @classmethod
    def from_url(cls, url: BackendURL, *, world: SimWorld | None = None, clock: Clock | None = None,
                 **kwargs: Any) -> Any:
        if url.path.strip("/"):
            raise ConfigError(f"{url.raw!r}: sim://vl6180x takes no path; expected {cls.url_form}")
        c = config_from_url(SimVL6180XConfig, url, cls.url_form)
        if world is None:
            world = SimWorld(seed=c.seed, clock=clock)
        elif clock is not None and clock is not world.clock:
            raise ConfigError("pass either world= or clock=, not a clock that differs from the world's")
        return build(world, c, **kwargs)


def build(world: SimWorld, c: SimVL6180XConfig, **kwargs: Any) -> Any:
    """The unopened :class:`~handctl.drivers.vl6180x.VL6180XArray` on the simulated bus;
    the bus and the chips are on its ``sim_bus`` and ``sim_chips`` attributes."""
    from ...drivers.vl6180x import VL6180XArray, VL6180XLayout
    from ..scene.scene import scene_of

    scene = scene_of(world)
    assert scene is not None
    if c.sensors > len(scene.mounts):
        raise ConfigError(f"sim://vl6180x: the scene's layout has {len(scene.mounts)} sensors, sensors={c.sensors} asked for more")
    names = scene.sensor_names[: c.sensors]
    ranges = SceneRanges(scene)
    clock = world.clock
    bus = SimI2CBus(c.bus_hz, clock=clock)
    seed = int(world.rng(f"sim://vl6180x/{c.seed}").integers(2**31))
    chips = [SimVL6180X(clock, seed=seed + i, reflectance=c.reflectance, noise_mm=c.noise_mm, target=ranges.target(i))
             for i in range(c.sensors)]
    pins: list[SimCEPin] | None = None
    if c.wiring == "mux":
        muxes = tuple(0x70 + j for j in range((c.sensors + 7) // 8))
        boards = [bus.attach_device(SimTCA9548A(a)) for a in muxes]
        for i, chip in enumerate(chips):
            boards[i // 8].attach(i % 8, chip)  # type: ignore[attr-defined]
        base = VL6180XLayout.behind_muxes(c.sensors, muxes)
    else:
        for chip in chips:
            bus.attach(chip)
        pins = [SimCEPin(chip) for chip in chips]
        base = VL6180XLayout.addressed(c.sensors)
    layout = VL6180XLayout(sensors=[s.model_copy(update={"name": names[i]}) for i, s in enumerate(base.sensors)])
    irq = [SimInterruptPin(chip) for chip in chips] if c.irq else None
    array = VL6180XArray(bus=bus, clock=clock, layout=layout, pins=pins, irq_pins=irq, period_ms=c.period_ms,
                         readout=c.readout, backend="sim://vl6180x", **kwargs)
    array.sim_bus = bus
    array.sim_chips = chips
    return array
