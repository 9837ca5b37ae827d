"""The Robo-Limb current listener (thesis section 3.4): digit closure from motor current.

Pure computation on the feedback stream (time, status byte, current), no I/O: the
Robo-Limb driver runs it to report ``HandState.closure``, and the calibration routine in
:mod:`handctl.listener` measures its times. It lives beside :mod:`handctl.robolimb_table`
(device knowledge both layers read) so that no driver imports an algorithm package.

**Segmentation.** Cutting one digit's motor-current stream into motions (thesis section 3.4.3).

A digit at rest draws exactly zero current, and two motions of one digit are at least
~500 ms apart, so a motion is the stretch between two runs of zero current (a reversal of
the status byte from closing to opening or back also ends one, for hosts that reverse a
digit without a pause). Within a
motion, current above a contact threshold means the digit pushes against something (an
obstacle or its end stop); that time is subtracted from the motion time to give the time
the digit actually moved.

**Estimate.** The current listener (thesis section 3.4): digit closure and angle from motor current.

The Robo-Limb has no position encoders. From each digit's feedback stream the listener
cuts out motions (:class:`MotionSegmenter` above), takes the time the digit moved
unobstructed, and moves its closure estimate by that time over the digit's calibrated
full-travel time (figure 3.8: time left to close + unobstructed time = full time). The
angle is closure x the digit's range of motion (section 3.4.4).

Beyond the thesis: a motion that ends pushing against an end stop snaps the estimate to
that end (an opening stall always means fully open, since nothing blocks opening; a
closing stall within ``snap_margin`` of closed means closed), which stops errors from
accumulating over many motions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field

from .config import VersionedModel
from .robolimb_table import RANGE_DEG, TRAVEL_S
from .types import DigitMotion, DigitStatus, DigitTravel

__all__ = ["MotionSegment", "MotionSegmenter", "DigitTiming", "ListenerCalibration", "NOMINAL_TIMING",
           "CurrentListener", "MotionEstimate", "TravelTimeFilter", "SPEED_TRACKING"]

_CLOSING = (DigitStatus.CLOSING, DigitStatus.STALLED_CLOSED)
_OPENING = (DigitStatus.OPENING, DigitStatus.STALLED_OPEN)


@dataclass(frozen=True)
class MotionSegment:
    """One motion of one digit, as seen in its current.

    :ivar direction: CLOSE or OPEN (from the status bytes seen during the motion; STOP if none said).
    :ivar start_s: time of the first sample above the activity threshold, s.
    :ivar end_s: time of the first sample of the rest that ended it, s.
    :ivar contact_s: total time above the contact threshold, s.
    :ivar stalled: the firmware reported a stall status during the motion.
    """

    digit: str
    direction: DigitMotion
    start_s: float
    end_s: float
    contact_s: float
    stalled: bool

    @property
    def command_s(self) -> float:
        """How long the motor was driven, s."""
        return self.end_s - self.start_s

    @property
    def unobstructed_s(self) -> float:
        """How long the digit moved freely, s (command time minus contact time)."""
        return max(0.0, self.command_s - self.contact_s)


class MotionSegmenter:
    """Streaming segmentation of one digit's (time, status, current) samples.

    :param activity_a: current above this means the motor is driven, A.
    :param contact_a: current above this means the digit is blocked, A.
    :param rest_s: this long at or below ``activity_a`` ends a motion, s.
    :param gate_stopped: current in a sample whose status byte says STOPPED (0) is not
        motion: the firmware drives a digit only with status 1..4, so such current is the
        sporadic oscillation of a resting digit the thesis saw on the thumb (section 4),
        and it neither starts nor prolongs a motion. Off: the thesis's current-only rule.
    """

    def __init__(self, digit: str, *, activity_a: float = 0.002, contact_a: float = 0.11, rest_s: float = 0.06,
                 gate_stopped: bool = False) -> None:
        self.digit = digit
        self.activity_a, self.contact_a, self.rest_s = activity_a, contact_a, rest_s
        self.gate_stopped = gate_stopped
        self.reset()

    def reset(self) -> None:
        self._start: float | None = None
        self._rest_since: float | None = None
        self._contact_since: float | None = None
        self._contact_total = 0.0
        self._votes = 0  # > 0 closing, < 0 opening
        self._stalled = False

    @property
    def active(self) -> bool:
        """True while a motion is in progress (not yet ended by a rest)."""
        return self._start is not None

    @property
    def start_s(self) -> float | None:
        return self._start

    def direction(self) -> DigitMotion:
        """Direction of the motion in progress (or just finished)."""
        return DigitMotion.CLOSE if self._votes > 0 else DigitMotion.OPEN if self._votes < 0 else DigitMotion.STOP

    def contact_until(self, t: float) -> float:
        """Contact time of the motion in progress up to ``t``, s."""
        extra = t - self._contact_since if self._contact_since is not None else 0.0
        return self._contact_total + max(0.0, extra)

    def update(self, t: float, status: int, current_a: float) -> MotionSegment | None:
        """Feed one sample (time s, status byte, current A); returns a motion when one ends."""
        moving = current_a > self.activity_a and not (self.gate_stopped and status == DigitStatus.STOPPED)
        if self._start is None:
            if not moving:
                return None
            self._start = t
        elif moving and self._reverses(status):
            # reversed without a rest (the thesis assumed >= 500 ms between motions): the
            # motion so far ends here and the new one starts at this sample
            self._end_contact(t)
            self._rest_since = t
            done = self._finish()
            self.update(t, status, current_a)
            return done
        if status in _CLOSING:
            self._votes += 1
        elif status in _OPENING:
            self._votes -= 1
        if status in (DigitStatus.STALLED_CLOSED, DigitStatus.STALLED_OPEN):
            self._stalled = True
        if not moving:
            if self._rest_since is None:
                self._rest_since = t
                self._end_contact(t)
            if t - self._rest_since >= self.rest_s - 1e-9:
                return self._finish()
            return None
        self._rest_since = None
        if current_a > self.contact_a:
            if self._contact_since is None:
                self._contact_since = t
        else:
            self._end_contact(t)
        return None

    def _reverses(self, status: int) -> bool:
        return (self._votes > 0 and status in _OPENING) or (self._votes < 0 and status in _CLOSING)

    def _end_contact(self, t: float) -> None:
        if self._contact_since is not None:
            self._contact_total += t - self._contact_since
            self._contact_since = None

    def _finish(self) -> MotionSegment:
        assert self._start is not None and self._rest_since is not None
        seg = MotionSegment(self.digit, self.direction(), self._start, self._rest_since, self._contact_total, self._stalled)
        self.reset()
        return seg


#: thesis Table 3.2 at velocity 297: (open_s, close_s, range_deg)
NOMINAL_TIMING: dict[str, tuple[float, float, float]] = {
    d: (*TRAVEL_S[d], RANGE_DEG[d]) for d in TRAVEL_S
}


class DigitTiming(BaseModel):
    """One digit's row of a calibration file: full-travel times (s, at the calibration
    velocity) and range of motion (degrees). At run time the hand exposes the whole table
    as a :class:`~handctl.types.DigitTravel` (``ListenerCalibration.travel()``, ``DeviceInfo.travel``)."""

    model_config = ConfigDict(extra="forbid")

    open_s: float = Field(gt=0, le=30)
    close_s: float = Field(gt=0, le=30)
    range_deg: float = Field(gt=0, le=360)


class ListenerCalibration(VersionedModel):
    """What the current listener needs to turn motion times into closure and angle."""

    SCHEMA = "robolimb-listener-calibration"
    SCHEMA_VERSION = 1

    velocity: int = Field(default=297, ge=10, le=297, description="command velocity the times hold for")
    activity_threshold_a: float = Field(default=0.002, gt=0, description="current above this: motor driven, A")
    contact_threshold_a: float = Field(default=0.11, gt=0, description="current above this: digit blocked, A")
    rest_s: float = Field(default=0.06, gt=0, le=1.0, description="zero current this long ends a motion, s")
    digits: dict[str, DigitTiming]
    source: str = Field(default="thesis Table 3.2 (nominal)", description="how the times were obtained")

    @classmethod
    def nominal(cls) -> ListenerCalibration:
        """The thesis's Table 3.2 values, before any measurement on the user's hand."""
        return cls(digits={d: DigitTiming(open_s=o, close_s=c, range_deg=r) for d, (o, c, r) in NOMINAL_TIMING.items()})

    def travel(self) -> DigitTravel:
        """These times as the hand's :class:`~handctl.types.DigitTravel` (``DeviceInfo.travel``)."""
        return DigitTravel(open_close_s={d: (t.open_s, t.close_s) for d, t in self.digits.items()},
                           v_max=float(self.velocity), range_deg={d: t.range_deg for d, t in self.digits.items()})

    def segmenter(self, digit: str) -> MotionSegmenter:
        return MotionSegmenter(digit, activity_a=self.activity_threshold_a, contact_a=self.contact_threshold_a,
                               rest_s=self.rest_s)


