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
3. **Floor**: a flat horizontal layer at the bottom of the cloud is the support surface.
   A sensor sees the nearest surface anywhere in its field-of-view cone, not only on its
   axis, so the point placed on the axis at the measured distance sits *above* a floor
   seen obliquely (by ``d (cos(theta - alpha) - cos(theta))`` for a beam ``theta`` off the
   downward vertical and a cone of half angle ``alpha``: up to ~20 mm at 100 mm). Each
   point therefore also keeps its *floor height*: the height of the lowest point of the
   cone's cap at the measured distance, ``o_z - d cos(max(theta - alpha, 0))``, which is
   exactly the floor's height when the floor made the reading (the nearest point of a
   plane in a cone lies on the ray closest to the plane's normal). The floor is the
   lowest layer ``floor_band_m`` thick of those heights holding at least
   ``floor_min_points`` points spread over ``floor_min_extent_m`` horizontally and flat
   (its thinnest direction vertical); every point whose floor height lies below the
   layer's top is labelled floor, not object.

Memory is bounded: at most ``max_points`` points, and when full the oldest is overwritten
(a ring buffer; the object's newest view matters most at grasp time). Each update costs
``O(max_points)`` whatever the trial's length. Invalid readings, readings at or beyond
``max_range_mm`` and a frame whose timestamp is not newer than the last one used (a
sample-and-hold repeat) add nothing.
"""

from __future__ import annotations

import math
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
    cone_half_angle_deg: float = Field(default=12.5, ge=0.0, lt=90.0,
                                       description="half the sensor's field-of-view cone (VL6180X: 25 deg full)")
    floor_min_points: int = Field(default=6, ge=3)
    floor_search_m: float = Field(default=0.04, gt=0.0, description="how far above the lowest floor height to look")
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


def _cov_rows(m: F) -> F:
    """``np.cov(m)`` for a real (3, n) array, n >= 2: the same operations on the same
    layouts (``numpy/lib/_function_base_impl.py``: a copy, the row means, the centred
    product with its transpose, scaled by ``1 / (n - 1)``) without its argument handling."""
    x = np.array(m, ndmin=2, dtype=np.float64)
    x -= x.mean(axis=1)[:, None]
    c = np.dot(x, x.T.conj())
    c *= np.true_divide(1, x.shape[1] - 1)
    return c


class _PoseCache:
    """The rotation of the last pose seen (a step reads one pose and uses it several times)."""

    def __init__(self) -> None:
        self._key: bytes = b""
        self._rot = np.eye(3)

    def rot(self, pose: Pose) -> F:
        q = np.asarray(pose.orientation_xyzw, dtype=np.float64)
        key = q.tobytes()
        if key != self._key:
            rot = matrix_from_quat(q)
            rot.setflags(write=False)  # shared by the map and the controller
            self._key, self._rot = key, rot
        return self._rot


class PointCloudMap:
    """The object's point cloud, built from proximity frames as the hand moves.

    :param hand: the hand and its sensor mounts (in the proximity array's channel order).
    :param config: the rules' parameters.
    """

    def __init__(self, hand: HandDescription, config: MapConfig | None = None) -> None:
        self.hand = hand
        self.config = config if config is not None else MapConfig()
        c = self.config
        self._boxes = [(np.asarray(b[0], dtype=np.float64), np.asarray(b[1], dtype=np.float64))
                       for b in (c.palmar_box_m, c.lateral_box_m)]
        # both boxes at once, (2, 3) corners: graspable() is one broadcast comparison
        self._box_lo = np.stack([b[0] for b in self._boxes])
        self._box_hi = np.stack([b[1] for b in self._boxes])
        self._box_list = [(tuple(b[0].tolist()), tuple(b[1].tolist())) for b in self._boxes]
        self._cone_half_rad = np.radians(c.cone_half_angle_deg)
        self._poses = _PoseCache()
        # the sensor rays of the last joint vector (a hand holding still repeats it)
        self._rays_key: bytes | None = None
        self.reset()

    def reset(self) -> None:
        """Forget every point (a new reach)."""
        n = self.config.max_points
        self._pts = np.zeros((n, 3))
        self._zfloor = np.zeros(n)
        self._sq = np.zeros(n)  # each stored point's squared norm, for the spacing test's bound
        self._count = 0
        self._next = 0
        self._last_ts = -np.inf
        self._rejected = np.zeros((self.config.rejected_keep, 3))
        self._n_rejected = 0
        self._version = 0  # bumped when a point is stored; the floor is recomputed only then
        self._floor_cache: tuple[int, NDArray[np.bool_], float] | None = None
        self._layer_cache: tuple[bytes, bool] | None = None  # the last floor layer's flatness verdict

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
    def floor_heights_m(self) -> F:
        """(N,) each stored point's floor height (rule 3), same order as :attr:`world_points_m`."""
        if self._count < self.config.max_points:
            return self._zfloor[: self._count].copy()
        return np.roll(self._zfloor, -self._next)

    @property
    def rejected_world_m(self) -> F:
        """Up to ``rejected_keep`` of the newest points rejected as outside the graspable space."""
        k = min(self._n_rejected, self.config.rejected_keep)
        return self._rejected[:k].copy()

    def rotation(self, pose: Pose) -> F:
        """``matrix_from_quat`` of the pose's orientation (hand to world; read-only, kept
        for the pose the map last saw, as a step asks for it several times)."""
        return self._poses.rot(pose)

    def graspable(self, points_hand_m: ArrayLike) -> NDArray[np.bool_]:
        """Which hand-frame points lie in the graspable space (rule 2)."""
        p = np.asarray(points_hand_m, dtype=np.float64)
        if p.ndim == 2 and p.shape[0] > 64 and p.shape[1] == 3:
            # many points (the stored cloud): the same comparisons column by column, as a
            # reduction over a length-3 axis is slow in numpy
            x, y, z = p[:, 0], p[:, 1], p[:, 2]
            out: NDArray[np.bool_] | None = None
            for (x0, y0, z0), (x1, y1, z1) in self._box_list:
                r = (x >= x0) & (x <= x1)
                r &= y >= y0
                r &= y <= y1
                r &= z >= z0
                r &= z <= z1
                out = r if out is None else (out | r)
            assert out is not None
            return out
        q = p[..., None, :]
        inside = (q >= self._box_lo) & (q <= self._box_hi)  # (..., box, axis)
        return np.asarray(np.logical_and.reduce(inside, axis=-1).any(axis=-1))

    def readings_to_hand(self, distance_mm: ArrayLike, valid: ArrayLike, joints_rad: ArrayLike) -> tuple[F, NDArray[np.bool_]]:
        """Hand-frame points (N, 3) m of every sensor and which readings are usable."""
        d = np.asarray(distance_mm, dtype=np.float64)
        # finite, below the range and not negative: ``d < max`` is False for nan and +inf,
        # ``d >= 0`` for -inf, so no isfinite pass is needed
        ok = np.asarray(valid, dtype=bool) & (d < self.config.max_range_mm) & (d >= 0)
        org, beam = self.sensor_rays(joints_rad)
        pts = org + np.where(ok, d, 0.0)[:, None] * 1e-3 * beam
        return pts, ok

    def sensor_rays(self, joints_rad: ArrayLike) -> tuple[F, F]:
        """Sensor origins (N, 3) m and unit beams (N, 3) in the hand frame for joints
        ``joints_rad`` (M,) rad: :meth:`HandDescription.sensor_poses`, computed again only
        when the joints differ from the previous call's (read-only arrays)."""
        q = np.asarray(joints_rad, dtype=np.float64)
        key = q.tobytes()
        if key != self._rays_key:  # forward kinematics only when the joints moved
            org, beam = self.hand.sensor_poses(q)
            org0, beam0 = org[0], beam[0]
            org0.setflags(write=False)
            beam0.setflags(write=False)
            self._last_rays = (org0, beam0)
            self._rays_key = key
        return self._last_rays

    def update(self, frame: ProximityFrame, pose: Pose, joints_rad: ArrayLike) -> MapUpdate:
        """Add the points of one frame.

        :param frame: the proximity readings, one per mount of :attr:`hand`.
        :param pose: the hand frame's pose in the world (m, quaternion xyzw).
        :param joints_rad: the joint angles when the frame was taken, rad.
        :raises ValueError: when the frame's size is not the hand's sensor count.
        """
        n_sensors = self.hand.n_sensors
        if len(frame) != n_sensors:
            raise ConfigError(f"frame has {len(frame)} readings, the hand description {n_sensors} sensors")
        if frame.timestamp <= self._last_ts:
            return MapUpdate(0, 0, 0, 0, True)
        self._last_ts = frame.timestamp
        d = np.asarray(frame.distance_mm, dtype=np.float64)
        pts_h, ok = self.readings_to_hand(d, frame.valid, joints_rad)
        n_ok = int(np.count_nonzero(ok))
        inside = ok & self.graspable(pts_h)
        n_in = int(np.count_nonzero(inside))
        n_out = n_ok - n_in
        keep = self.config.rejected_keep
        if not n_in and not (n_out and keep):  # nothing to store or to keep for the plot
            self._n_rejected += n_out
            return MapUpdate(0, 0, n_out, n_sensors - n_ok, False)
        rot = self._poses.rot(pose)
        pos = np.asarray(pose.position_m, dtype=np.float64)
        world = pts_h @ rot.T + pos
        if n_out and keep:
            rows = world[ok ^ inside]  # ok and not inside (inside is a subset of ok)
            start = self._n_rejected % keep
            if n_out <= keep - start:  # one contiguous run of the ring (the usual case)
                self._rejected[start:start + n_out] = rows
            else:
                slots = (self._n_rejected + np.arange(n_out)) % keep
                self._rejected[slots[-keep:]] = rows[-keep:]
        self._n_rejected += n_out
        added = too_close = 0
        if n_in:
            cand = world[inside]
            spacing2 = self.config.min_spacing_m ** 2
            near_l = self._near_stored(cand, spacing2).tolist()
            # the pair table is read only between candidates that are not near a stored
            # point (kept ones, and the one being tested): with at most one such candidate
            # it is never read (a hand lingering over a scanned surface)
            pair = (np.add.reduce((cand[:, None, :] - cand[None, :, :]) ** 2, axis=-1) < spacing2).tolist() \
                if n_in - sum(near_l) > 1 else []
            kept: list[int] = []
            for i, ni in enumerate(near_l):
                if ni:
                    too_close += 1
                    continue
                for j in kept:
                    if pair[i][j]:
                        too_close += 1
                        break
                else:
                    kept.append(i)
            if kept:
                # rule 3's floor height, only for a frame that stores points (most frames of
                # a closing hand store none); on every sensor, as the products and the
                # vectorised trigonometry give the same bits only on the same array shapes
                org, beam = self._last_rays
                up = rot[2]
                theta = np.arccos(np.minimum(np.maximum(-(beam @ up), -1.0), 1.0))  # beam @ up: world z of each beam
                phi = np.maximum(theta - self._cone_half_rad, 0.0)
                cand_zf = ((org @ up + pos[2]) - d * 1e-3 * np.cos(phi))[inside]
                self._store(cand[kept], cand_zf[kept])
                added = len(kept)
        return MapUpdate(added, too_close, n_out, n_sensors - n_ok, False)

    def _near_stored(self, cand: F, spacing2: float) -> NDArray[np.bool_]:
        """Per candidate: is a stored point closer than the spacing, i.e. exactly
        ``min_j sum((c - s_j) ** 2) < spacing2`` over the stored points.

        The (K, N) table of squared distances comes from one matrix product
        (``|c|^2 + |s|^2 - 2 c.s``), whose rounding error is far below ``tol``; only a
        candidate whose nearest distance lies within ``tol`` of the threshold is decided by
        the element-wise sum (the rare case), so the answer is that sum's.
        """
        n = self._count
        if not n:
            return np.zeros(len(cand), dtype=bool)
        stored = self._pts[:n]
        sq_s = self._sq[:n]
        sq_c = np.add.reduce(cand * cand, axis=1)
        approx = (sq_c[:, None] + sq_s[None, :]) - 2.0 * (cand @ stored.T)
        nearest = np.minimum.reduce(approx, axis=1)
        tol = 1e-9 * (1.0 + float(sq_c.max()) + float(sq_s.max()))
        near = nearest < spacing2 - tol
        unsure = (nearest < spacing2 + tol) ^ near  # not near, yet within tol of the threshold
        if unsure.any():
            rows = np.flatnonzero(unsure)
            exact = np.min(np.sum((cand[rows][:, None, :] - stored[None, :, :]) ** 2, axis=-1), axis=1) < spacing2
            near[rows] = exact
        return near

    def _store(self, pts: F, zfloor: F) -> None:
        """Write points (oldest first) into the ring buffer."""
        cap = self.config.max_points
        m = len(pts)
        if m > cap:  # only the newest cap of them survive, as one at a time would leave
            self._next = (self._next + m - cap) % cap
            self._count = cap
            pts, zfloor, m = pts[-cap:], zfloor[-cap:], cap
        start = self._next
        if start + m <= cap:  # one contiguous run of the ring (the usual case)
            slots: slice | NDArray[np.intp] = slice(start, start + m)
        else:
            slots = (start + np.arange(m)) % cap
        self._pts[slots] = pts
        self._zfloor[slots] = zfloor
        self._sq[slots] = np.add.reduce(pts * pts, axis=1)
        self._next = (self._next + m) % cap
        self._count = min(self._count + m, cap)
        self._version += 1

    def floor_mask(self, world_m: F, floor_heights_m: F | None = None) -> tuple[NDArray[np.bool_], float]:
        """Rule 3 on world points: ``(is_floor, floor_height_m)`` (``nan`` when no floor).

        :param floor_heights_m: each point's floor height (see the module docstring); the
            points' own heights when not given (points known to lie on their surfaces).
        """
        c = self.config
        none = np.zeros(len(world_m), dtype=bool), float("nan")
        if len(world_m) < c.floor_min_points:
            return none
        z = world_m[:, 2] if floor_heights_m is None else np.asarray(floor_heights_m, dtype=np.float64)
        zs = np.sort(z)
        # the lowest window floor_band_m tall that holds floor_min_points heights and at
        # least half as many as the densest window of the bottom floor_search_m; a few
        # stray low points (at most a quarter of the layer's count) may lie below it
        #
        # The window counts are needed only over the bottom floor_search_m (a prefix of the
        # sorted heights), unless no window there reaches floor_min_points: then the first
        # qualifying window may lie higher up and every count is taken, as before.
        n_low = int(np.count_nonzero(zs <= zs[0] + c.floor_search_m))
        counts_low = np.searchsorted(zs, zs[:n_low] + c.floor_band_m, side="right") - np.arange(n_low)
        densest = int(counts_low.max())
        need = max(c.floor_min_points, math.ceil(0.5 * densest))
        if densest >= need:
            first = int((counts_low >= need).argmax())
        else:  # none in the prefix: the counts of the windows above it, the same comparisons
            above = np.searchsorted(zs, zs[n_low:] + c.floor_band_m, side="right") - np.arange(n_low, len(zs))
            full = (above >= need).nonzero()[0]
            if full.size == 0:
                return none
            first = n_low + int(full[0])
        lo = float(zs[first])
        top = lo + c.floor_band_m
        band = (z >= lo) & (z <= top)
        # the band in sorted order is zs[i0:i1] (counts, not a scan of z)
        i0 = int(np.searchsorted(zs, lo, side="left"))
        i1 = int(np.searchsorted(zs, top, side="right"))
        if i0 > 0.25 * (i1 - i0):
            return none  # much of the cloud lies below the layer: a band around an object, not its support
        xy_band = world_m[band, :2]
        cand = np.empty((len(xy_band), 3))  # np.column_stack([world_m[band, :2], z[band]])
        cand[:, :2] = xy_band
        cand[:, 2] = z[band]
        key = cand.tobytes()
        cached = self._layer_cache
        if cached is not None and cached[0] == key:  # the same layer as last time: the same verdict
            flat = cached[1]
        else:
            xy = cand[:, :2]
            dxy = xy - xy.mean(axis=0)
            # np.linalg.norm(., axis=1) of real rows is sqrt(add.reduce(x * x, axis=1))
            extent = float(np.sqrt(np.add.reduce(dxy * dxy, axis=1)).max()) * 2.0
            flat = extent >= c.floor_min_extent_m
            if flat:
                evals, evecs = np.linalg.eigh(_cov_rows(cand.T))
                flat = abs(float(evecs[2, 0])) >= 0.9  # else the flattest direction is not vertical: not a floor
            self._layer_cache = (key, flat)
        if not flat:
            return none
        m = i1 - i0  # np.median of the band: the middle one, or the mean of the middle two
        if not math.isfinite(float(zs[i1 - 1])):
            height = float(np.median(cand[:, 2]))
        elif m % 2:
            height = float(zs[i0 + m // 2])
        else:
            height = (float(zs[i0 + m // 2 - 1]) + float(zs[i0 + m // 2])) / 2
        return np.asarray(z <= top), height

    def _split(self, pose: Pose) -> tuple[F, NDArray[np.bool_], NDArray[np.bool_], float]:
        """The stored points in the hand frame of ``pose``, which are floor, which are in
        the graspable space, and the floor height (what :meth:`view` splits)."""
        world = self._pts[: self._count]
        rot = self._poses.rot(pose)
        pos = np.asarray(pose.position_m, dtype=np.float64)
        hand = (world - pos) @ rot
        cached = self._floor_cache
        if cached is None or cached[0] != self._version:  # the floor is in the world: unchanged without new points
            cached = (self._version, *self.floor_mask(world, self._zfloor[: self._count]))
            self._floor_cache = cached
        _, floor, height = cached
        return hand, floor, self.graspable(hand), height

    def object_points(self, pose: Pose) -> F:
        """``view(pose).object_hand_m`` alone: the target points in the hand frame of ``pose``, m."""
        hand, floor, inside, _ = self._split(pose)
        return hand[inside > floor]  # inside and not floor

    def view(self, pose: Pose) -> CloudView:
        """The stored points split into object / floor / outside, in the hand frame of ``pose``."""
        hand, floor, inside, height = self._split(pose)
        return CloudView(hand[inside & ~floor], hand[floor], hand[~inside & ~floor], height)
