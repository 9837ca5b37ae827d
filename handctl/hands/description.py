"""A hand as plain data: its kinematic chain, joint limits and the sensors mounted on it."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError
from .kinematics import N_FRAMES, AllegroKinematics, default_kinematics
from .layout import p2gi_layout
from .mount import SensorMount

__all__ = ["HandDescription", "allegro_p2gi"]


@dataclass(frozen=True, eq=False)
class HandDescription:
    """A hand's kinematics and its proximity sensors, in the order a ``ProximityArray``
    reports them.

    :ivar name: a short model name.
    :ivar kinematics: forward kinematics and joint limits (palm frame, m, rad).
    :ivar mounts: the sensors, in frame order.
    """

    name: str
    kinematics: AllegroKinematics
    mounts: tuple[SensorMount, ...]

    def __post_init__(self) -> None:
        for m in self.mounts:
            self.kinematics.link_frame(m.link)  # raises on an unknown link
        names = [m.name for m in self.mounts]
        if len(set(names)) != len(names):
            raise ConfigError(f"sensor names must be unique, got {names}")
        idx = [self.kinematics.link_frame(m.link) for m in self.mounts]
        f = np.array([i[0] for i in idx], dtype=np.int64)
        object.__setattr__(self, "_finger", f)
        object.__setattr__(self, "_frame", np.array([i[1] for i in idx], dtype=np.int64))
        object.__setattr__(self, "_on_palm", f < 0)
        object.__setattr__(self, "_any_palm", bool((f < 0).any()))
        # frame (finger, k) as one index into the 4 * N_FRAMES frames of a finger-major batch
        object.__setattr__(self, "_flat_frame", f * N_FRAMES + np.array([i[1] for i in idx], dtype=np.int64))
        object.__setattr__(self, "_pos_l", np.array([m.position_m for m in self.mounts], dtype=np.float64))
        object.__setattr__(self, "_dir_l", np.array([m.beam_direction for m in self.mounts], dtype=np.float64))

    @property
    def n_sensors(self) -> int:
        return len(self.mounts)

    @property
    def n_joints(self) -> int:
        return self.kinematics.n_joints

    def with_mounts(self, mounts: Sequence[SensorMount]) -> HandDescription:
        """The same hand with other sensors (e.g. a driver's layout)."""
        return HandDescription(self.name, self.kinematics, tuple(mounts))

    def sensor_poses(self, q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Sensor origins (B, N, 3) in m and unit beams (B, N, 3) in the palm frame for
        joint vectors ``q`` ((M,) or (B, M), rad)."""
        frames = self.kinematics.forward(q)
        f, k, palm = self._finger, self._frame, self._on_palm  # type: ignore[attr-defined]
        pos_l, dir_l = self._pos_l, self._dir_l  # type: ignore[attr-defined]
        bsz = frames.rot.shape[0]
        if not self._any_palm:  # type: ignore[attr-defined]
            # frames.rot[:, f, k] and frames.pos[:, f, k], gathered through one flat index
            flat = self._flat_frame  # type: ignore[attr-defined]
            rot = np.take(frames.rot.reshape(bsz, -1, 3, 3), flat, axis=1)
            org = np.take(frames.pos.reshape(bsz, -1, 3), flat, axis=1)
        else:
            rot = np.empty((bsz, len(f), 3, 3))
            org = np.empty((bsz, len(f), 3))
            rot[:, ~palm] = frames.rot[:, f[~palm], k[~palm]]
            org[:, ~palm] = frames.pos[:, f[~palm], k[~palm]]
            rot[:, palm] = np.eye(3)
            org[:, palm] = 0.0
        origins = (rot @ pos_l[:, :, None])[..., 0] + org
        beams = (rot @ dir_l[:, :, None])[..., 0]
        return origins, beams


@lru_cache(maxsize=1)
def allegro_p2gi() -> HandDescription:
    """The right Allegro hand with seed 000's 16 proximity sensors (:func:`p2gi_layout`)."""
    kin = default_kinematics()
    return HandDescription("allegro_right_p2gi", kin, p2gi_layout(kin))