#: the :class:`TravelTimeFilter` settings of ``CurrentListener(track_speed=True)``: the
#: common walk covers a battery's sag (the thesis profile's 8 %/h is 0.08 in one hour, so
#: 0.1 per sqrt(hour) leaves it inside one s.d.), the load prior a few percent per digit,
#: and a step change is the median of the last 12 full runs (two minutes at most, two
#: digits at least) 7 % or more off their predictions (below that the walk follows it).
SPEED_TRACKING: dict[str, Any] = {"common_sd_per_h": 0.1, "load_sd": 0.02, "change_runs": 12,
                                    "change_window_s": 120.0, "change_min": 0.07}


@dataclass(frozen=True)
class MotionEstimate:
    """What the listener concluded from one motion.

    :ivar closure: estimated closure after the motion, 0 open .. 1 closed.
    :ivar angle_deg: estimated angle from fully open, degrees.
    :ivar time_to_close_s: time left to close fully at the calibration velocity, s.
    :ivar time_to_open_s: time left to open fully, s.
    """

    segment: MotionSegment
    closure: float
    angle_deg: float
    time_to_close_s: float
    time_to_open_s: float

    @property
    def digit(self) -> str:
        return self.segment.digit


class TravelTimeFilter:
    """Joint online estimate of every digit's full-travel times and the hand's coast.

    Each end-stop-to-end-stop run of one digit in one direction is one linear measurement:
    its summed unobstructed time = that full-travel time - (motions in it that ended on a
    stop command) x coast. A Kalman filter over the constant parameters (open and close
    time per digit, one coast for the hand) combines the runs: the calibration is the
    prior, runs of a single motion pin a travel time, runs of several motions the coast,
    and a small random walk on the times lets them follow battery droop.

    Optional, for a hand whose speed changes after calibration (all off by default):

    * **a hand-wide speed** (``common_sd_per_h``): the digits share one battery, so its sag
      slows all of them by the same factor. The times then also walk together: a random
      walk of relative s.d. ``common_sd_per_h`` per square-root hour of the run's clock,
      fully correlated across digits (process noise ``q T T^T``), so a full run of the thumb
      that reads slow lengthens the index's times too, even if the index never reaches an
      end stop (its covariance with the thumb carries the update).
    * **load** (``load_sd``): the same battery's internal resistance slows a digit while
      others draw current. The measurement model becomes: run = time x share - coasted x
      coast + k x (sum over the run's motions of unobstructed time x mean number of other
      digits moving during it), with the slowdown per other moving digit ``k`` a state of
      the filter (prior 0, s.d. ``load_sd``); the listener scales every motion's time by
      (1 - k x that number).
    * **a step change** (``change_runs``): one run far from its prediction is an obstacle or
      a missed stop, and one run is noisy (per-motion speed variation, load: single runs
      spread by 5-7 % on the thesis profile); but when the median ratio of measured to
      predicted time over the last ``change_runs`` full runs (every digit, fitting the gate
      or not, within ``change_window_s`` s, from at least two digits) is ``change_min`` or
      more from 1, the hand's speed has changed: every time is multiplied by that median
      and the times' covariance reset to the prior's relative s.d. (the median of 12 runs
      of 7 % s.d. has ~2.5 % s.d., so a 7 % threshold is ~3 s.d. from a false alarm).

    :param times: prior (open_s, close_s) per digit (the calibration), s.
    :param coast_s: prior coast, s.
    :param time_sd: relative s.d. of the prior times (calibration error).
    :param coast_sd: s.d. of the prior coast, s.
    :param drift: relative s.d. of the times' random walk per measurement.
    :param noise: relative s.d. of one run's summed time (per-motion speed variation).
    :param gate: measurements further than this many s.d. from the prediction are ignored.
    :param common_sd_per_h: relative s.d. of the common speed walk per sqrt(hour).
    :param load_sd: prior s.d. of the slowdown per other moving digit (0: not modelled).
    :param change_runs: full runs whose median ratio decides a step change (0: never).
    :param change_window_s: how far back those runs may be, s.
    :param change_min: the median ratio must differ from 1 by at least this (relative).
    """

    def __init__(self, times: dict[str, tuple[float, float]], coast_s: float = 0.0, *, time_sd: float = 0.03,
                 coast_sd: float = 0.02, drift: float = 0.002, noise: float = 0.04, gate: float = 3.0,
                 common_sd_per_h: float = 0.0, load_sd: float = 0.0, change_runs: int = 0,
                 change_window_s: float = 120.0, change_min: float = 0.07) -> None:
        self._index = {(d, k): 2 * i + k for i, d in enumerate(times) for k in (0, 1)}
        prior = [t for d in times for t in times[d]]
        self._n = len(prior)
        self._k = self._n + 1  # index of the load slowdown in the state
        self.state = np.array([*prior, coast_s, 0.0], dtype=float)
        self.cov = np.diag([(time_sd * t) ** 2 for t in prior] + [coast_sd ** 2, load_sd ** 2])
        self.time_sd = time_sd
        self.drift, self.noise, self.gate = drift, noise, gate
        self.common_sd_per_h = common_sd_per_h
        self.change_runs, self.change_window_s = int(change_runs), float(change_window_s)
        self.change_min = float(change_min)
        self._last_t: float | None = None
        #: recent full runs for the step-change test: (time s, digit, measured / predicted)
        self._recent: list[tuple[float, str, float]] = []
        #: step changes taken: (time s, ratio)
        self.changes: list[tuple[float, float]] = []

    @property
    def coast_s(self) -> float:
        return max(0.0, float(self.state[self._n]))

    @property
    def load_slowdown(self) -> float:
        """Learned relative slowdown per other moving digit, clipped to 0..0.2."""
        return min(0.2, max(0.0, float(self.state[self._k])))

    def times(self, digit: str) -> tuple[float, float]:
        return float(self.state[self._index[digit, 0]]), float(self.state[self._index[digit, 1]])

    def _predict(self, t: float | None) -> None:
        n = self._n
        self.cov[np.arange(n), np.arange(n)] += (self.drift * self.state[:n]) ** 2
        if t is not None and self.common_sd_per_h > 0:
            if self._last_t is not None and t > self._last_t:
                q = self.common_sd_per_h ** 2 * (t - self._last_t) / 3600.0
                times = self.state[:n]
                self.cov[:n, :n] += q * np.outer(times, times)
            self._last_t = t if self._last_t is None else max(self._last_t, t)

    def observe(self, digit: str, closing: bool, run_s: float, coasted: int, share: float = 1.0, *,
                t: float | None = None, load_s: float = 0.0) -> bool:
        """One run of ``digit`` (closing or opening) over ``share`` of its full travel (1:
        between the end stops): ``run_s`` summed unobstructed time, ``coasted`` motions in
        it ended on a stop, ``load_s`` the sum of its motions' unobstructed time x mean
        number of other digits moving, s; ``t`` the time it ended, s (for the common speed
        walk and the step-change test). False if gated out."""
        i = self._index[digit, int(closing)]
        self._predict(t)
        h = np.zeros(len(self.state))
        h[i], h[self._n], h[self._k] = float(share), -float(coasted), float(load_s)
        predicted = float(h @ self.state)
        s = float(h @ self.cov @ h) + (self.noise * run_s) ** 2 + 0.01 ** 2
        innovation = run_s - predicted
        if innovation * innovation > self.gate * self.gate * s:
            return False
        gain = self.cov @ h / s
        self.state = self.state + gain * innovation
        self.cov = self.cov - np.outer(gain, h @ self.cov)
        return True

    def note_run(self, digit: str, ratio: float, t: float | None) -> bool:
        """Keep one full run (its measured / predicted time ``ratio``) for the step-change
        test; True if it completed a step change (every time was rescaled)."""
        if self.change_runs <= 0 or t is None or not math.isfinite(ratio) or ratio <= 0:
            return False
        recent = [r for r in self._recent if t - r[0] <= self.change_window_s] + [(t, digit, ratio)]
        self._recent = recent[-self.change_runs:]
        med = float(np.median([r[2] for r in self._recent]))
        if (len(self._recent) < self.change_runs or len({r[1] for r in self._recent}) < 2
                or abs(med - 1.0) < self.change_min):
            return False
        n = self._n
        self.state[:n] *= med
        self.cov[:n, :] = 0.0
        self.cov[:, :n] = 0.0
        self.cov[np.arange(n), np.arange(n)] = (self.time_sd * self.state[:n]) ** 2
        self.changes.append((t, med))
        self._recent = []
        return True


