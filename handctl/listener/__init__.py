"""The Robo-Limb current listener: digit position from motor current (thesis section 3.4).

An algorithm package: it depends on :mod:`handctl.types` and :mod:`handctl.interfaces`
only, never on a driver or a fake. The listener itself (segmentation, estimate,
calibration data) is pure computation in :mod:`handctl.robolimb_listener`, which the
Robo-Limb driver runs; this package adds the calibration routine and re-exports it.
"""

from ..robolimb_listener import (
    NOMINAL_TIMING,
    CurrentListener,
    DigitTiming,
    ListenerCalibration,
    MotionEstimate,
    MotionSegment,
    MotionSegmenter,
)
from .calibration import calibrate_hand

__all__ = ["CurrentListener", "MotionEstimate", "MotionSegment", "MotionSegmenter", "ListenerCalibration",
           "DigitTiming", "calibrate_hand", "NOMINAL_TIMING"]
