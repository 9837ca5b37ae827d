"""The estimate: digit closure and angle from the motions' unobstructed times (thesis 3.4)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..types import DigitMotion
from .segment import MotionSegment, MotionSegmenter
from .timing import ListenerCalibration
from .travel import SPEED_TRACKING, TravelTimeFilter

__all__ = ["MotionEstimate", "CurrentListener"]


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
            full = self._measured_s(run_s, run_m, run_load)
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

    def _measured_s(self, run_s: float, coasted: int, load_s: float) -> float:
        """Full-speed travel time, s, of a run: its unobstructed time ``run_s`` plus the coast of
        its ``coasted`` motions that ended on a stop command, less the slowdown its ``load_s``
        (s x other moving digits) caused."""
        return run_s + coasted * self.coast_s - self.load_slowdown * load_s

    def _adapt(self, digit: str, closing: bool, current_s: float, run_s: float, coasted: int,
               load_s: float = 0.0, t: float | None = None) -> float:
        """A new full-travel time from one end-stop-to-end-stop run of ``digit`` that ended at ``t`` (s)."""
        measured_s = self._measured_s(run_s, coasted, load_s)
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
