"""Digit travel times: how long a timed command must last to move a digit by a closure.

The Robo-Limb has no position encoders, so a pre-shape is expressed as motion *time*.
The type is :class:`handctl.types.DigitTravel` (re-exported here), which a hand also gives
in ``DeviceInfo.travel``. The default figures are the thesis's Table 3.2: full open / full
close at maximum velocity (297), per digit. A digit moves at a constant rate proportional to the velocity
command, so a closure change ``dc`` at velocity ``v`` takes
``dc * full_travel_s * v_max / v`` seconds.
"""

from __future__ import annotations

from ..robolimb_table import DIGITS
from ..robolimb_table import TRAVEL_S as ROBOLIMB_TRAVEL_S
from ..robolimb_table import VELOCITY_MAX as V_MAX
from ..robolimb_table import VELOCITY_MIN as V_MIN
from ..types import DigitTravel

__all__ = ["DIGITS", "ROBOLIMB_TRAVEL_S", "V_MAX", "V_MIN", "DigitTravel"]
