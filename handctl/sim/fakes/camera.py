"""``sim://camera``: a fake camera.

Renders ``world.extensions["camera_scene"]`` when a subsystem has attached one (a
callable ``(t, rng, width, height) -> uint8 BGR image``); otherwise a grey frame with
seeded sensor noise.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from pydantic import Field

from ...clock import Clock
from ...registry import url_form_of
from ...types import DeviceInfo, ImageFrame
from ..world import SimWorld
from .base import SampledSensor, SimBackend, SimConfig, counter_rng

__all__ = ["SimCamera", "SimCameraConfig"]


class SimCameraConfig(SimConfig):
    width: int = Field(320, ge=16, le=4096)
    height: int = Field(240, ge=16, le=4096)
    fps: float = Field(30.0, gt=0, le=240)


class SimCamera(SimBackend, SampledSensor[ImageFrame]):
    """Fake camera producing BGR frames at ``fps``."""

    interface: ClassVar[str] = "Camera"
    url_form: ClassVar[str] = url_form_of("sim://camera")
    description: ClassVar[str] = "fake camera"
    Config = SimCameraConfig

    def __init__(self, config: SimCameraConfig | None = None, *, world: SimWorld | None = None,
                 clock: Clock | None = None, **options: Any) -> None:
        self.config = config if config is not None else SimCameraConfig(**options)
        self.world = self._world(self.config, world, clock)
        super().__init__(clock=self.world.clock)
        c = self.config
        self.period_s = 1.0 / c.fps
        self._info = DeviceInfo(
            interface="Camera", backend="sim://camera", model="simulated camera",
            channels=("b", "g", "r"), units="uint8", sample_rate_hz=c.fps,
            extra={"width": c.width, "height": c.height},
        )
        self._key = int(self.world.rng(f"sim://camera/{c.seed}").integers(2**63))

    def _frame(self, k: int, t: float) -> ImageFrame:
        c = self.config
        rng = counter_rng(self._key, k)
        scene = self.world.extensions.get("camera_scene")
        if scene is not None:
            image = np.asarray(scene(t, rng, c.width, c.height), dtype=np.uint8)
        else:
            noise = rng.normal(0.0, 3.0, (c.height, c.width, 1))
            image = np.clip(110.0 + noise, 0, 255).astype(np.uint8).repeat(3, axis=2)
        return ImageFrame(timestamp=t, image=image)
