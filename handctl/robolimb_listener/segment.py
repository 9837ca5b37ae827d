"""Cutting one digit's motor-current stream into motions (thesis section 3.4.3); see the
package docstring of :mod:`handctl.robolimb_listener`."""

from __future__ import annotations

from dataclasses import dataclass

from ..types import DigitMotion, DigitStatus

__all__ = ["MotionSegment", "MotionSegmenter"]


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
