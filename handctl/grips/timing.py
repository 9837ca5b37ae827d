"""Digit travel times: how long a timed command must last to move a digit by a closure.

The Robo-Limb has no position encoders, so a pre-shape is expressed as motion *time*.
The figures are the thesis's Table 3.2: full open / full close at maximum velocity
(297), per digit. A digit moves at a constant rate proportional to the velocity
command, so a closure change ``dc`` at velocity ``v`` takes
``dc * full_travel_s * v_max / v`` seconds.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from ..errors import CommandRangeError
from ..robolimb_table import DIGITS
from ..robolimb_table import TRAVEL_S as ROBOLIMB_TRAVEL_S
from ..robolimb_table import VELOCITY_MAX as V_MAX
from ..robolimb_table import VELOCITY_MIN as V_MIN
from ..types import DigitMotion

__all__ = ["DIGITS", "ROBOLIMB_TRAVEL_S", "V_MAX", "V_MIN", "DigitTravel"]


@dataclass(frozen=True)
class DigitTravel:
    """Full-travel times per digit at ``v_max``.

    :ivar open_close_s: digit -> (open_s, close_s) at ``v_max``, s.
    :ivar v_max: the velocity command the times were measured at.
    """

    open_close_s: Mapping[str, tuple[float, float]] = field(default_factory=lambda: ROBOLIMB_TRAVEL_S)
    v_max: float = float(V_MAX)

    def full_s(self, digit: str, motion: DigitMotion, velocity: float | None = None) -> float:
        """Seconds for a full open (``OPEN``) or close (``CLOSE``) of ``digit`` at ``velocity``.

        :raises KeyError: for an unknown digit. :raises CommandRangeError: for ``STOP``.
        """
        open_s, close_s = self.open_close_s[digit]
        v = self.v_max if velocity is None else float(velocity)
        if motion == DigitMotion.CLOSE:
            return close_s * self.v_max / v
        if motion == DigitMotion.OPEN:
            return open_s * self.v_max / v
        raise CommandRangeError("a stop command has no travel time: give CLOSE or OPEN")

    def seconds_for(self, digit: str, delta_closure: float, velocity: float | None = None) -> float:
        """Seconds to change ``digit``'s closure by ``delta_closure`` (sign = direction)."""
        motion = DigitMotion.CLOSE if delta_closure > 0 else DigitMotion.OPEN
        return abs(delta_closure) * self.full_s(digit, motion, velocity)

    def closure_change(self, digit: str, motion: DigitMotion, velocity: float, seconds: float) -> float:
        """Signed closure change of a free digit after ``seconds`` of ``motion``."""
        if motion == DigitMotion.STOP or seconds <= 0:
            return 0.0
        sign = 1.0 if motion == DigitMotion.CLOSE else -1.0
        return sign * seconds / self.full_s(digit, motion, velocity)
