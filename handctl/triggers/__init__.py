"""Turning biosignals into discrete grasp commands.

Algorithms here depend only on :mod:`handctl.types` and :mod:`handctl.interfaces`.
"""

from .envelope import EnvelopeDetector, HysteresisTrigger, TriggerEvent
from .grip import EMGGripTrigger, GripCommand, GripTrigger, GripTriggerEvent, KeyboardEMGSimulator
from .sosstream import SOSStream

__all__ = ["EnvelopeDetector", "HysteresisTrigger", "TriggerEvent", "EMGGripTrigger", "GripCommand", "GripTrigger",
           "GripTriggerEvent", "KeyboardEMGSimulator", "SOSStream"]
