"""Point-cloud mapping from proximity readings (seed 000, section II-B).

Each valid reading of sensor ``i`` is a point ``o_i + d_i * b_i`` in the hand frame (the
sensor's origin and beam from forward kinematics of the current joints), carried into the
world by the pose tracker's hand pose. The map keeps world points, since the object stands
still while the hand moves, and hands them back in the current hand frame. Three rules
refine it:

1. **Minimum spacing**: a point closer than ``min_spacing_m`` to a stored point is not
   added, so a surface the hand lingers over is not over-weighted in the cloud's centre and
   principal axes. The default, 4 mm, follows Supplementary Note 1's reasoning: about twice
   the VL6180X's 2 mm noise (finer spacing stores noise, not shape) and five points across
   the smallest 20 mm training object (coarser spacing loses its curvature).
2. **Graspable space**: only points inside two boxes of the hand frame, one on the palmar
   side and one on the radial (lateral) side of the index, can be the target; the rest
   (a neighbour passed on the way in) are rejected when acquired, and stored points that
   leave the boxes as the hand moves no longer count.
3. **Floor**: a flat horizontal band at the bottom of the cloud is the support surface.
   When the lowest ``floor_band_m`` of the cloud holds at least ``floor_min_points``
   points spread over ``floor_min_extent_m`` horizontally with a vertical normal, those
   points are labelled floor, not object.

Memory is bounded: at most ``max_points`` points, and when full the oldest is overwritten
(a ring buffer; the object's newest view matters most at grasp time). Each update costs
``O(max_points)`` whatever the trial's length. Invalid readings, readings at or beyond
``max_range_mm`` and a frame whose timestamp is not newer than the last one used (a
sample-and-hold repeat) add nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, Field

from ..errors import ConfigError
from ..hands import HandDescription
from ..hands.frames import matrix_from_quat
from ..types import Pose, ProximityFrame

__all__ = ["MapConfig", "PointCloudMap", "MapUpdate", "CloudView"]

F = NDArray[np.float64]


class MapConfig(BaseModel):
    """Parameters of :class:`PointCloudMap` (lengths in m unless named otherwise).

    :ivar palmar_box_m: ``((x0, y0, z0), (x1, y1, z1))`` hand-frame box in front of the palm.
    :ivar lateral_box_m: the box on the radial side of the index (lateral pinch).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    min_spacing_m: float = Field(default=0.004, ge=0.0, le=0.05)
    max_points: int = Field(default=1024, ge=16, le=1 << 16)
    max_range_mm: float = Field(default=100.0, gt=0.0)
    palmar_box_m: tuple[tuple[float, float, float], tuple[float, float, float]] = (
        (0.0, -0.07, -0.07), (0.14, 0.07, 0.17))
    lateral_box_m: tuple[tuple[float, float, float], tuple[float, float, float]] = (
        (-0.04, 0.0, 0.0), (0.08, 0.14, 0.17))
    floor_band_m: float = Field(default=0.008, gt=0.0)
    floor_min_points: int = Field(default=6, ge=3)
    floor_min_extent_m: float = Field(default=0.04, gt=0.0)
    rejected_keep: int = Field(default=256, ge=0, description="rejected points kept for plotting")


@dataclass(frozen=True)
class MapUpdate:
    """What one :meth:`PointCloudMap.update` did (counts of readings)."""

    added: int
    too_close: int
    outside: int
    invalid: int
    repeat: bool


@dataclass(frozen=True, eq=False)
class CloudView:
    """The map seen from the current hand pose, points in the hand frame (m).

    :ivar object_hand_m: (K, 3) target points (graspable space, not floor).
    :ivar floor_hand_m: (L, 3) points labelled floor.
    :ivar outside_hand_m: (J, 3) stored points now outside the graspable space.
    :ivar floor_height_m: world height of the support surface, or ``nan``.
    """

    object_hand_m: F
    floor_hand_m: F
    outside_hand_m: F
    floor_height_m: float


def _in_box(p: F, box: tuple[tuple[float, float, float], tuple[float, float, float]]) -> NDArray[np.bool_]:
    lo, hi = np.asarray(box[0]), np.asarray(box[1])
    return np.asarray(np.all((p >= lo) & (p <= hi), axis=-1))


