"""Touch Bionics Robo-Limb / i-Limb over CAN.

:mod:`~handctl.drivers.robolimb.codec` holds the frame layouts as pure functions (no
python-can needed); :mod:`~handctl.drivers.robolimb.driver` is the ``robolimb+can``
backend :class:`RoboLimbHand`, which imports python-can only when it is opened.
"""

from .codec import DIGITS, DigitCommand, DigitFeedback, QuickGrip
from .driver import RoboLimbConfig, RoboLimbHand

__all__ = ["DIGITS", "DigitCommand", "DigitFeedback", "QuickGrip", "RoboLimbConfig", "RoboLimbHand"]
