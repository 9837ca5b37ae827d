"""Minimal GPIO pin interfaces: outputs for chip-enable lines, inputs for interrupt lines.

handctl does not pick a GPIO library. Wire a pin of yours (gpiozero, libgpiod, RPi.GPIO,
a microcontroller bridge) to anything with ``set(high: bool)``, e.g. with gpiozero::

    from gpiozero import DigitalOutputDevice
    from handctl.drivers.i2c.gpio import FunctionPin

    ce = DigitalOutputDevice(17)
    pin = FunctionPin(lambda high: ce.on() if high else ce.off())
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

__all__ = ["OutputPin", "InputPin", "FunctionPin", "FunctionInputPin"]


@runtime_checkable
class OutputPin(Protocol):
    """A digital output (True = high)."""

    def set(self, high: bool) -> None:
        """Drive the pin high or low."""
        ...


@runtime_checkable
class InputPin(Protocol):
    """A digital input (e.g. a sensor's interrupt line)."""

    def is_high(self) -> bool:
        """The pin's level now."""
        ...


class FunctionPin:
    """An :class:`OutputPin` calling ``fn(high)``."""

    def __init__(self, fn: Callable[[bool], object]) -> None:
        self._fn = fn

    def set(self, high: bool) -> None:
        self._fn(bool(high))


class FunctionInputPin:
    """An :class:`InputPin` reading ``fn() -> bool``."""

    def __init__(self, fn: Callable[[], object]) -> None:
        self._fn = fn

    def is_high(self) -> bool:
        return bool(self._fn())