class PointCloudMap:
    """The object's point cloud, built from proximity frames as the hand moves.

    :param hand: the hand and its sensor mounts (in the proximity array's channel order).
    :param config: the rules' parameters.
    """

    def __init__(self, hand: HandDescription, config: MapConfig | None = None) -> None:
        self.hand = hand
        self.config = config if config is not None else MapConfig()
        self.reset()

    def reset(self) -> None:
        """Forget every point (a new reach)."""
        n = self.config.max_points
        self._pts = np.zeros((n, 3))
        self._count = 0
        self._next = 0
        self._last_ts = -np.inf
        self._rejected = np.zeros((self.config.rejected_keep, 3))
        self._n_rejected = 0

    @property
    def n_points(self) -> int:
        return self._count

    @property
    def world_points_m(self) -> F:
        """(N, 3) stored points in the world, oldest first."""
        if self._count < self.config.max_points:
            return self._pts[: self._count].copy()
        return np.roll(self._pts, -self._next, axis=0)

    @property
    def rejected_world_m(self) -> F:
        """Up to ``rejected_keep`` of the newest points rejected as outside the graspable space."""
        k = min(self._n_rejected, self.config.rejected_keep)
        return self._rejected[:k].copy()

    def graspable(self, points_hand_m: ArrayLike) -> NDArray[np.bool_]:
        """Which hand-frame points lie in the graspable space (rule 2)."""
        p = np.asarray(points_hand_m, dtype=np.float64)
        return _in_box(p, self.config.palmar_box_m) | _in_box(p, self.config.lateral_box_m)

    def readings_to_hand(self, distance_mm: ArrayLike, valid: ArrayLike, joints_rad: ArrayLike) -> tuple[F, NDArray[np.bool_]]:
        """Hand-frame points (N, 3) m of every sensor and which readings are usable."""
        d = np.asarray(distance_mm, dtype=np.float64)
        ok = np.asarray(valid, dtype=bool) & np.isfinite(d) & (d < self.config.max_range_mm) & (d >= 0)
        org, beam = self.hand.sensor_poses(joints_rad)
        pts = org[0] + np.where(ok, d, 0.0)[:, None] * 1e-3 * beam[0]
        return pts, ok

    def update(self, frame: ProximityFrame, pose: Pose, joints_rad: ArrayLike) -> MapUpdate:
        """Add the points of one frame.

        :param frame: the proximity readings, one per mount of :attr:`hand`.
        :param pose: the hand frame's pose in the world (m, quaternion xyzw).
        :param joints_rad: the joint angles when the frame was taken, rad.
        :raises ValueError: when the frame's size is not the hand's sensor count.
        """
        if len(frame) != self.hand.n_sensors:
            raise ConfigError(f"frame has {len(frame)} readings, the hand description {self.hand.n_sensors} sensors")
        if frame.timestamp <= self._last_ts:
            return MapUpdate(0, 0, 0, 0, True)
        self._last_ts = frame.timestamp
        pts_h, ok = self.readings_to_hand(frame.distance_mm, frame.valid, joints_rad)
        invalid = int(np.count_nonzero(~ok))
        inside = ok & self.graspable(pts_h)
        rot = matrix_from_quat(pose.orientation_xyzw)
        pos = np.asarray(pose.position_m, dtype=np.float64)
        world = pts_h @ rot.T + pos
        outside = ok & ~inside
        for p in world[outside]:
            if self.config.rejected_keep:
                self._rejected[self._n_rejected % self.config.rejected_keep] = p
            self._n_rejected += 1
        added = too_close = 0
        spacing2 = self.config.min_spacing_m ** 2
        for p in world[inside]:
            stored = self._pts[: self._count]
            if self._count and float(np.min(np.sum((stored - p) ** 2, axis=1))) < spacing2:
                too_close += 1
                continue
            self._pts[self._next] = p
            self._next = (self._next + 1) % self.config.max_points
            self._count = min(self._count + 1, self.config.max_points)
            added += 1
        return MapUpdate(added, too_close, int(np.count_nonzero(outside)), invalid, False)

    def floor_mask(self, world_m: F) -> tuple[NDArray[np.bool_], float]:
        """Rule 3 on world points: ``(is_floor, floor_height_m)`` (``nan`` when no floor)."""
        c = self.config
        if len(world_m) < c.floor_min_points:
            return np.zeros(len(world_m), dtype=bool), float("nan")
        z = world_m[:, 2]
        band = z < float(z.min()) + c.floor_band_m
        cand = world_m[band]
        if len(cand) < c.floor_min_points:
            return np.zeros(len(world_m), dtype=bool), float("nan")
        xy = cand[:, :2]
        extent = float(np.max(np.linalg.norm(xy - xy.mean(axis=0), axis=1))) * 2.0
        if extent < c.floor_min_extent_m:
            return np.zeros(len(world_m), dtype=bool), float("nan")
        evals, evecs = np.linalg.eigh(np.cov(cand.T))
        if abs(float(evecs[2, 0])) < 0.9:  # the flattest direction is not vertical: not a floor
            return np.zeros(len(world_m), dtype=bool), float("nan")
        height = float(np.median(cand[:, 2]))
        return np.asarray(z < height + c.floor_band_m), height

    def view(self, pose: Pose) -> CloudView:
        """The stored points split into object / floor / outside, in the hand frame of ``pose``."""
        world = self._pts[: self._count]
        rot = matrix_from_quat(pose.orientation_xyzw)
        pos = np.asarray(pose.position_m, dtype=np.float64)
        hand = (world - pos) @ rot
        floor, height = self.floor_mask(world)
        inside = self.graspable(hand)
        return CloudView(hand[inside & ~floor], hand[floor], hand[~inside & ~floor], height)
