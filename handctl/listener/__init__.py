"""The Robo-Limb current listener: digit position from motor current (thesis section 3.4).

An algorithm package: it depends on :mod:`handctl.types` and :mod:`handctl.interfaces`
only, never on a driver or a fake.
"""

from .calibration import NOMINAL_TIMING, DigitTiming, ListenerCalibration, calibrate_hand
from .estimator import CurrentListener, MotionEstimate
from .segmentation import MotionSegment, MotionSegmenter

__all__ = ["CurrentListener", "MotionEstimate", "MotionSegment", "MotionSegmenter", "ListenerCalibration",
           "DigitTiming", "calibrate_hand", "NOMINAL_TIMING"]
