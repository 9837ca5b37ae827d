"""handctl: drive assistive and prosthetic grasping hardware, or deterministic fakes of it.

Open a device from a URL, use it through its interface::

    import handctl

    with handctl.open_hand("sim://hand") as hand, handctl.open_emg("sim://emg", world=hand.world) as emg:
        hand.enable()
        chunk = emg.read()

``import handctl`` loads no hardware library and, besides numpy, nothing heavy: the backend
table, pydantic configuration models and entry points are imported when a device is first
opened or listed; each backend imports its own dependencies when it is opened.
"""

from __future__ import annotations

from typing import Any

from . import errors
from .clock import Clock, SimClock, WallClock
from .errors import (
    BackendUnavailableError,
    CommandRangeError,
    ConfigError,
    DeviceError,
    DeviceTimeoutError,
    HandctlError,
    NotEnabledError,
    NotOpenError,
    ProtocolError,
    UnsupportedCommandError,
)
from .interfaces import Camera, Device, EMGChannel, FSRBand, Hand, PoseTracker, ProximityArray, Sensor
from .types import (
    CommandMode,
    DeviceInfo,
    DigitMotion,
    DigitStatus,
    EMGChunk,
    FaultKind,
    FSRFrame,
    HandFault,
    HandState,
    ImageFrame,
    Pose,
    ProximityFrame,
)

__version__ = "0.1.0"

__all__ = [
    "__version__",
    "open", "open_hand", "open_proximity", "open_pose", "open_emg", "open_fsr", "open_camera", "backends",
    "Device", "Sensor", "Hand", "ProximityArray", "PoseTracker", "EMGChannel", "FSRBand", "Camera",
    "CommandMode", "DeviceInfo", "DigitMotion", "DigitStatus", "EMGChunk", "FaultKind", "FSRFrame", "HandFault",
    "HandState", "ImageFrame", "Pose", "ProximityFrame",
    "Clock", "SimClock", "WallClock",
    "errors", "HandctlError", "ConfigError", "BackendUnavailableError", "DeviceError", "DeviceTimeoutError",
    "NotOpenError", "NotEnabledError", "ProtocolError", "UnsupportedCommandError", "CommandRangeError",
]


def backends() -> list[Any]:
    """Every backend (:class:`handctl.registry.BackendSpec`): the built-in table, then entry points."""
    from .registry import backends as _backends

    return _backends()


def open_device(url: str, **kwargs: Any) -> Any:
    """Create and open the backend for ``url``; see :func:`handctl.registry.open_device`."""
    from .registry import open_device as _open_device

    return _open_device(url, **kwargs)


def open(url: str, *, do_not_open: bool = False, **kwargs: Any) -> Any:
    """Open any device from its URL (see ``handctl devices`` for the forms).

    :param do_not_open: construct only; call ``open()`` (or use ``with``) later.
    :param kwargs: backend arguments: ``world=`` / ``clock=`` for fakes, ``bus=``, ``clock=``...
    :raises ConfigError: unknown scheme or option. :raises BackendUnavailableError: missing extra.
    """
    return open_device(url, do_not_open=do_not_open, **kwargs)


def open_hand(url: str, **kwargs: Any) -> Hand:
    """Open a :class:`Hand` (``sim://hand``, ``robolimb+can://pcan/PCAN_USBBUS1``...)."""
    return open_device(url, interface="Hand", **kwargs)  # type: ignore[no-any-return]


def open_proximity(url: str, **kwargs: Any) -> ProximityArray:
    """Open a :class:`ProximityArray` (``sim://proximity``, ``vl6180x+i2c:///dev/i2c-1``...)."""
    return open_device(url, interface="ProximityArray", **kwargs)  # type: ignore[no-any-return]


def open_pose(url: str, **kwargs: Any) -> PoseTracker:
    """Open a :class:`PoseTracker` (``sim://pose``, ``t265://``...)."""
    return open_device(url, interface="PoseTracker", **kwargs)  # type: ignore[no-any-return]


def open_emg(url: str, **kwargs: Any) -> EMGChannel:
    """Open an :class:`EMGChannel` (``sim://emg``...)."""
    return open_device(url, interface="EMGChannel", **kwargs)  # type: ignore[no-any-return]


def open_fsr(url: str, **kwargs: Any) -> FSRBand:
    """Open an :class:`FSRBand` (``sim://fsr``, ``fsrband+serial:///dev/ttyACM0``...)."""
    return open_device(url, interface="FSRBand", **kwargs)  # type: ignore[no-any-return]


def open_camera(url: str, **kwargs: Any) -> Camera:
    """Open a :class:`Camera` (``sim://camera``, ``opencv://0``...)."""
    return open_device(url, interface="Camera", **kwargs)  # type: ignore[no-any-return]
