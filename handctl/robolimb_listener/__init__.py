"""The Robo-Limb current listener (thesis section 3.4): digit closure from motor current.

Pure computation on the feedback stream (time, status byte, current), no I/O: the
Robo-Limb driver runs it to report ``HandState.closure``, and the calibration routine in
:mod:`handctl.listener` measures its times. It lives beside :mod:`handctl.robolimb_table`
(device knowledge both layers read) so that no driver imports an algorithm package.

**Segmentation.** Cutting one digit's motor-current stream into motions (thesis section 3.4.3).

A digit at rest draws exactly zero current, and two motions of one digit are at least
~500 ms apart, so a motion is the stretch between two runs of zero current (a reversal of
the status byte from closing to opening or back also ends one, for hosts that reverse a
digit without a pause). Within a
motion, current above a contact threshold means the digit pushes against something (an
obstacle or its end stop); that time is subtracted from the motion time to give the time
the digit actually moved.

**Estimate.** The current listener (thesis section 3.4): digit closure and angle from motor current.

The Robo-Limb has no position encoders. From each digit's feedback stream the listener
cuts out motions (:class:`MotionSegmenter`, in :mod:`.segment`), takes the time the digit moved
unobstructed, and moves its closure estimate by that time over the digit's calibrated
full-travel time (figure 3.8: time left to close + unobstructed time = full time). The
angle is closure x the digit's range of motion (section 3.4.4).

Beyond the thesis: a motion that ends pushing against an end stop snaps the estimate to
that end (an opening stall always means fully open, since nothing blocks opening; a
closing stall within ``snap_margin`` of closed means closed), which stops errors from
accumulating over many motions.
"""

from .estimate import CurrentListener, MotionEstimate
from .segment import MotionSegment, MotionSegmenter
from .timing import NOMINAL_TIMING, DigitTiming, ListenerCalibration
from .travel import SPEED_TRACKING, TravelTimeFilter

__all__ = ["MotionSegment", "MotionSegmenter", "DigitTiming", "ListenerCalibration", "NOMINAL_TIMING",
           "CurrentListener", "MotionEstimate", "TravelTimeFilter", "SPEED_TRACKING"]
