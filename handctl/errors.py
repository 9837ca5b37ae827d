"""The handctl exception tree.

Every error handctl raises derives from :class:`HandctlError` *and* from the builtin a
caller would naturally catch, so ``except TimeoutError`` or ``except ValueError`` keep
working in code that knows nothing about handctl (the pattern python-can uses for
``CanTimeoutError(CanError, TimeoutError)``). Errors raised while handling another one are
chained with ``raise ... from ...``.
"""

from __future__ import annotations

__all__ = [
    "HandctlError",
    "ConfigError",
    "BackendUnavailableError",
    "DeviceError",
    "DeviceTimeoutError",
    "DeviceNotFoundError",
    "ProtocolError",
    "DeviceStateError",
    "NotOpenError",
    "NotEnabledError",
    "UnsupportedCommandError",
    "CommandRangeError",
    "SafetyFaultError",
    "DataFileError",
]


class HandctlError(Exception):
    """Base class of every error raised by handctl."""


class ConfigError(HandctlError, ValueError):
    """A URL, option or configuration value is wrong.

    The message quotes the expected form, e.g. ``expected robolimb+can://<interface>/<channel>``.
    """


class BackendUnavailableError(HandctlError, ImportError):
    """A backend's optional dependency is not installed.

    :ivar extra: the ``pip install 'handctl[<extra>]'`` extra that provides it.
    """

    def __init__(self, message: str, *, extra: str | None = None, name: str | None = None) -> None:
        super().__init__(message, name=name)
        self.extra = extra


class DeviceError(HandctlError, OSError):
    """Communication with a device failed (bus, port, NACK, send error)."""


class DeviceTimeoutError(DeviceError, TimeoutError):
    """A device did not answer or deliver data within the requested time."""


class DeviceNotFoundError(DeviceError):
    """No device answered where one was expected (wrong id, absent chip, no adapter)."""


class ProtocolError(HandctlError, ValueError):
    """Bytes or a frame do not follow the device protocol (wrong id, length, CRC, field).

    Codecs raise this and nothing else for malformed input, so a receive loop can catch it,
    count the bad frame and carry on.
    """


class DeviceStateError(HandctlError, RuntimeError):
    """An operation is not allowed in the device's current lifecycle state."""


class NotOpenError(DeviceStateError):
    """The device is not open: call ``open()`` or use it as a context manager."""


class NotEnabledError(DeviceStateError):
    """An actuator was commanded before ``enable()`` (or after ``disable()``)."""


class UnsupportedCommandError(HandctlError, NotImplementedError):
    """The backend has no such command mode; ``DeviceInfo.command_modes`` lists the ones it has."""


class CommandRangeError(HandctlError, ValueError):
    """A command argument lies outside the device's limits.

    handctl never clamps a request silently: an out-of-range value raises this instead,
    and the message names the accepted range (``DeviceInfo.limits``).
    """


class SafetyFaultError(DeviceError):
    """A safety condition stopped the device (watchdog, lost feedback, stall, bus-off)."""


class DataFileError(HandctlError, ValueError):
    """A calibration, model, grip or recording file is invalid; the message names the file
    and the offending field."""
