"""Straightforward references for the P2GI decision: the baseline of ``bench p2gi`` and the
oracle of the exactness tests (``tests/p2gi/test_speed_exact.py``).

This is P2GI's decision code as it was before its speed work (main at 38abe63), copied here
so that the library can change under it: the point-cloud map's update and view
(:class:`ReferencePointCloudMap`), the finger planner's plan and the plan's joints
(:class:`ReferencePlanner`, :func:`reference_joints_at`), the perceptrons' forward pass
(:func:`reference_predict_proba`, :func:`reference_predict`) and the controller's step
(:class:`ReferenceController`, a :class:`~handctl.p2gi.P2GIController` whose parts are
these). Since the support rule (merge of p2giacc) the reference also keeps main's
:func:`reference_object_mask` and its tracker's measurement handling
(:class:`ReferenceTracker`: the same filterpy ``KalmanFilter`` calls, fed as main fed
them), and its map computes forward kinematics on every update as main did (a one-row
batch, which the kinematics' memo of the last single joint vector does not serve).
The library must give the same records bit for bit.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import ConfigError
from ...hands import GraspPosture, HandDescription
from ...hands.frames import matrix_from_quat
from ...p2gi import FingerPlanner, P2GIController, StepRecord
from ...p2gi.features import posture_features, shape_features
from ...p2gi.mapping import CloudView, MapConfig, MapUpdate, _PoseCache
from ...p2gi.mlp import MLP
from ...p2gi.planning import GraspPlan
from ...p2gi.rod import BALL as _BALL
from ...p2gi.rod import rod_of
from ...p2gi.segment import _DEFAULT as _DEFAULT_RULE
from ...p2gi.segment import SupportRule
from ...p2gi.tracking import ObjectTracker
from ...types import Pose, ProximityFrame

__all__ = ["ReferencePointCloudMap", "ReferencePlanner", "ReferenceController", "ReferenceTracker",
           "reference_joints_at", "reference_predict_proba", "reference_predict", "reference_object_mask"]

F = NDArray[np.float64]


def _in_box(p: F, lo: F, hi: F) -> NDArray[np.bool_]:
    return np.asarray(np.all((p >= lo) & (p <= hi), axis=-1))


class ReferencePointCloudMap:
    """Main's :class:`~handctl.p2gi.PointCloudMap` (same constructor and methods)."""

    def __init__(self, hand: HandDescription, config: MapConfig | None = None) -> None:
        self.hand = hand
        self.config = config if config is not None else MapConfig()
        c = self.config
        self._boxes = [(np.asarray(b[0], dtype=np.float64), np.asarray(b[1], dtype=np.float64))
                       for b in (c.palmar_box_m, c.lateral_box_m)]
        self._poses = _PoseCache()
        self.reset()

    def reset(self) -> None:
        n = self.config.max_points
        self._pts = np.zeros((n, 3))
        self._zfloor = np.zeros(n)
        self._count = 0
        self._next = 0
        self._last_ts = -np.inf
        self._rejected = np.zeros((self.config.rejected_keep, 3))
        self._n_rejected = 0
        self._version = 0  # bumped when a point is stored; the floor is recomputed only then
        self._floor_cache: tuple[int, NDArray[np.bool_], float] | None = None

    @property
    def n_points(self) -> int:
        return self._count

    @property
    def world_points_m(self) -> F:
        if self._count < self.config.max_points:
            return self._pts[: self._count].copy()
        return np.roll(self._pts, -self._next, axis=0)

    @property
    def floor_heights_m(self) -> F:
        if self._count < self.config.max_points:
            return self._zfloor[: self._count].copy()
        return np.roll(self._zfloor, -self._next)

    @property
    def rejected_world_m(self) -> F:
        k = min(self._n_rejected, self.config.rejected_keep)
        return self._rejected[:k].copy()

    def graspable(self, points_hand_m: ArrayLike) -> NDArray[np.bool_]:
        p = np.asarray(points_hand_m, dtype=np.float64)
        (lo0, hi0), (lo1, hi1) = self._boxes
        return _in_box(p, lo0, hi0) | _in_box(p, lo1, hi1)

    def readings_to_hand(self, distance_mm: ArrayLike, valid: ArrayLike, joints_rad: ArrayLike) -> tuple[F, NDArray[np.bool_]]:
        d = np.asarray(distance_mm, dtype=np.float64)
        ok = np.asarray(valid, dtype=bool) & np.isfinite(d) & (d < self.config.max_range_mm) & (d >= 0)
        # a one-row batch: forward kinematics every call, as main computed it
        org, beam = self.hand.sensor_poses(np.asarray(joints_rad, dtype=np.float64)[None, :])
        self._last_rays = (org[0], beam[0])
        pts = org[0] + np.where(ok, d, 0.0)[:, None] * 1e-3 * beam[0]
        return pts, ok

    def sensor_rays(self, joints_rad: ArrayLike) -> tuple[F, F]:
        # what the trial's label code computed before (forward kinematics every call)
        org, beam = self.hand.sensor_poses(np.asarray(joints_rad, dtype=np.float64)[None, :])
        return org[0], beam[0]

    def update(self, frame: ProximityFrame, pose: Pose, joints_rad: ArrayLike) -> MapUpdate:
        if len(frame) != self.hand.n_sensors:
            raise ConfigError(f"frame has {len(frame)} readings, the hand description {self.hand.n_sensors} sensors")
        if frame.timestamp <= self._last_ts:
            return MapUpdate(0, 0, 0, 0, True)
        self._last_ts = frame.timestamp
        pts_h, ok = self.readings_to_hand(frame.distance_mm, frame.valid, joints_rad)
        invalid = int(np.count_nonzero(~ok))
        inside = ok & self.graspable(pts_h)
        rot = self._poses.rot(pose)
        pos = np.asarray(pose.position_m, dtype=np.float64)
        world = pts_h @ rot.T + pos
        org, beam = self._last_rays
        beam_z = beam @ rot[2]  # world z of each beam
        theta = np.arccos(np.clip(-beam_z, -1.0, 1.0))
        phi = np.maximum(theta - np.radians(self.config.cone_half_angle_deg), 0.0)
        zfloor = (org @ rot[2] + pos[2]) - np.asarray(frame.distance_mm, dtype=np.float64) * 1e-3 * np.cos(phi)
        outside = ok & ~inside
        n_out = int(np.count_nonzero(outside))
        keep = self.config.rejected_keep
        if n_out and keep:
            slots = (self._n_rejected + np.arange(n_out)) % keep
            self._rejected[slots[-keep:]] = world[outside][-keep:]
        self._n_rejected += n_out
        added = too_close = 0
        spacing2 = self.config.min_spacing_m ** 2
        cand, cand_zf = world[inside], zfloor[inside]
        if len(cand):
            # one (K, N) distance table against the stored points, then the few candidates
            # of this frame against each other: O(K N) numpy work, no per-point scan
            stored = self._pts[: self._count]
            near = (np.min(np.sum((cand[:, None, :] - stored[None, :, :]) ** 2, axis=-1), axis=1) < spacing2
                    if self._count else np.zeros(len(cand), dtype=bool))
            pair = (np.sum((cand[:, None, :] - cand[None, :, :]) ** 2, axis=-1) < spacing2).tolist()
            kept: list[int] = []
            for i, (ni, row) in enumerate(zip(near.tolist(), pair, strict=True)):
                if ni or any(row[j] for j in kept):
                    too_close += 1
                    continue
                kept.append(i)
            for i in kept:
                self._pts[self._next] = cand[i]
                self._zfloor[self._next] = cand_zf[i]
                self._next = (self._next + 1) % self.config.max_points
                self._count = min(self._count + 1, self.config.max_points)
                added += 1
            if kept:
                self._version += 1
        return MapUpdate(added, too_close, n_out, invalid, False)

    def floor_mask(self, world_m: F, floor_heights_m: F | None = None) -> tuple[NDArray[np.bool_], float]:
        c = self.config
        none = np.zeros(len(world_m), dtype=bool), float("nan")
        if len(world_m) < c.floor_min_points:
            return none
        z = world_m[:, 2] if floor_heights_m is None else np.asarray(floor_heights_m, dtype=np.float64)
        zs = np.sort(z)
        # the lowest window floor_band_m tall that holds floor_min_points heights and at
        # least half as many as the densest window of the bottom floor_search_m; a few
        # stray low points (at most a quarter of the layer's count) may lie below it
        counts = np.searchsorted(zs, zs + c.floor_band_m, side="right") - np.arange(len(zs))
        low = zs <= zs[0] + c.floor_search_m
        need = max(c.floor_min_points, int(np.ceil(0.5 * int(counts[low].max()))))
        full = np.flatnonzero(counts >= need)
        if full.size == 0:
            return none
        lo = float(zs[full[0]])
        band = (z >= lo) & (z <= lo + c.floor_band_m)
        if np.count_nonzero(z < lo) > 0.25 * np.count_nonzero(band):
            return none  # much of the cloud lies below the layer: a band around an object, not its support
        cand = np.column_stack([world_m[band, :2], z[band]])
        xy = cand[:, :2]
        extent = float(np.max(np.linalg.norm(xy - xy.mean(axis=0), axis=1))) * 2.0
        if extent < c.floor_min_extent_m:
            return none
        evals, evecs = np.linalg.eigh(np.cov(cand.T))
        if abs(float(evecs[2, 0])) < 0.9:  # the flattest direction is not vertical: not a floor
            return none
        height = float(np.median(cand[:, 2]))
        return np.asarray(z <= lo + c.floor_band_m), height

    def view(self, pose: Pose) -> CloudView:
        world = self._pts[: self._count]
        rot = self._poses.rot(pose)
        pos = np.asarray(pose.position_m, dtype=np.float64)
        hand = (world - pos) @ rot
        cached = self._floor_cache
        if cached is None or cached[0] != self._version:  # the floor is in the world: unchanged without new points
            cached = (self._version, *self.floor_mask(world, self._zfloor[: self._count]))
            self._floor_cache = cached
        _, floor, height = cached
        inside = self.graspable(hand)
        return CloudView(hand[inside & ~floor], hand[floor], hand[~inside & ~floor], height)