class CurrentListener:
    """Per-digit closure estimates from (time, status, current) feedback samples.

    :param calibration: full-travel times and thresholds; Table 3.2 values by default.
    :param initial_closure: assumed closure before the first motion (0: start the hand open).
    :param snap_margin: closure distance to the closed end within which a closing stall snaps to 1.
    :param adapt_rate: 0..1; above 0, the motions that run in one direction from one end
        stop into the other (both known from stalls; their unobstructed times summed) are a
        fresh measurement of that full-travel time, and the
        digit's time moves this fraction of the way to it (exponential average), so the
        estimate follows a drifting speed (battery, wear) and averages out calibration
        error. Measurements more than ``adapt_tolerance`` (relative) from the current time
        are ignored (an obstacle or a missed stop, not a speed change). 0: the thesis's fixed times.
    :param gate_stopped: current while the status byte says STOPPED is not motion
        (:class:`MotionSegmenter`); off: the thesis's rule.
    :param coast_s: travel, in seconds at full speed, a digit adds after a stop command with
        its current already cut (inertia, unseen in the current); added to every motion
        that ends without a stall. Starting value when ``learn_coast``.
    :param learn_coast: estimate the travel times and ``coast_s`` jointly from the
        end-stop-to-end-stop runs (:class:`TravelTimeFilter`) instead of the exponential
        average: a run of several motions covers the full travel time, so it measures the
        coast lost by the motions in it that ended on a stop; the coast is pooled over all
        digits (the hand's inertia, not one digit's). Needs ``adapt_rate`` > 0.
    :param learn_yield: a soft object keeps giving while the current reads blocked (thesis
        section 5.2), so contact time is not all standstill. With this on, the closure
        gained in contact is a learned function of the contact exposure (contact time /
        close time, summed since the digit was last seen open): yield = min(give,
        ``yield_rate`` x exposure), an object that gives at a fraction of free speed until it
        has given all it will. Both are fitted (least squares) to the episodes seen so
        far: when the digit next opens into its open stop, the opening's unobstructed time
        measures how closed it really was, and that minus the estimate without yield is the
        episode's yield. A closing motion that ends at the closed stop adds none.
    :param yield_rate: starting yield speed during contact, fraction of free speed (0: none).
    :param yield_cap: starting limit of one episode's yield, closure.
    :param track_speed: follow a speed that changes after calibration (needs ``learn_coast``):
        the filter's hand-wide speed walk, learned load slowdown and step-change test
        (:class:`TravelTimeFilter`, settings in :data:`SPEED_TRACKING`). Each motion's load is
        the mean number of other digits drawing current while it ran, from their own
        segments (the battery sags while they draw current); its time counts (1 - k x load)
        towards the closure.
    :param learn_load: with ``track_speed``, learn the load slowdown ``k`` (off: ``k`` = 0, the
        ablation in ``docs/listener.md``).
    """

    def __init__(self, calibration: ListenerCalibration | None = None, *, initial_closure: float = 0.0,
                 snap_margin: float = 0.05, adapt_rate: float = 0.0, adapt_tolerance: float = 0.1,
                 gate_stopped: bool = False, coast_s: float = 0.0, learn_coast: bool = False,
                 learn_yield: bool = False, yield_rate: float = 0.0, yield_cap: float = 1.0,
                 track_speed: bool = False, learn_load: bool = True) -> None:
        self.calibration = calibration if calibration is not None else ListenerCalibration.nominal()
        self.snap_margin = snap_margin
        self.adapt_rate, self.adapt_tolerance = float(adapt_rate), float(adapt_tolerance)
        self.gate_stopped, self.learn_coast, self.learn_yield = gate_stopped, learn_coast, learn_yield
        #: coast after a stop, s (see ``coast_s``); learned when ``learn_coast``
        self.coast_s = float(coast_s)
        #: yield speed in contact, fraction of free speed; learned when ``learn_yield``
        self.yield_rate = float(yield_rate)
        #: the most the contacts of one episode add, closure; learned when ``learn_yield``
        self.yield_cap = float(yield_cap)
        #: (digit, contact s, opening s, free closing s) per episode; re-read with the current times
        self._episodes: list[tuple[str, float, float, float]] = []
        #: full-travel times in use, (open_s, close_s) per digit; start from the calibration
        self.times: dict[str, tuple[float, float]] = {d: (t.open_s, t.close_s) for d, t in self.calibration.digits.items()}
        names = tuple(self.calibration.digits)
        #: the digit rests at an end stop it was seen to stall against (1: closed, 0: open, None: not known)
        self._anchor: dict[str, float | None] = {d: (float(initial_closure) if initial_closure in (0.0, 1.0) else None)
                                                 for d in names}
        self._run_s: dict[str, float] = {d: 0.0 for d in names}
        self._run_m: dict[str, int] = {d: 0 for d in names}
        #: the run's sum of unobstructed time x load (other digits moving), s
        self._run_load: dict[str, float] = {d: 0.0 for d in names}
        #: recent (start s, end s) of each digit's motions, for the load of the others
        self._intervals: dict[str, list[tuple[float, float]]] = {d: [] for d in names}
        #: contact exposure (contact s / close s) and yield added since the digit was last seen open
        self._exposure: dict[str, float] = {d: 0.0 for d in names}
        self._yielded: dict[str, float] = {d: 0.0 for d in names}
        #: closing since the digit was last at its open stop, free of contact: (unobstructed s, motions that coasted)
        self._closed: dict[str, tuple[float, int, float] | None] = {
            d: ((0.0, 0, 0.0) if initial_closure == 0.0 else None) for d in names}
        #: an opening run in progress: (closure estimate when it began, unobstructed s so far)
        self._opening: dict[str, tuple[float, float] | None] = {d: None for d in names}
        self._segmenters: dict[str, MotionSegmenter] = {}
        for d in names:
            seg = self.calibration.segmenter(d)
            seg.gate_stopped = gate_stopped
            self._segmenters[d] = seg
        self._closure: dict[str, float] = {d: float(initial_closure) for d in names}
        self.track_speed = bool(track_speed)
        self.learn_load = bool(learn_load)
        tracking = ({**SPEED_TRACKING, "load_sd": SPEED_TRACKING["load_sd"] if learn_load else 0.0}
                    if track_speed else {})
        self._filter = TravelTimeFilter(self.times, self.coast_s, **tracking) if learn_coast else None
        self.estimates: list[MotionEstimate] = []

    @classmethod
    def adaptive(cls, calibration: ListenerCalibration | None = None, **options: Any) -> CurrentListener:
        """The listener with every online re-estimation on: travel times (``adapt_rate`` 0.2),
        status-gated segmentation, coast and soft-object yield learned (chosen on the
        evaluation's tuning seeds 3 and 4; ``docs/listener.md``). ``options`` override."""
        settings: dict[str, Any] = {"adapt_rate": 0.2, "gate_stopped": True, "learn_coast": True, "learn_yield": True}
        settings.update(options)
        return cls(calibration, **settings)

    @classmethod
    def tracking(cls, calibration: ListenerCalibration | None = None, **options: Any) -> CurrentListener:
        """:meth:`adaptive` plus ``track_speed``: the hand-wide speed walk, the learned load
        slowdown and the step-change test of :class:`TravelTimeFilter` (issue 17; settings in
        :data:`SPEED_TRACKING`, chosen before the tuning runs on seeds 20-27; ``docs/listener.md``).
        ``options`` override."""
        settings: dict[str, Any] = {"track_speed": True}
        settings.update(options)
        return cls.adaptive(calibration, **settings)

    @property
    def digits(self) -> tuple[str, ...]:
        return tuple(self._segmenters)

    def reset(self, closure: float = 0.0) -> None:
        """Forget motions in progress and set every digit's estimate to ``closure``."""
        for d, seg in self._segmenters.items():
            seg.reset()
            self._closure[d] = float(closure)
            self._anchor[d] = float(closure) if closure in (0.0, 1.0) else None
            self._run_s[d], self._run_m[d], self._run_load[d] = 0.0, 0, 0.0
            self._exposure[d], self._yielded[d], self._opening[d] = 0.0, 0.0, None
            self._closed[d] = (0.0, 0, 0.0) if closure == 0.0 else None
            self._intervals[d] = []

    def update(self, digit: str, t: float, status: int, current_a: float) -> MotionEstimate | None:
        """Feed one feedback sample of ``digit``; returns an estimate when a motion ends.

        Unknown digits and non-finite currents are ignored (``None``).
        """
        seg = self._segmenters.get(digit)
        if seg is None or not math.isfinite(current_a) or not math.isfinite(t):
            return None
        done = seg.update(t, status, current_a)
        if done is None:
            return None
        load = self._load_of(done)
        self._intervals[digit] = [*self._intervals[digit][-7:], (done.start_s, done.end_s)]
        est = self._apply(done, load)
        self.estimates.append(est)
        del self.estimates[:-1000]
        return est

    @property
    def load_slowdown(self) -> float:
        """Relative slowdown per other moving digit in use (0 unless ``track_speed``)."""
        return self._filter.load_slowdown if self._filter is not None and self.track_speed else 0.0

    def _load_of(self, seg: MotionSegment) -> float:
        """Mean number of other digits drawing current while ``seg`` ran (0 unless ``track_speed``)."""
        span = seg.end_s - seg.start_s
        if not self.track_speed or span <= 0:
            return 0.0
        overlap = 0.0
        for other, spans in self._intervals.items():
            if other == seg.digit:
                continue
            running = self._segmenters[other].start_s
            extra = [(running, seg.end_s)] if running is not None else []
            for a, b in (*spans, *extra):
                overlap += max(0.0, min(b, seg.end_s) - max(a, seg.start_s))
        return overlap / span

    def _apply(self, seg: MotionSegment, load: float = 0.0) -> MotionEstimate:
        d = seg.digit
        timing = self.calibration.digits[d]
        open_s, close_s = self.times[d]
        c = self._closure[d]
        anchor, run_s, run_m, run_load = self._anchor[d], self._run_s[d], self._run_m[d], self._run_load[d]
        # a motion that ended on a stop command, not pushing on something, coasted on
        coasted = not seg.stalled and seg.unobstructed_s > 0
        k = self.load_slowdown
        moved_s = seg.unobstructed_s * (1.0 - k * load) + (self.coast_s if coasted else 0.0)
        # unobstructed time summed over motions in one direction away from a known end stop
        away = (anchor == 0.0 and seg.direction == DigitMotion.CLOSE) or (anchor == 1.0 and seg.direction == DigitMotion.OPEN)
        if seg.direction != DigitMotion.STOP:
            if away:
                run_s += seg.unobstructed_s
                run_m += int(coasted)
                run_load += seg.unobstructed_s * load
            else:
                anchor = None
        if seg.direction == DigitMotion.CLOSE:
            if self._opening[d] is not None:  # reversed before reaching the open stop: position unknown
                self._closed[d] = None
            self._opening[d] = None
            closed = self._closed[d]
            if closed is not None:
                # contact (an object or the closed stop) ends the free record
                self._closed[d] = None if seg.contact_s > 0 else (closed[0] + seg.unobstructed_s, closed[1] + int(coasted),
                                                                  closed[2] + seg.unobstructed_s * load)
            c = min(1.0, c + moved_s / close_s)
            # a stall after a run from the open stop as long as a full close (within the
            # tolerance) is the closed stop too, even when the estimate falls short of it
            full = run_s + run_m * self.coast_s - k * run_load
            full_run = self.adapt_rate > 0 and anchor == 0.0 and abs(full / close_s - 1.0) <= self.adapt_tolerance
            if seg.stalled and (c >= 1.0 - self.snap_margin or full_run):
                c = 1.0
                self._closed[d] = None
                if anchor == 0.0:
                    close_s = self._adapt(d, True, close_s, run_s, run_m, run_load, seg.end_s)
                anchor, run_s, run_m, run_load = 1.0, 0.0, 0, 0.0
            elif seg.contact_s > 0 and self.learn_yield:
                # pushing on something that is not the closed stop: a soft object gives
                before = self._yield_of(self._exposure[d])
                self._exposure[d] += seg.contact_s / close_s
                added = min(1.0 - c, max(0.0, self._yield_of(self._exposure[d]) - before))
                c += added
                self._yielded[d] += added
        elif seg.direction == DigitMotion.OPEN:
            opening = self._opening[d]
            start_c, opened_s = opening if opening is not None else (c, 0.0)
            opened_s += moved_s
            self._opening[d] = (start_c, opened_s)
            c = max(0.0, c - moved_s / open_s)
            if seg.stalled:
                closed = self._closed[d]
                share = min(1.0, opened_s / open_s)
                if self._filter is not None and closed is not None and share > 0.15 and anchor != 1.0:
                    # closes from the open stop, then an opening into it that measured how far
                    # they went: a measurement of the close time (drift correction at the stop)
                    self._filter.observe(d, True, closed[0], closed[1], share, t=seg.end_s, load_s=closed[2])
                    self._sync_filter(d)
                    close_s = self._filter.times(d)[1]
                if self.learn_yield and self._exposure[d] > 0:
                    # the opening into the stop measured where the digit really was
                    # (kept in seconds, so a later correction of the times re-reads it)
                    free_s = max(0.0, start_c - self._yielded[d]) * close_s
                    self._learn_yield(d, self._exposure[d] * close_s, opened_s, free_s)
                c = 0.0
                if anchor == 1.0:
                    open_s = self._adapt(d, False, open_s, run_s, run_m, run_load, seg.end_s)
                anchor, run_s, run_m, run_load = 0.0, 0.0, 0, 0.0
                self._exposure[d], self._yielded[d], self._opening[d] = 0.0, 0.0, None
                self._closed[d] = (0.0, 0, 0.0)
        self._anchor[d], self._run_s[d], self._run_m[d], self._run_load[d] = anchor, run_s, run_m, run_load
        if self._filter is not None and self.track_speed:
            # the common walk and a step change move both of this digit's times
            open_s, close_s = self._filter.times(d)
            self.coast_s = self._filter.coast_s
        self.times[d] = (open_s, close_s)
        self._closure[d] = c
        return MotionEstimate(seg, c, c * timing.range_deg, (1.0 - c) * close_s, c * open_s)

    def _adapt(self, digit: str, closing: bool, current_s: float, run_s: float, coasted: int,
               load_s: float = 0.0, t: float | None = None) -> float:
        """A new full-travel time from one end-stop-to-end-stop run of ``digit`` that ended at ``t`` (s)."""
        measured_s = run_s + coasted * self.coast_s - self.load_slowdown * load_s
        if self.adapt_rate <= 0:
            return current_s
        if self._filter is not None and self._filter.note_run(digit, measured_s / current_s, t):
            # the recent runs of every digit say the hand's speed changed: all times rescaled
            self._sync_filter(digit)
            return self._filter.times(digit)[int(closing)]
        if abs(measured_s / current_s - 1.0) > self.adapt_tolerance:
            return current_s  # an obstacle or a missed stop
        if self._filter is None:
            return current_s + self.adapt_rate * (measured_s - current_s)
        self._filter.observe(digit, closing, run_s, coasted, t=t, load_s=load_s)
        self._sync_filter(digit)
        return self._filter.times(digit)[int(closing)]

    def _sync_filter(self, skip: str) -> None:
        """Take the filter's times for every digit but ``skip`` (whose caller stores them) and its coast."""
        assert self._filter is not None
        for d in self.times:
            if d != skip:
                self.times[d] = self._filter.times(d)
        self.coast_s = self._filter.coast_s

    def _yield_of(self, exposure: float) -> float:
        return min(self.yield_cap, self.yield_rate * exposure)

    def _learn_yield(self, digit: str, contact_s: float, opened_s: float, free_s: float) -> None:
        self._episodes.append((digit, contact_s, opened_s, free_s))
        del self._episodes[:-200]
        if len(self._episodes) < 3:
            return
        # exposure and observed yield of each episode with the travel times known now
        x = np.array([c / self.times[d][1] for d, c, _, _ in self._episodes])
        y = np.array([min(1.0, o / self.times[d][0]) - f / self.times[d][1] for d, _, o, f in self._episodes])
        rates, caps = np.linspace(0.0, 1.0, 41), np.linspace(0.0, 0.4, 41)
        fitted = np.minimum(caps[None, :, None], rates[:, None, None] * x[None, None, :])
        loss = ((fitted - y) ** 2).sum(axis=2)
        i, j = np.unravel_index(int(np.argmin(loss)), loss.shape)
        self.yield_rate, self.yield_cap = float(rates[i]), float(caps[j])

    def credit(self, digit: str, closure: float) -> None:
        """Move ``digit``'s estimate by ``closure`` known from elsewhere (a fingertip sensor, or
        the evaluation's oracle that is told each contact's true yield), kept in 0..1."""
        self._closure[digit] = min(1.0, max(0.0, self._closure[digit] + float(closure)))

    def closure(self, digit: str, t: float | None = None) -> float:
        """Estimated closure of ``digit``; with ``t`` (s), including the motion in progress."""
        c = self._closure[digit]
        seg = self._segmenters[digit]
        if t is None or not seg.active or seg.start_s is None:
            return c
        open_s, close_s = self.times[digit]
        moved = max(0.0, t - seg.start_s - seg.contact_until(t))
        k = self.load_slowdown
        if k > 0:
            moved *= 1.0 - k * sum(1 for o, other in self._segmenters.items() if o != digit and other.active)
        direction = seg.direction()
        if direction == DigitMotion.CLOSE:
            return min(1.0, c + moved / close_s)
        if direction == DigitMotion.OPEN:
            return max(0.0, c - moved / open_s)
        return c

    def angle_deg(self, digit: str, t: float | None = None) -> float:
        """Estimated angle of ``digit`` from fully open, degrees."""
        return self.closure(digit, t) * self.calibration.digits[digit].range_deg

    def closures(self, digits: tuple[str, ...], t: float | None = None) -> NDArray[np.float64]:
        """Closure per digit in ``digits`` order (``nan`` for digits not calibrated)."""
        return np.array([self.closure(d, t) if d in self._closure else math.nan for d in digits])
