"""Turning biosignals into discrete grasp commands.

Algorithms here depend only on :mod:`handctl.types` and :mod:`handctl.interfaces`.
"""

from .envelope import EnvelopeDetector, HysteresisTrigger, TriggerEvent

__all__ = ["EnvelopeDetector", "HysteresisTrigger", "TriggerEvent"]