class ReferencePlanner(FingerPlanner):
    """:class:`~handctl.p2gi.FingerPlanner` with main's ``plan``."""

    def plan(self, posture: GraspPosture | str, centre_hand_m: ArrayLike, size_m: float,
             axis_hand: ArrayLike | None = None, half_length_m: float = math.inf,
             plane_axis_hand: ArrayLike | None = None, plane_half_m: float = math.inf) -> GraspPlan:
        p = GraspPosture(posture)
        probes = self._probes[p]
        c = np.asarray(centre_hand_m, dtype=np.float64)
        rel = probes - c
        if axis_hand is not None:
            a = np.asarray(axis_hand, dtype=np.float64)
            a = a / (np.linalg.norm(a) or 1.0)
            rel = rel - np.clip(rel @ a, -half_length_m, half_length_m)[..., None] * a
            if plane_axis_hand is not None:
                b = np.asarray(plane_axis_hand, dtype=np.float64)
                b = b / (np.linalg.norm(b) or 1.0)
                rel = rel - np.clip(rel @ b, -plane_half_m, plane_half_m)[..., None] * b
        clearance = np.linalg.norm(rel, axis=-1) - 0.5 * max(float(size_m), 0.0) - self._radii  # (K, 4, P)
        gap = clearance.min(axis=-1)  # (K, 4) per finger
        touching = gap <= 0.0
        k_hit = np.where(touching.any(axis=0), touching.argmax(axis=0), -1)  # (4,)
        lo, hi = self._paths[p]
        closure = np.ones(4)
        contacts = np.full((4, 3), np.nan)
        c_open = np.zeros(4)
        for f in range(4):
            k = int(k_hit[f])
            if k < 0:  # never reaches the object: open widest, close fully (out of the way)
                continue
            j = int(np.argmin(clearance[k, f]))
            if k == 0:
                ck, w = 0.0, 1.0
            else:  # linear interpolation of the touching instant between samples
                g0, g1 = gap[k - 1, f], gap[k, f]
                w = float(g0 / (g0 - g1))
                ck = float(self._c[k - 1] + (self._c[k] - self._c[k - 1]) * w)
            closure[f] = ck
            # the touching probe's direction from the centre (or axis), interpolated to the
            # touching instant; the contact is where that direction meets the surface
            r = rel[k, f, j] if k == 0 else rel[k - 1, f, j] + w * (rel[k, f, j] - rel[k - 1, f, j])
            foot = probes[k, f, j] - rel[k, f, j]  # the centre, or the axis point of the probe
            contacts[f] = foot + r / (np.linalg.norm(r) or 1.0) * 0.5 * max(float(size_m), 0.0)
            free = np.flatnonzero(gap[: k + 1, f] >= self.aperture_margin_m)
            c_open[f] = float(self._c[free[-1]]) if free.size else 0.0
        deep = gap <= -self.press_depth_m  # (K, 4)
        c_deep = np.where(deep.any(axis=0), self._c[deep.argmax(axis=0)], 1.0)
        c_target = np.minimum(np.maximum(closure + self.squeeze, c_deep), 1.0)
        c_target = np.where(k_hit < 0, 1.0, c_target)
        c4o = np.repeat(c_open, 4)
        c4t = np.repeat(c_target, 4)
        box_lo, box_hi = np.minimum(lo, hi), np.maximum(lo, hi)
        q_open = np.clip(lo + c4o * (hi - lo), box_lo, box_hi)
        q_target = np.clip(lo + c4t * (hi - lo), box_lo, box_hi)
        return GraspPlan(p, q_open, q_target, contacts, closure)


