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
    :ivar obstacle_give: closure span a compliant obstacle yields after contact (0: hard);
        the digit then stalls at ``obstacle + obstacle_give``.
    :ivar give_rate: speed while pressing into a compliant obstacle, fraction of free speed.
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
    obstacle_give: float = 0.0
    give_rate: float = 0.25
    #: time the closing digit met its obstacle in the current motion (``None``: no contact)
    contact_s: float | None = None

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
            self.contact_s = None
            return
        self.segment_closure, self.segment_start_s = self.closure, now
        if motion == self.motion and self.status in (DigitStatus.CLOSING, DigitStatus.OPENING):
            self.velocity = velocity
            return
        self.motion, self.velocity = motion, velocity
        self.motion_start_s, self.stalled_since_s = now, None
        self.contact_s = now if self.in_contact() else None
        self.status = DigitStatus.CLOSING if motion == DigitMotion.CLOSE else DigitStatus.OPENING
        # Commanding into a stop the digit already rests against stalls at once.
        self._check_limits(now)

    def _limit(self) -> float:
        if self.motion == DigitMotion.CLOSE:
            return min(1.0, self.obstacle + self.obstacle_give) if self.obstacle is not None else 1.0
        return 0.0

    def in_contact(self) -> bool:
        """True while a closing command presses the digit against its obstacle."""
        return (self.motion == DigitMotion.CLOSE and self.obstacle is not None
                and self.obstacle < 1.0 and self.closure >= self.obstacle - 1e-12)

    def _compliant(self) -> bool:
        return (self.motion == DigitMotion.CLOSE and self.obstacle is not None
                and self.obstacle < 1.0 and self.obstacle_give > 0)

    def _free_time(self) -> float:
        """Seconds from the segment start to contact with a compliant obstacle."""
        assert self.obstacle is not None
        return max(0.0, self.obstacle - self.segment_closure) / self.rate()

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
        if self._compliant():
            assert self.obstacle is not None
            start = max(self.segment_closure, self.obstacle)
            return self._free_time() + max(0.0, self._limit() - start) / (r * self.give_rate)
        return max(0.0, (self._limit() - self.segment_closure) / r)

    def advance(self, t0: float, t1: float) -> None:
        """Bring the digit to time ``t1`` (s), stalling at the limit. ``t0`` is the time it
        was last brought to; closure is computed from the segment start, not accumulated."""
        if t1 <= t0 or self.status not in (DigitStatus.CLOSING, DigitStatus.OPENING):
            return
        hit = self.time_to_stall()
        elapsed = t1 - self.segment_start_s
        if self.motion == DigitMotion.CLOSE and self.obstacle is not None and self.obstacle < 1.0 and self.contact_s is None:
            to_contact = self._free_time() if self._compliant() else hit
            if to_contact <= elapsed:
                self.contact_s = self.segment_start_s + to_contact
        if hit <= elapsed:
            self.closure = self._limit()
            self.status = DigitStatus.STALLED_CLOSED if self.motion == DigitMotion.CLOSE else DigitStatus.STALLED_OPEN
            self.stalled_since_s = self.segment_start_s + hit
        elif self._compliant():
            assert self.obstacle is not None
            free = self._free_time()
            r = self.rate()
            if elapsed <= free:
                self.closure = self.segment_closure + r * elapsed
            else:
                start = max(self.segment_closure, self.obstacle)
                self.closure = min(self._limit(), start + r * self.give_rate * (elapsed - free))
        else:
            self.closure = min(1.0, max(0.0, self.segment_closure + self.rate() * elapsed))
