"""Piecewise-exact digit kinematics for velocity-commanded hands.

A digit's closure (0 open .. 1 closed) moves at a constant rate while a command holds,
``rate = velocity / v_max / full_travel_s``, until it meets its end stop or an obstacle,
where it stalls. Integration is analytic between events, so the result does not depend
on how often it is queried. The Robo-Limb emulator and the in-process fake hand share it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..types import DigitMotion, DigitStatus

__all__ = ["DigitKinematics"]


@dataclass
class DigitKinematics:
    """One digit.

    :ivar close_s: full-travel close time at maximum velocity, s.
    :ivar open_s: full-travel open time at maximum velocity, s.
    :ivar v_max: the velocity command that gives those times.
    :ivar closure: current closure 0..1.
    :ivar obstacle: closure at which an obstacle blocks closing (``None``: free).
    """

    close_s: float
    open_s: float
    v_max: float
    closure: float = 0.0
    obstacle: float | None = None
    motion: DigitMotion = DigitMotion.STOP
    velocity: float = 0.0
    status: DigitStatus = DigitStatus.STOPPED
    #: time the current motion started (s), for current models
    motion_start_s: float = 0.0
    stalled_since_s: float | None = None
    #: closure and time the current constant-rate segment started from; closure is always
    #: computed from these, so the result is the same however often it is queried
    segment_closure: float = 0.0
    segment_start_s: float = 0.0

    def rate(self) -> float:
        """Signed closure rate, 1/s (positive while closing)."""
        if self.motion == DigitMotion.CLOSE:
            return (self.velocity / self.v_max) / self.close_s
        if self.motion == DigitMotion.OPEN:
            return -(self.velocity / self.v_max) / self.open_s
        return 0.0

    def command(self, motion: DigitMotion, velocity: float, now: float) -> None:
        """Apply a new command at ``now`` (s)."""
        if motion == DigitMotion.STOP:
            self.motion, self.velocity, self.status = DigitMotion.STOP, 0.0, DigitStatus.STOPPED
            self.stalled_since_s = None
            return
        self.segment_closure, self.segment_start_s = self.closure, now
        if motion == self.motion and self.status in (DigitStatus.CLOSING, DigitStatus.OPENING):
            self.velocity = velocity
            return
        self.motion, self.velocity = motion, velocity
        self.motion_start_s, self.stalled_since_s = now, None
        self.status = DigitStatus.CLOSING if motion == DigitMotion.CLOSE else DigitStatus.OPENING
        # Commanding into a stop the digit already rests against stalls at once.
        self._check_limits(now)

    def _limit(self) -> float:
        if self.motion == DigitMotion.CLOSE:
            return min(1.0, self.obstacle) if self.obstacle is not None else 1.0
        return 0.0

    def _check_limits(self, now: float) -> None:
        if self.motion == DigitMotion.CLOSE and self.closure >= self._limit() - 1e-12:
            self.status, self.stalled_since_s = DigitStatus.STALLED_CLOSED, now
        elif self.motion == DigitMotion.OPEN and self.closure <= 1e-12:
            self.closure = 0.0
            self.status, self.stalled_since_s = DigitStatus.STALLED_OPEN, now

    def time_to_stall(self) -> float:
        """Seconds from the segment start until the moving digit meets its limit
        (``inf`` if it is not moving freely)."""
        if self.status not in (DigitStatus.CLOSING, DigitStatus.OPENING):
            return math.inf
        r = self.rate()
        if r == 0:
            return math.inf
        return max(0.0, (self._limit() - self.segment_closure) / r)

    def advance(self, t0: float, t1: float) -> None:
        """Bring the digit to time ``t1`` (s), stalling at the limit. ``t0`` is the time it
        was last brought to; closure is computed from the segment start, not accumulated."""
        if t1 <= t0 or self.status not in (DigitStatus.CLOSING, DigitStatus.OPENING):
            return
        hit = self.time_to_stall()
        elapsed = t1 - self.segment_start_s
        if hit <= elapsed:
            self.closure = self._limit()
            self.status = DigitStatus.STALLED_CLOSED if self.motion == DigitMotion.CLOSE else DigitStatus.STALLED_OPEN
            self.stalled_since_s = self.segment_start_s + hit
        else:
            self.closure = min(1.0, max(0.0, self.segment_closure + self.rate() * elapsed))
