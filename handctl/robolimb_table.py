"""Published Robo-Limb figures shared by the emulator, the listener and the grip library.

Plain data, no I/O: the thesis's Table 3.2 (seed 001) — per digit, the full open and full
close times at maximum velocity (297) and the range of motion — and the digit order of
the CAN ids and the grip XML (``Digit1`` .. ``Digit6``). One copy, so the emulator, the
current listener and the pre-shape timings can never disagree.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

__all__ = ["DIGITS", "TRAVEL_S", "RANGE_DEG", "VELOCITY_MIN", "VELOCITY_MAX"]

#: digit names, in CAN id / XML order (digit 1 = thumb .. digit 6 = thumb rotator)
DIGITS: tuple[str, ...] = ("thumb", "index", "middle", "ring", "little", "rotator")
#: (open_s, close_s): full travel at velocity ``VELOCITY_MAX``, thesis Table 3.2
TRAVEL_S: Mapping[str, tuple[float, float]] = MappingProxyType({
    "thumb": (0.99, 0.99),
    "index": (1.00, 1.02),
    "middle": (1.04, 1.02),
    "ring": (0.90, 0.90),
    "little": (0.90, 0.92),
    "rotator": (1.08, 1.08),
})
#: range of motion from fully open to fully closed, degrees, thesis Table 3.2
RANGE_DEG: Mapping[str, float] = MappingProxyType(
    {"thumb": 77.0, "index": 75.0, "middle": 76.0, "ring": 74.0, "little": 70.0, "rotator": 100.0})
#: the command velocity range (297 = 0x129 is full speed)
VELOCITY_MIN, VELOCITY_MAX = 10, 297