def reference_joints_at(plan: GraspPlan, phase: float) -> F:
    """Main's ``GraspPlan.joints_at``."""
    s = float(np.clip(phase, 0.0, 1.0))
    q = plan.q_open + s * (plan.q_target - plan.q_open)
    return np.asarray(np.clip(q, np.minimum(plan.q_open, plan.q_target), np.maximum(plan.q_open, plan.q_target)))


def _reference_forward(model: MLP, x: F) -> F:
    h = (x - model._x_mean) / model._x_scale
    last = len(model.weights) - 1
    for i, (w, b) in enumerate(zip(model.weights, model.biases, strict=True)):
        h = h @ w + b
        if i < last:
            np.maximum(h, 0.0, out=h)
    return h


def reference_predict_proba(model: MLP, x: ArrayLike) -> F:
    """Main's ``MLP.predict_proba``."""
    z = _reference_forward(model, np.atleast_2d(np.asarray(x, dtype=np.float64)))
    z = z - z.max(axis=1, keepdims=True)
    e = np.exp(z)
    return np.asarray(e / e.sum(axis=1, keepdims=True))


def reference_predict(model: MLP, x: ArrayLike) -> F:
    """Main's ``MLP.predict``."""
    z = _reference_forward(model, np.atleast_2d(np.asarray(x, dtype=np.float64)))
    assert model._y_mean is not None and model._y_scale is not None
    return np.asarray(z * model._y_scale + model._y_mean)


