"""The P2GI loop: map, decide, plan, and let the user's EMG move the fingers along the plan.

:class:`P2GIController` runs on any ``Hand`` + ``ProximityArray`` + ``PoseTracker`` +
``EMGChannel``. Each :meth:`~P2GIController.step` (40 Hz in seed 000; the caller paces it,
a simulation by advancing its clock, a real loop by sleeping):

1. reads the newest proximity frame, the hand pose and the joint angles, and updates the
   :class:`~handctl.p2gi.mapping.PointCloudMap`;
2. builds the posture input (cloud centre, principal axes, distances, grasp phase) and the
   shape input (those plus the joint angles), and runs both decoders;
3. tracks the object centre and size with the Kalman filter and plans the fingers for the
   decided posture;
4. reads the EMG: while the envelope is above the close threshold (hysteresis trigger of
   ``handctl.triggers``) the grasp phase rises at ``close_rate_per_s`` times the
   decision-based velocity ramp, otherwise it falls at ``open_rate_per_s``; the hand is
   commanded to the plan at that phase;
5. appends a :class:`StepRecord` (decision, probabilities, estimates, plan, phase) to
   :attr:`~P2GIController.records`.

Only decisions taken while the fingers move count toward accuracy (seed 000, section
III-B): a record says whether the phase changed in its step (``moving``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..clock import Clock
from ..errors import ConfigError, DeviceStateError
from ..hands import GraspPosture, HandDescription, allegro_p2gi
from ..interfaces import EMGChannel, Hand, PoseTracker, ProximityArray
from ..triggers.envelope import EnvelopeDetector, HysteresisTrigger, TriggerState
from ..types import Pose
from .decision import PostureDecision
from .features import FeatureSchema, posture_features, shape_features
from .mapping import MapConfig, PointCloudMap
from .mlp import MLP
from .output import output_for
from .planning import FingerPlanner, GraspPlan, VelocityRamp
from .rod import BALL, rod_of
from .segment import SupportRule, object_rows
from .tracking import ObjectTracker

__all__ = ["P2GIController", "StepRecord", "EMGCloseOpen", "Decoders"]

F = NDArray[np.float64]


@dataclass(frozen=True)
class Decoders:
    """The posture classifier and the shape estimator (either may be ``None``: a missing
    posture decoder needs ``assigned`` decisions, a missing shape estimator uses the raw
    cloud centre and a ``default_size_m``)."""

    posture: MLP | None
    shape: MLP | None


@dataclass(frozen=True, eq=False)
class StepRecord:
    """What one controller step saw, decided and did (hand frame, m; phase 0..1).

    :ivar moving: the grasp phase changed in this step (the fingers moved).
    :ivar latency_s: decision time (map update to plan), when a timer was given, else nan.
    """

    t: float
    n_points: int
    posture: GraspPosture
    probabilities: F
    size_m: float
    offset_hand_m: F
    centre_hand_m: F
    cloud_centre_hand_m: F
    phase: float
    moving: bool
    closing: bool
    ramp_gain: float
    plan: GraspPlan
    posture_input: F
    shape_input: F
    latency_s: float


class EMGCloseOpen:
    """Close / open from one EMG channel: linear envelope and a hysteresis trigger.

    :param emg: an open EMG channel; :param channel: which of its channels.
    :param on_v: and ``off_v``: thresholds, V (set them or call :meth:`calibrate`).
    """

    def __init__(self, emg: EMGChannel, *, channel: int = 0, on_v: float | None = None, off_v: float | None = None,
                 cutoff_hz: float = 4.0) -> None:
        self.emg = emg
        self.channel = int(channel)
        self._env = EnvelopeDetector(emg.info.sample_rate_hz or 1000.0, cutoff_hz)
        self._trig = HysteresisTrigger(on_v, off_v) if on_v is not None and off_v is not None else None
        self.envelope_v = 0.0

    def calibrate(self, rest_s: float = 0.5, on_factor: float = 8.0, off_factor: float = 4.0) -> float:
        """Set the thresholds from ``rest_s`` of resting EMG; returns the resting envelope, V."""
        got, env = 0.0, []
        while got < rest_s:
            chunk = self.emg.read(timeout=max(1.0, rest_s))
            env.append(self._env.process(chunk)[:, self.channel])
            got += chunk.duration_s
        e = np.concatenate(env)
        rest = max(float(np.percentile(e[len(e) // 2:], 95)), 1e-12)
        self._trig = HysteresisTrigger(rest * on_factor, rest * off_factor)
        return rest

    def closing(self) -> bool:
        """Process the EMG that arrived; True while the user contracts (close)."""
        if self._trig is None:
            raise DeviceStateError("EMGCloseOpen: call calibrate() or give on_v and off_v first")
        chunk = self.emg.poll()  # (no exception for the ticks with no new packet)
        if chunk is None:
            return self._trig.state is TriggerState.HIGH
        env = self._env.process(chunk)[:, self.channel]
        self._trig.update(env, chunk.sample_times())
        self.envelope_v = float(env[-1]) if env.size else self.envelope_v
        return self._trig.state is TriggerState.HIGH


class _LastOutput:
    """One decoder's output for the last input vector it was given, reused (as a copy)
    when the next step's input is the same bytes: the forward pass is a deterministic
    function of the input and the weights, so this is the value it would compute again.
    In the closed-loop trials ~40 % of the posture inputs and ~27 % of the shape inputs
    repeat the previous step's (no cloud yet: zero centre and axes, every distance at the
    range limit; the phase unchanged). A decoder's weights must not be changed in place
    while a controller uses it (fine-tuning makes a new :class:`MLP`).

    :param method: ``"predict_proba"`` or ``"predict"``.
    """

    def __init__(self, method: str) -> None:
        self.method = method
        self._model: MLP | None = None
        self._key = b""
        self._out: F = np.empty(0)

    def get(self, model: MLP, x: F) -> F:
        """``getattr(model, method)(x)[0]`` for one input vector ``x`` (float64)."""
        key = x.tobytes()
        if model is not self._model or key != self._key:
            self._out = getattr(model, self.method)(x)[0]
            self._model, self._key = model, key
        return self._out.copy()


class P2GIController:
    """The 40 Hz P2GI loop on the interfaces.

    :param hand: an open, enabled hand (JOINT_POSITION or DIGIT_VELOCITY).
    :param proximity: sensors in the order of ``description.mounts``.
    :param pose: tracker of the hand frame in the world.
    :param trigger: the user's close / open command (:class:`EMGCloseOpen`).
    :param decoders: the trained decoders (:func:`handctl.p2gi.load_baseline`).
    :param description: the hand and its sensors (the Allegro with seed 000's 16 by default).
    :param rate_hz: decision rate, Hz (the caller paces :meth:`step`).
    :param assigned: a fixed posture decision (the staged protocol's first stage), or None.
    :param close_rate_per_s: grasp phase speed while closing at full ramp, 1/s.
    :param open_rate_per_s: grasp phase speed while opening, 1/s.
    :param timer: a monotonic clock in s to measure decision latency (e.g.
        ``time.perf_counter``; library code never reads the wall clock itself).
    :param support_rule: which part of the cloud is the object (:mod:`handctl.p2gi.segment`);
        ``SupportRule(enabled=False)`` keeps the whole cloud.
    """

    def __init__(self, hand: Hand, proximity: ProximityArray, pose: PoseTracker, trigger: EMGCloseOpen, *,
                 decoders: Decoders, clock: Clock, description: HandDescription | None = None,
                 rate_hz: float = 40.0, assigned: GraspPosture | str | None = None,
                 map_config: MapConfig | None = None, close_rate_per_s: float = 2.0, open_rate_per_s: float = 2.0,
                 ramp_decisions: int = 8, default_size_m: float = 0.05, min_points: int = 3,
                 timer: Callable[[], float] | None = None, keep_records: bool = True,
                 support_rule: SupportRule | None = None, decision: PostureDecision | None = None) -> None:
        if rate_hz <= 0:
            raise ConfigError(f"rate_hz must be > 0, got {rate_hz}")
        self.hand, self.proximity, self.pose, self.trigger = hand, proximity, pose, trigger
        self.clock = clock
        self.description = description if description is not None else allegro_p2gi()
        d = self.description
        self.posture_schema = FeatureSchema.for_hand("posture", tuple(m.name for m in d.mounts),
                                                     d.kinematics.joint_names)
        self.shape_schema = FeatureSchema.for_hand("shape", tuple(m.name for m in d.mounts), d.kinematics.joint_names)
        if decoders.posture is not None:
            decoders.posture.check_schema(self.posture_schema, source="posture decoder")
        if decoders.shape is not None:
            decoders.shape.check_schema(self.shape_schema, source="shape estimator")
        if decoders.posture is None and assigned is None:
            raise ConfigError("without a posture decoder give an assigned posture")
        self.decoders = decoders
        self.period_s = 1.0 / rate_hz
        self.assigned = GraspPosture(assigned) if assigned is not None else None
        self.map = PointCloudMap(d, map_config)
        self.support_rule = support_rule if support_rule is not None else SupportRule()  # see segment.py
        self.planner = FingerPlanner(d)
        self.ramp = VelocityRamp(ramp_decisions)
        self.decision = decision if decision is not None else PostureDecision(min_points)  # see decision.py
        sd = (0.004, 0.004, 0.004, 0.006)
        if decoders.shape is not None and decoders.shape.meta.residual_sd:
            r = np.asarray(decoders.shape.meta.residual_sd) * 1e-3
            sd = (max(r[1], 1e-3), max(r[2], 1e-3), max(r[3], 1e-3), max(r[0], 1e-3))
        self.tracker = ObjectTracker(sd)
        self.output = output_for(hand)
        self.close_rate_per_s, self.open_rate_per_s = float(close_rate_per_s), float(open_rate_per_s)
        self.default_size_m = float(default_size_m)
        self.min_points = int(min_points)
        self.timer = timer
        self.keep_records = keep_records
        self.records: list[StepRecord] = []
        #: the hand pose of the latest step (to look at the map from it)
        self.last_pose: Pose | None = None
        self.phase = 0.0
        self._last_t: float | None = None
        self._joints_fallback = self.planner.path(GraspPosture.POWER)[0]
        self._posture_memo = _LastOutput("predict_proba")
        self._shape_memo = _LastOutput("predict")

    def reset(self) -> None:
        """Start a new reach: forget the map, the tracked object and the records; phase 0."""
        self.map.reset()
        self.tracker.reset()
        self.ramp.reset()
        self.decision.reset()
        self.records = []
        self.phase = 0.0
        self._last_t = None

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
        cloud = self.map.object_points(pose)  # view(pose).object_hand_m
        rot = self.map.rotation(pose)  # matrix_from_quat, as the map computed it for this pose
        keep = object_rows(cloud, rot[2], self.support_rule)  # segment.py; None: every point
        pts = cloud if keep is None else cloud[keep]
        pin = posture_features(pts, frame.distance_mm, self.phase, self.map.config.max_range_mm)
        sin = shape_features(pin, q)
        if self.decoders.posture is not None:
            probs = self._posture_memo.get(self.decoders.posture, pin)
        else:
            probs = np.full(3, np.nan)
        posture, ready = self.decision.decide(probs, len(pts), self.assigned)  # decision.py
        cloud_c = pin[:3] * 1e-3
        have_cloud = len(pts) >= self.min_points
        if self.decoders.shape is not None:
            est = self._shape_memo.get(self.decoders.shape, sin)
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
        axis, half, axis2, half2 = rod_of(pts, pin, size_tracked) if have_cloud else BALL  # rod.py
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
