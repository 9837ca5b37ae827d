"""A minimal GPIO output-pin interface for chip-enable lines.

handctl does not pick a GPIO library. Wire a pin of yours (gpiozero, libgpiod, RPi.GPIO,
a microcontroller bridge) to anything with ``set(high: bool)``, e.g. with gpiozero::

    from gpiozero import DigitalOutputDevice
    from handctl.drivers.gpio import FunctionPin

    ce = DigitalOutputDevice(17)
    pin = FunctionPin(lambda high: ce.on() if high else ce.off())
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

__all__ = ["OutputPin", "FunctionPin"]


@runtime_checkable
class OutputPin(Protocol):
    """A digital output (True = high)."""

    def set(self, high: bool) -> None:
        """Drive the pin high or low."""
        ...


class FunctionPin:
    """An :class:`OutputPin` calling ``fn(high)``."""

    def __init__(self, fn: Callable[[bool], object]) -> None:
        self._fn = fn

    def set(self, high: bool) -> None:
        self._fn(bool(high))
