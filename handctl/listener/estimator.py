"""The current listener (thesis section 3.4): digit closure and angle from motor current.

The Robo-Limb has no position encoders. From each digit's feedback stream the listener
cuts out motions (:mod:`~handctl.listener.segmentation`), takes the time the digit moved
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

import numpy as np
from numpy.typing import NDArray

from ..types import DigitMotion
from .calibration import ListenerCalibration
from .segmentation import MotionSegment, MotionSegmenter

__all__ = ["CurrentListener", "MotionEstimate"]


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
    """

    def __init__(self, calibration: ListenerCalibration | None = None, *, initial_closure: float = 0.0,
                 snap_margin: float = 0.05) -> None:
        self.calibration = calibration if calibration is not None else ListenerCalibration.nominal()
        self.snap_margin = snap_margin
        self._segmenters: dict[str, MotionSegmenter] = {d: self.calibration.segmenter(d) for d in self.calibration.digits}
        self._closure: dict[str, float] = {d: float(initial_closure) for d in self.calibration.digits}
        self.estimates: list[MotionEstimate] = []

    @property
    def digits(self) -> tuple[str, ...]:
        return tuple(self._segmenters)

    def reset(self, closure: float = 0.0) -> None:
        """Forget motions in progress and set every digit's estimate to ``closure``."""
        for d, seg in self._segmenters.items():
            seg.reset()
            self._closure[d] = float(closure)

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
        est = self._apply(done)
        self.estimates.append(est)
        del self.estimates[:-1000]
        return est

    def _apply(self, seg: MotionSegment) -> MotionEstimate:
        timing = self.calibration.digits[seg.digit]
        c = self._closure[seg.digit]
        if seg.direction == DigitMotion.CLOSE:
            c = min(1.0, c + seg.unobstructed_s / timing.close_s)
            if seg.stalled and c >= 1.0 - self.snap_margin:
                c = 1.0
        elif seg.direction == DigitMotion.OPEN:
            c = max(0.0, c - seg.unobstructed_s / timing.open_s)
            if seg.stalled:
                c = 0.0
        self._closure[seg.digit] = c
        return MotionEstimate(seg, c, c * timing.range_deg, (1.0 - c) * timing.close_s, c * timing.open_s)

    def closure(self, digit: str, t: float | None = None) -> float:
        """Estimated closure of ``digit``; with ``t`` (s), including the motion in progress."""
        c = self._closure[digit]
        seg = self._segmenters[digit]
        if t is None or not seg.active or seg.start_s is None:
            return c
        timing = self.calibration.digits[digit]
        moved = max(0.0, t - seg.start_s - seg.contact_until(t))
        direction = seg.direction()
        if direction == DigitMotion.CLOSE:
            return min(1.0, c + moved / timing.close_s)
        if direction == DigitMotion.OPEN:
            return max(0.0, c - moved / timing.open_s)
        return c

    def angle_deg(self, digit: str, t: float | None = None) -> float:
        """Estimated angle of ``digit`` from fully open, degrees."""
        return self.closure(digit, t) * self.calibration.digits[digit].range_deg

    def closures(self, digits: tuple[str, ...], t: float | None = None) -> NDArray[np.float64]:
        """Closure per digit in ``digits`` order (``nan`` for digits not calibrated)."""
        return np.array([self.closure(d, t) if d in self._closure else math.nan for d in digits])
