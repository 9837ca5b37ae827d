"""``sim://proximity``: a fake proximity array seeing the world's hand close on an object.

A deliberately simple geometric stand-in: sensor i rides on digit ``sensor_digits[i]``
and sees ``world.object_distance_mm`` shortened as that digit closes, plus 2 mm of seeded
noise, held between sensor periods (sample-and-hold, as the VL6180X's ~100 Hz ranging).
Targets beyond ``max_range_mm`` report no target (VL6180X error code 7). The ray-cast
hand-object scene replaces this model when it is attached to the world.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from pydantic import Field

from ..clock import Clock
from ..types import DeviceInfo, ProximityFrame
from .base import SampledSensor, SimBackend, SimConfig, counter_rng
from .world import SimWorld

__all__ = ["SimProximityArray", "SimProximityConfig"]

NO_TARGET = 7  # VL6180X RESULT__RANGE_STATUS "max convergence": nothing in range
_DIGIT_CYCLE = ("index", "middle", "ring", "thumb")


class SimProximityConfig(SimConfig):
    sensors: int = Field(16, ge=1, le=64)
    period_s: float = Field(0.01, gt=0, le=1.0, description="sensor update period, s")
    noise_mm: float = Field(2.0, ge=0)
    max_range_mm: float = Field(200.0, gt=0, le=255)


class SimProximityArray(SimBackend, SampledSensor[ProximityFrame]):
    """Fake proximity array; distances in mm, ``nan`` where there is no target."""

    interface: ClassVar[str] = "ProximityArray"
    url_form: ClassVar[str] = "sim://proximity?sensors=16&period_s=0.01&seed=0"
    description: ClassVar[str] = "fake proximity array"
    Config = SimProximityConfig

    def __init__(self, config: SimProximityConfig | None = None, *, world: SimWorld | None = None,
                 clock: Clock | None = None, **options: Any) -> None:
        self.config = config if config is not None else SimProximityConfig(**options)
        self.world = self._world(self.config, world, clock)
        super().__init__(clock=self.world.clock)
        c = self.config
        self.period_s = c.period_s
        self.sensor_digits = tuple(_DIGIT_CYCLE[i % len(_DIGIT_CYCLE)] for i in range(c.sensors))
        self._info = DeviceInfo(
            interface="ProximityArray", backend="sim://proximity", model="simulated proximity array",
            channels=tuple(f"p{i}" for i in range(c.sensors)), units="mm", sample_rate_hz=1.0 / c.period_s,
            limits={"distance_mm": (0.0, c.max_range_mm)},
            extra={"sensor_digits": self.sensor_digits},
        )
        self._key = int(self.world.rng(f"sim://proximity/{c.seed}").integers(2**63))

    def _frame(self, k: int, t: float) -> ProximityFrame:
        c = self.config
        hand = self.world.hand
        closure = hand.closure() if hand is not None else {}
        base = float(self.world.object_distance_mm)
        true = np.array([base * (1.0 - 0.8 * closure.get(d, 0.0)) for d in self.sensor_digits])
        measured = true + counter_rng(self._key, k).normal(0.0, c.noise_mm, c.sensors)
        valid = np.isfinite(measured) & (measured <= c.max_range_mm)
        distance = np.where(valid, np.clip(measured, 0.0, None), np.nan)
        status = np.where(valid, 0, NO_TARGET).astype(np.uint8)
        return ProximityFrame(timestamp=t, distance_mm=distance, valid=valid, status=status)
