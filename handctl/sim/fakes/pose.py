"""``sim://pose``: a fake wrist pose tracker following ``world.wrist_path``.

Two error models, chosen by ``model=``:

* ``t265`` (used by ``auto`` when a hand-object scene is attached to the world): a
  simulated RealSense T265 on the back of the hand. It reports the pose of the hand (palm)
  frame in the world frame, i.e. with the mount extrinsic and the world alignment already
  applied, with the error structure of visual-inertial odometry: a per-session scale
  error and heading error on the displacement since ``open()`` (``scale_error`` RMS,
  ``heading_error_deg`` RMS), a slow random-walk drift and white noise, plus a small
  orientation jitter. With the defaults the position error stays below 5 % of the
  distance travelled and the drift over an out-and-back reach below 1 % (seed 000's
  figures for the real T265; ``docs/scene.md``).
* ``simple`` (``auto`` without a scene): white noise plus random-walk drift only.

The velocity is the path's exact central difference.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field

from ...clock import Clock
from ...registry import url_form_of
from ...types import DeviceInfo, Pose
from ..world import SimWorld
from .base import CounterStreams, SampledSensor, SimBackend, SimConfig, counter_rng

__all__ = ["SimPoseTracker", "SimPoseConfig"]


class SimPoseConfig(SimConfig):
    rate_hz: float = Field(200.0, gt=0, le=2000)
    noise_m: float = Field(0.001, ge=0, description="white position noise, m RMS")
    drift_m_per_sqrt_s: float = Field(0.0005, ge=0, description="random-walk drift density")
    scale_error: float = Field(0.01, ge=0, le=0.05, description="t265 model: RMS scale error of the displacement")
    heading_error_deg: float = Field(0.5, ge=0, le=10, description="t265 model: RMS heading error, deg")
    orientation_noise_deg: float = Field(0.1, ge=0, le=10, description="t265 model: orientation jitter, deg RMS")
    model: Literal["auto", "t265", "simple"] = "auto"


def _small_rotation(rv: list[float]) -> list[float]:
    # on Python floats, which round as numpy's float64 one operation at a time; the norm
    # adds the squares left to right, as np.linalg.norm does
    x, y, z = rv
    angle = math.sqrt((x * x + y * y) + z * z)
    if angle == 0.0:
        return [0.0, 0.0, 0.0, 1.0]
    s = math.sin(angle / 2)
    return [x / angle * s, y / angle * s, z / angle * s, math.cos(angle / 2)]


def _quat_mul_f(a: list[float], b: list[float]) -> list[float]:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return [aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz]


class SimPoseTracker(SimBackend, SampledSensor[Pose]):
    """Fake pose tracker in the world frame (x forward, y left, z up)."""

    interface: ClassVar[str] = "PoseTracker"
    url_form: ClassVar[str] = url_form_of("sim://pose")
    description: ClassVar[str] = "fake wrist pose tracker (T265 error model with a scene)"
    Config = SimPoseConfig

    def __init__(self, config: SimPoseConfig | None = None, *, world: SimWorld | None = None,
                 clock: Clock | None = None, **options: Any) -> None:
        self.config = config if config is not None else SimPoseConfig(**options)
        self.world = self._world(self.config, world, clock)
        super().__init__(clock=self.world.clock)
        c = self.config
        self.period_s = 1.0 / c.rate_hz
        self.model = c.model if c.model != "auto" else ("t265" if "scene" in self.world.extensions else "simple")
        self._info = DeviceInfo(
            interface="PoseTracker", backend="sim://pose", model="simulated T265" if self.model == "t265"
            else "simulated pose tracker", channels=("x", "y", "z", "qx", "qy", "qz", "qw"), units="m",
            sample_rate_hz=c.rate_hz, extra={"model": self.model, "frame": "hand (palm) frame in the world frame"},
        )
        self._key = int(self.world.rng(f"sim://pose/{c.seed}").integers(2**63))
        session = counter_rng(self._key ^ 0x7265, 0)
        self._scale = 1.0 + float(np.clip(session.normal(0.0, c.scale_error), -3 * c.scale_error, 3 * c.scale_error))
        heading = math.radians(float(session.normal(0.0, c.heading_error_deg)))
        ch, sh = math.cos(heading), math.sin(heading)
        self._heading = np.array([[ch, -sh, 0.0], [sh, ch, 0.0], [0.0, 0.0, 1.0]])
        self._drift = np.zeros(3)
        self._drift_k = 0
        # counter_rng(key, k) and counter_rng(key ^ 0x5A5A, k) without a generator per sample
        self._noise, self._walk = CounterStreams(self._key), CounterStreams(self._key ^ 0x5A5A)

    def _open(self) -> None:
        super()._open()
        self._origin = np.asarray(self.world.wrist_path(self._t0)[0], dtype=np.float64)
        # Sample numbers restart at open(), so the drift walk restarts with them; kept, it
        # would stay frozen at the last session's value until k caught up with the old count.
        self._drift = np.zeros(3)
        self._drift_k = 0

    def _frame(self, k: int, t: float) -> Pose:
        c = self.config
        # Drift is a random walk: step it through every sample, skipped or not.
        step = c.drift_m_per_sqrt_s * np.sqrt(self.period_s)
        while self._drift_k < k:
            self._drift_k += 1
            self._drift = self._drift + self._walk.at(self._drift_k).normal(0.0, step, 3)
        pos, quat = self.world.wrist_path(t)
        pos = np.asarray(pos, dtype=np.float64)
        h = 1e-3
        vel = (self.world.wrist_path(t + h)[0] - self.world.wrist_path(t - h)[0]) / (2 * h)
        rng = self._noise.at(k)
        noise = rng.normal(0.0, c.noise_m, 3)
        if self.model == "t265":
            pos = self._origin + self._scale * (self._heading @ (pos - self._origin))
            jitter = rng.normal(0.0, math.radians(c.orientation_noise_deg), 3)
            qx, qy, qz, qw = _quat_mul_f(_small_rotation(jitter.tolist()), np.asarray(quat, dtype=np.float64).tolist())
            norm = math.sqrt(((qx * qx + qy * qy) + qz * qz) + qw * qw)  # np.linalg.norm: left to right
            quat = np.array([qx / norm, qy / norm, qz / norm, qw / norm])
            vel = self._scale * (self._heading @ vel)
        noisy = pos + self._drift + noise
        return Pose(timestamp=t, position_m=noisy, orientation_xyzw=quat, velocity_m_s=vel,
                    tracker_confidence=3, mapper_confidence=3, confident=True)