def reference_object_mask(points_hand_m: ArrayLike, up_hand: ArrayLike,
                          rule: SupportRule | None = None) -> NDArray[np.bool_]:
    """Main's ``handctl.p2gi.segment.object_mask`` (the support rule)."""
    r = rule if rule is not None else _DEFAULT_RULE
    p = np.asarray(points_hand_m, dtype=np.float64)
    up = np.asarray(up_hand, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or up.shape != (3,):
        raise ConfigError(f"object_mask: points must be (K, 3) and up (3,), got {p.shape} and {up.shape}")
    norm = float(np.sqrt(up @ up))
    if not (np.isfinite(norm) and abs(norm - 1.0) < 1e-3):
        raise ConfigError(f"object_mask: up_hand must be a unit vector, its length is {norm:.6g}")
    up = up / norm
    k = len(p)
    if not r.enabled or k < 2:
        return np.ones(k, dtype=bool)
    h = p @ up
    order = np.argsort(h, kind="stable")
    hs = h[order]
    breaks = np.flatnonzero(np.diff(hs) > r.gap_m)
    if breaks.size == 0:
        return np.ones(k, dtype=bool)
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks + 1, [k]])
    big = np.flatnonzero(ends - starts >= r.min_points)
    piece = int(big[-1]) if big.size else len(starts) - 1
    mask = np.zeros(k, dtype=bool)
    mask[order[starts[piece]:ends[piece]]] = True
    return mask


class ReferenceTracker(ObjectTracker):
    """:class:`~handctl.p2gi.tracking.ObjectTracker` with main's ``update``: the same
    filterpy ``predict`` / ``update`` calls, the measurement built with ``np.append`` and
    the process noise from ``np.eye`` on every call."""

    def update(self, t: float, centre_world_m: ArrayLike, size_m: float) -> tuple[F, float]:
        z = np.append(np.asarray(centre_world_m, dtype=np.float64), float(size_m))
        kf = self._kf
        if self._t is None:
            kf.x = z.reshape(4, 1).copy()
        else:
            dt = max(t - self._t, 0.0)
            kf.Q = np.eye(4) * self.process_sd ** 2 * dt
            kf.predict()
            kf.update(z.reshape(4, 1))
        self._t = t
        return self.centre_m, self.size_m


