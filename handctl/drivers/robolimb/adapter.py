"""The Robo-Limb driver's edges: the CAN adapter (opening hints, the Notifier's listener)
and the closure estimator it is given.

Kept apart from :mod:`~handctl.drivers.robolimb.driver` (commands and state) and
:mod:`~handctl.drivers.robolimb.safety` (the safety service).
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ...types import FaultKind

__all__ = ["ClosureEstimator", "NotifierListener", "can_open_hint"]


class ClosureEstimator(Protocol):
    """What the driver feeds every feedback sample to and asks for ``HandState.closure``
    (the hand has no position encoders). :class:`~handctl.robolimb_listener.CurrentListener`
    is the default; inject another with ``RoboLimbHand(estimator=...)``."""

    def update(self, digit: str, t: float, status: int, current_a: float) -> object: ...

    def closures(self, digits: tuple[str, ...], t: float | None = None) -> NDArray[np.float64]: ...


def can_open_hint(interface: str, channel: str, exc: BaseException) -> str:
    """One line saying what to do when python-can cannot open ``interface``/``channel``."""
    errno = getattr(exc, "errno", None)
    text = (getattr(exc, "strerror", None) or str(exc) or type(exc).__name__).rstrip(".")
    if interface == "socketcan":
        return (f"{text}: no SocketCAN interface {channel!r} is up; bring it up with "
                f"`sudo ip link set {channel} up type can bitrate 1000000` (list them with `ip -br link show type can`)")
    if interface == "pcan":
        return (f"{text}: install the PEAK PCAN driver and the PCANBasic library (Linux: peak-linux-driver and "
                "libpcanbasic from peak-system.com; Windows: PCANBasic.dll), then check the channel name, e.g. PCAN_USBBUS1")
    if interface == "virtual":
        return text
    return f"{text}{f' (errno {errno})' if errno and str(errno) not in text else ''}: check the python-can interface name and channel"


class NotifierListener:
    """What the driver gives ``can.Notifier``: its frames go to ``on_message``; an error from
    ``bus.recv`` is recorded and the receive thread carries on (a plain callback has no
    ``on_error``, and python-can then lets the error end the thread: feedback would be lost
    for good after one transient adapter error)."""

    #: pause after a receive error so a dead adapter does not spin the thread, s
    ERROR_BACKOFF_S = 0.01

    def __init__(self, hand: Any) -> None:
        self._hand = hand

    def __call__(self, msg: Any) -> None:
        self._hand.on_message(msg)

    def on_error(self, exc: Exception) -> None:
        self._hand._fault(FaultKind.BUS_ERROR, None, f"receive failed: {type(exc).__name__}: {exc}")
        self._hand.clock.sleep(self.ERROR_BACKOFF_S)
