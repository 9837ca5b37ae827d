"""``sim://proximity``: a fake proximity array (16 VL6180X on the hand, by default).

Two models, chosen by ``model=``:

* ``scene``: ray casting of the world's hand-object scene (:mod:`handctl.sim.scene`). Each
  sensor of the P2GI layout is a cone of rays; its reading is the nearest hit, plus
  seeded Gaussian noise (2 mm), rounded to the register's 1 mm. A reading above
  ``max_range_mm`` is the register's 255 "no target": ``valid=False``, ``nan`` distance
  and status 7 (VL6180X error code "max convergence", what the sensor reports with nothing
  in range). The sensor samples every ``period_s`` and holds the value in between
  (sample k uses the scene as it was at the sample instant, however late it is read).
* ``simple``: the foundation's stand-in: sensor i rides on digit ``sensor_digits[i]`` of
  the world's velocity-mode hand and sees ``world.object_distance_mm`` shortened as that
  digit closes.

``auto`` (the default) uses the scene when one is attached to the world, the simple model
when the world holds a velocity-mode hand (``sim://hand``) and no scene, and otherwise
attaches the default scene (a cylinder in front of the world's default reach).
"""

from __future__ import annotations

from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field

from ...clock import Clock
from ...registry import url_form_of
from ...types import DeviceInfo, ProximityFrame
from ..world import SimWorld
from .base import CounterStreams, SampledSensor, SimBackend, SimConfig

__all__ = ["SimProximityArray", "SimProximityConfig", "NO_TARGET"]

NO_TARGET = 7  # VL6180X RESULT__RANGE_STATUS "max convergence": nothing in range
NO_TARGET_RAW = 255  # RESULT__RANGE_VAL with no target
_DIGIT_CYCLE = ("index", "middle", "ring", "thumb")


class SimProximityConfig(SimConfig):
    sensors: int = Field(16, ge=1, le=64, description="sensors (scene model: the first N of the 16-sensor layout)")
    period_s: float = Field(0.01, gt=0, le=1.0, description="sensor update period, s")
    noise_mm: float = Field(2.0, ge=0, description="Gaussian range noise, mm RMS")
    max_range_mm: float | None = Field(None, gt=0, le=254,
                                       description="beyond this: no target (default 100 scene, 200 simple)")
    model: Literal["auto", "scene", "simple"] = "auto"


class SimProximityArray(SimBackend, SampledSensor[ProximityFrame]):
    """Fake proximity array; distances in mm, ``nan`` where there is no target."""

    interface: ClassVar[str] = "ProximityArray"
    url_form: ClassVar[str] = url_form_of("sim://proximity")
    description: ClassVar[str] = "fake proximity array (ray-cast hand-object scene, or the simple digit model)"
    Config = SimProximityConfig

    def __init__(self, config: SimProximityConfig | None = None, *, world: SimWorld | None = None,
                 clock: Clock | None = None, **options: Any) -> None:
        self.config = config if config is not None else SimProximityConfig(**options)
        self.world = self._world(self.config, world, clock)
        super().__init__(clock=self.world.clock)
        c = self.config
        self.period_s = c.period_s
        self.model = self._choose_model()
        if self.model == "scene":
            from ..scene.scene import scene_of

            scene = scene_of(self.world)
            assert scene is not None
            if c.sensors > len(scene.mounts):
                from ...errors import ConfigError

                raise ConfigError(f"sim://proximity: the scene's layout has {len(scene.mounts)} sensors, "
                                  f"sensors={c.sensors} asked for more")
            self.scene = scene
            names = scene.sensor_names[: c.sensors]
            self.max_range_mm = 100.0 if c.max_range_mm is None else c.max_range_mm
            extra: dict[str, Any] = {"model": "scene", "cone_angle_deg": scene.cone_angle_deg,
                                     "cone_rays": 1 + scene.cone_rays, "no_target_status": NO_TARGET,
                                     "mounts": [m.model_dump(mode="json") for m in scene.mounts[: c.sensors]]}
        else:
            names = tuple(f"p{i}" for i in range(c.sensors))
            self.max_range_mm = 200.0 if c.max_range_mm is None else c.max_range_mm
            extra = {"model": "simple", "no_target_status": NO_TARGET}
        self.sensor_digits = tuple(_DIGIT_CYCLE[i % len(_DIGIT_CYCLE)] for i in range(c.sensors))
        extra["sensor_digits"] = self.sensor_digits
        self._info = DeviceInfo(
            interface="ProximityArray", backend="sim://proximity", model="simulated VL6180X array",
            channels=names, units="mm", sample_rate_hz=1.0 / c.period_s,
            limits={"distance_mm": (0.0, self.max_range_mm)}, extra=extra,
        )
        self._key = int(self.world.rng(f"sim://proximity/{c.seed}").integers(2**63))
        self._noise = CounterStreams(self._key)  # counter_rng(key, k)'s draws, one Philox rewound

    def _choose_model(self) -> str:
        if self.config.model != "auto":
            return self.config.model
        if "scene" in self.world.extensions:
            return "scene"
        legacy = any(not hasattr(h, "joint_angles_at") for h in self.world.hands.values())
        return "simple" if legacy else "scene"

    def _frame(self, k: int, t: float) -> ProximityFrame:
        c = self.config
        rng = self._noise.at(k)
        if self.model == "scene":
            true = 1e3 * self.scene.true_distances(t)[: c.sensors]
            with np.errstate(invalid="ignore"):
                measured = np.round(np.maximum(true + rng.normal(0.0, c.noise_mm, c.sensors), 0.0))
        else:
            hand = self.world.hand
            closure = hand.closure() if hand is not None else {}
            base = float(self.world.object_distance_mm)
            true = np.array([base * (1.0 - 0.8 * closure.get(d, 0.0)) for d in self.sensor_digits])
            measured = np.clip(true + rng.normal(0.0, c.noise_mm, c.sensors), 0.0, None)
        valid = np.isfinite(measured) & (measured <= self.max_range_mm)
        distance = np.where(valid, measured, np.nan)
        status = np.where(valid, 0, NO_TARGET).astype(np.uint8)
        return ProximityFrame(timestamp=t, distance_mm=distance, valid=valid, status=status)
