"""``sim://pose``: a fake wrist pose tracker following ``world.wrist_path``.

Adds white position noise and a slow random-walk drift (both seeded, per sample), and
reports high tracker confidence. The velocity is the path's exact central difference.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from pydantic import Field

from ..clock import Clock
from ..types import DeviceInfo, Pose
from .base import SampledSensor, SimBackend, SimConfig, counter_rng
from .world import SimWorld

__all__ = ["SimPoseTracker", "SimPoseConfig"]


class SimPoseConfig(SimConfig):
    rate_hz: float = Field(200.0, gt=0, le=2000)
    noise_m: float = Field(0.001, ge=0, description="white position noise, m RMS")
    drift_m_per_sqrt_s: float = Field(0.0005, ge=0, description="random-walk drift density")


class SimPoseTracker(SimBackend, SampledSensor[Pose]):
    """Fake pose tracker in the world frame (x forward, y left, z up)."""

    interface: ClassVar[str] = "PoseTracker"
    url_form: ClassVar[str] = "sim://pose?rate_hz=200&seed=0"
    description: ClassVar[str] = "fake wrist pose tracker"
    Config = SimPoseConfig

    def __init__(self, config: SimPoseConfig | None = None, *, world: SimWorld | None = None,
                 clock: Clock | None = None, **options: Any) -> None:
        self.config = config if config is not None else SimPoseConfig(**options)
        self.world = self._world(self.config, world, clock)
        super().__init__(clock=self.world.clock)
        self.period_s = 1.0 / self.config.rate_hz
        self._info = DeviceInfo(
            interface="PoseTracker", backend="sim://pose", model="simulated pose tracker",
            channels=("x", "y", "z", "qx", "qy", "qz", "qw"), units="m", sample_rate_hz=self.config.rate_hz,
        )
        self._key = int(self.world.rng(f"sim://pose/{self.config.seed}").integers(2**63))
        self._drift = np.zeros(3)
        self._drift_k = 0

    def _frame(self, k: int, t: float) -> Pose:
        c = self.config
        # Drift is a random walk: step it through every sample, skipped or not.
        step = c.drift_m_per_sqrt_s * np.sqrt(self.period_s)
        while self._drift_k < k:
            self._drift_k += 1
            self._drift = self._drift + counter_rng(self._key ^ 0x5A5A, self._drift_k).normal(0.0, step, 3)
        pos, quat = self.world.wrist_path(t)
        h = 1e-3
        vel = (self.world.wrist_path(t + h)[0] - self.world.wrist_path(t - h)[0]) / (2 * h)
        noisy = np.asarray(pos, dtype=np.float64) + self._drift + counter_rng(self._key, k).normal(0.0, c.noise_m, 3)
        return Pose(timestamp=t, position_m=noisy, orientation_xyzw=quat, velocity_m_s=vel,
                    tracker_confidence=3, mapper_confidence=3, confident=True)
