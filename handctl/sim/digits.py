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
    :ivar obstacle_give: closure span a compliant obstacle yields after contact (0: hard).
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
    #: time the current motion started (s) and the closure then, for current models
    motion_start_s: float = 0.0
    stalled_since_s: float | None = None
    obstacle_give: float = 0.0
    give_rate: float = 0.25
    #: time the closing digit met the obstacle in its current motion (``None``: no contact)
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
        if motion == self.motion and self.status in (DigitStatus.CLOSING, DigitStatus.OPENING):
            self.velocity = velocity
            return
        self.motion, self.velocity = motion, velocity
        self.motion_start_s, self.stalled_since_s, self.contact_s = now, None, None
        if self.in_contact():
            self.contact_s = now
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

    def _check_limits(self, now: float) -> None:
        if self.motion == DigitMotion.CLOSE and self.closure >= self._limit() - 1e-12:
            self.status, self.stalled_since_s = DigitStatus.STALLED_CLOSED, now
        elif self.motion == DigitMotion.OPEN and self.closure <= 1e-12:
            self.closure = 0.0
            self.status, self.stalled_since_s = DigitStatus.STALLED_OPEN, now

    def time_to_stall(self) -> float:
        """Seconds until the moving digit meets its limit (``inf`` if it is not moving freely)."""
        if self.status not in (DigitStatus.CLOSING, DigitStatus.OPENING):
            return math.inf
        r = self.rate()
        if r == 0:
            return math.inf
        if r > 0 and self.obstacle is not None and self.obstacle_give > 0 and self.obstacle < 1.0:
            free = max(0.0, self.obstacle - self.closure) / r
            start = max(self.closure, self.obstacle)
            return free + max(0.0, self._limit() - start) / (r * self.give_rate)
        return max(0.0, (self._limit() - self.closure) / r)

    def advance(self, t0: float, t1: float) -> None:
        """Integrate from ``t0`` to ``t1`` (s), stalling at the limit."""
        dt = t1 - t0
        if dt <= 0 or self.status not in (DigitStatus.CLOSING, DigitStatus.OPENING):
            return
        if self.obstacle is not None and self.obstacle_give > 0 and self.motion == DigitMotion.CLOSE:
            self._advance_compliant(t0, t1)
            return
        hit = self.time_to_stall()
        if self.motion == DigitMotion.CLOSE and self.obstacle is not None and self.obstacle < 1.0 and hit <= dt:
            self.contact_s = t0 + hit if self.contact_s is None else self.contact_s
        if hit <= dt:
            self.closure = self._limit()
            self.status = DigitStatus.STALLED_CLOSED if self.motion == DigitMotion.CLOSE else DigitStatus.STALLED_OPEN
            self.stalled_since_s = t0 + hit
        else:
            self.closure = min(1.0, max(0.0, self.closure + self.rate() * dt))

    def _advance_compliant(self, t0: float, t1: float) -> None:
        """Closing toward a compliant obstacle: free motion, then slowed motion over the give."""
        assert self.obstacle is not None
        r = self.rate()
        t = t0
        if self.closure < self.obstacle:
            to_contact = (self.obstacle - self.closure) / r
            if t + to_contact > t1:
                self.closure += r * (t1 - t)
                return
            t += to_contact
            self.closure = self.obstacle
            self.contact_s = t
        limit = self._limit()
        slow = r * self.give_rate
        to_stall = max(0.0, limit - self.closure) / slow
        if t + to_stall > t1:
            self.closure = min(limit, self.closure + slow * (t1 - t))
            return
        self.closure = limit
        self.status, self.stalled_since_s = DigitStatus.STALLED_CLOSED, t + to_stall