class _ReferenceJointOutput:
    def __init__(self, hand: Any) -> None:
        self.hand = hand

    def command(self, plan: GraspPlan, phase: float, state: Any) -> None:
        self.hand.set_joint_positions(reference_joints_at(plan, phase))


class ReferenceController(P2GIController):
    """:class:`~handctl.p2gi.P2GIController` with main's map, planner, tracker, decoders'
    forward pass and step (same constructor)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.map = ReferencePointCloudMap(self.description, self.map.config)  # type: ignore[assignment]
        self.planner = ReferencePlanner(self.description)
        tr = self.tracker
        self.tracker = ReferenceTracker(tr.measurement_sd_m, process_sd_m_per_sqrt_s=tr.process_sd,
                                        initial_sd_m=tr.initial_sd)
        if hasattr(self.output, "hand") and type(self.output).__name__ == "JointPositionOutput":
            self.output = _ReferenceJointOutput(self.output.hand)  # type: ignore[assignment]

    def step(self) -> StepRecord:
        """One decision and command (see the module docstring)."""
        t = self.clock.now()
        frame = self.proximity.read()
        pose = self.pose.read()
        self.last_pose = pose
        state = self.hand.read()
        q = state.joint_angles_rad if state.joint_angles_rad is not None else self._joints_fallback
        t0 = self.timer() if self.timer is not None else 0.0
        self.map.update(frame, pose, q)
        view = self.map.view(pose)
        rot = matrix_from_quat(pose.orientation_xyzw)
        pts = view.object_hand_m[reference_object_mask(view.object_hand_m, rot[2], self.support_rule)]
        pin = posture_features(pts, frame.distance_mm, self.phase, self.map.config.max_range_mm)
        sin = shape_features(pin, q)
        if self.decoders.posture is not None:
            probs = reference_predict_proba(self.decoders.posture, pin)[0]
        else:
            probs = np.full(3, np.nan)
        posture, ready = self.decision.decide(probs, len(pts), self.assigned)  # decision.py
        cloud_c = pin[:3] * 1e-3
        have_cloud = len(pts) >= self.min_points
        if self.decoders.shape is not None:
            est = reference_predict(self.decoders.shape, sin)[0]
            size_m, offset = max(float(est[0]) * 1e-3, 0.0), est[1:4] * 1e-3
        else:
            size_m, offset = self.default_size_m, np.zeros(3)
        pos = np.asarray(pose.position_m, dtype=np.float64)
        if have_cloud:
            centre_w, size_tracked = self.tracker.update(t, rot @ (cloud_c + offset) + pos, size_m)
        elif self.tracker.initialised:
            centre_w, size_tracked = self.tracker.centre_m, self.tracker.size_m
        else:  # nothing seen yet: an object just beyond the palm, for a plan to exist
            centre_w, size_tracked = rot @ np.array([0.06, 0.0, 0.06]) + pos, self.default_size_m
        centre_h = rot.T @ (centre_w - pos)
        axis, half, axis2, half2 = rod_of(pts, pin, size_tracked) if have_cloud else _BALL
        plan = self.planner.plan(posture, centre_h, size_tracked, axis, half, axis2, half2)
        latency = (self.timer() - t0) if self.timer is not None else float("nan")
        closing = self.trigger.closing()
        gain = self.decision.gain(self.ramp, posture, ready)
        dt = self.period_s if self._last_t is None else max(t - self._last_t, 0.0)
        self._last_t = t
        before = self.phase
        if closing:
            self.phase = min(1.0, self.phase + self.close_rate_per_s * gain * dt)
        else:
            self.phase = max(0.0, self.phase - self.open_rate_per_s * dt)
        self.output.command(plan, self.phase, state)
        rec = StepRecord(t=t, n_points=len(pts), posture=posture, probabilities=probs,
                         size_m=size_tracked, offset_hand_m=np.asarray(offset), centre_hand_m=centre_h,
                         cloud_centre_hand_m=cloud_c, phase=self.phase, moving=self.phase != before,
                         closing=closing, ramp_gain=gain, plan=plan, posture_input=pin, shape_input=sin,
                         latency_s=latency)
        if self.keep_records:
            self.records.append(rec)
        return rec
