"""The device interfaces algorithms and user controllers are written against.

They are :class:`typing.Protocol` s: a class implements one by having the methods, with no
need to inherit (``isinstance`` checks work: they are runtime-checkable). The optional
base classes in :mod:`handctl.lifecycle` provide the shared lifecycle machinery.

Lifecycle, for every device: construct (no I/O) -> ``open()`` (communication up, state
readable) -> ``close()`` (idempotent). A :class:`Hand` (and an :class:`Arm`) additionally
needs ``enable()`` before it accepts motion commands; commanding a hand that is not enabled raises
:class:`~handctl.errors.NotEnabledError`. ``stop()`` is always accepted while open.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from types import TracebackType
from typing import Any, Protocol, TypeVar, runtime_checkable

from numpy.typing import ArrayLike

from .types import ArmState, DeviceInfo, DigitMotion, EMGChunk, FSRFrame, HandState, ImageFrame, Pose, ProximityFrame

__all__ = ["Device", "Sensor", "Hand", "ProximityArray", "PoseTracker", "EMGChannel", "FSRBand", "Camera", "Arm", "INTERFACES"]

FrameT_co = TypeVar("FrameT_co", covariant=True)
_D = TypeVar("_D", bound="Device")


@runtime_checkable
class Device(Protocol):
    """Lifecycle shared by every device."""

    @property
    def info(self) -> DeviceInfo:
        """Capabilities as data (channels, rates, digits, command modes, limits)."""
        ...

    @property
    def is_open(self) -> bool: ...

    def open(self) -> None:
        """Establish communication. Idempotent.

        :raises DeviceError: when the device cannot be reached.
        """
        ...

    def close(self) -> None:
        """Release the device (an actuator is stopped first). Idempotent, never raises for
        a device that is already closed."""
        ...

    def __enter__(self: _D) -> _D: ...

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None: ...


@runtime_checkable
class Sensor(Device, Protocol[FrameT_co]):
    """A device that delivers frames."""

    def read(self, timeout: float | None = None) -> FrameT_co:
        """Wait for the next frame and return it.

        :param timeout: s to wait at most; ``None`` waits as long as it takes.
        :raises DeviceTimeoutError: when no frame arrives in time.
        :raises NotOpenError: when the device is not open.
        """
        ...

    def poll(self) -> FrameT_co | None:
        """The next frame if one has already arrived, else ``None``, at once: what
        ``read(timeout=0)`` returns, with ``None`` where it would raise
        :class:`~handctl.errors.DeviceTimeoutError` (a loop that checks a device on every
        tick pays no exception for the ticks with nothing new).

        :raises NotOpenError: when the device is not open.
        """
        ...

    def __iter__(self) -> Iterator[FrameT_co]:
        """Frames until the device is closed."""
        ...


@runtime_checkable
class ProximityArray(Sensor[ProximityFrame], Protocol):
    """N distance sensors read together (e.g. 16 VL6180X on a hand); ``info.channels``
    names the sensors, ``info.units`` is ``"mm"``."""


@runtime_checkable
class PoseTracker(Sensor[Pose], Protocol):
    """A 6-D pose source (e.g. a RealSense T265 on the wrist)."""


@runtime_checkable
class EMGChannel(Sensor[EMGChunk], Protocol):
    """One or more EMG electrodes; ``read()`` returns the samples gathered since the last
    call (at least one), ``info.channels`` names the electrodes, ``info.sample_rate_hz``
    is the sampling rate."""


@runtime_checkable
class FSRBand(Sensor[FSRFrame], Protocol):
    """Force-sensitive-resistor bands for force myography; ``read()`` returns the samples
    gathered since the last call (at least one) as one :class:`~handctl.types.FSRFrame`
    block, cut where Vin changes or samples were lost; ``info.sample_rate_hz`` is the
    sampling rate."""

    def set_excitation(self, band: str, volts: float) -> None:
        """Set the excitation voltage Vin of ``band`` (one of ``info.extra["bands"]``).

        :raises CommandRangeError: outside ``info.limits["excitation_v"]``.
        """
        ...


@runtime_checkable
class Camera(Sensor[ImageFrame], Protocol):
    """An image source."""


@runtime_checkable
class Hand(Device, Protocol):
    """A hand, prosthesis or hand exoskeleton.

    One interface covers very different actuators through command modes
    (:class:`~handctl.types.CommandMode`): per-digit velocity commands (Robo-Limb), joint
    positions (Allegro) and an assistance level (SEM Glove). ``info.command_modes`` lists
    what a backend can do; the other commands raise
    :class:`~handctl.errors.UnsupportedCommandError`. Out-of-range arguments raise
    :class:`~handctl.errors.CommandRangeError`; nothing is clamped silently.
    """

    @property
    def is_enabled(self) -> bool: ...

    def enable(self) -> None:
        """Accept motion commands from now on (power the actuators). Idempotent.

        :raises NotOpenError: when not open.
        """
        ...

    def disable(self) -> None:
        """Stop every actuator and refuse further motion commands. Idempotent."""
        ...

    def read(self, timeout: float | None = None) -> HandState:
        """The newest state (status, current, closure...).

        :param timeout: s to wait for the first feedback after ``open()``.
        """
        ...

    def heartbeat(self) -> None:
        """Tell the watchdog the controlling loop is alive. Every command counts as one;
        call this in loops that hold a motion without sending new commands."""
        ...

    def stop(self, digits: Sequence[str] | None = None) -> None:
        """Stop ``digits`` (all when ``None``). Accepted whenever the hand is open, enabled or not."""
        ...

    def clear_faults(self, digits: Sequence[str] | None = None) -> None:
        """Acknowledge latched faults (``HandState.latched``): those of ``digits``, or every
        one, the whole hand's included, when ``None``. The fault reset of ros2_control and
        CiA 402 drives. The latch rule, the same on every backend:

        - every fault is reported once in ``HandState.faults``; the latching kinds
          (:data:`~handctl.types.LATCHING_FAULTS`) also stay in ``HandState.latched`` on
          every read until acknowledged; the hand has already been made safe;
        - STALL (digit): the digit was stopped; motion of it in the stalled direction raises
          :class:`~handctl.errors.SafetyFaultError` (``open_all``/``close_all`` skip it)
          until acknowledged; commanding it the other way ends the stall;
        - FEEDBACK_LOST / OVER_CURRENT (digit): the digit was stopped and every motion of it
          raises until acknowledged; a digit still without feedback stays latched;
        - WATCHDOG / BRIDGE (whole hand): every actuator was stopped and the hand disabled;
          ``enable()`` acknowledges them and resumes, ``clear_faults()`` acknowledges only.

        :raises NotOpenError: when not open. :raises CommandRangeError: unknown digit.
        """
        ...

    # -- CommandMode.DIGIT_VELOCITY ---------------------------------------------------
    def move_digit(
        self, digit: str, motion: DigitMotion, velocity: float | None = None, duration_s: float | None = None
    ) -> None:
        """Start ``digit`` opening, closing or stopping; returns at once.

        :param velocity: in device units within ``info.limits["velocity"]``; ``None`` is the maximum.
        :param duration_s: stop automatically after this many seconds (timed motion).
        """
        ...

    def open_all(self, velocity: float | None = None) -> None:
        """Open every digit (a backend sequences the thumb rotator as the hand needs)."""
        ...

    def close_all(self, velocity: float | None = None) -> None:
        """Close every digit."""
        ...

    # -- CommandMode.JOINT_POSITION ---------------------------------------------------
    def set_joint_positions(self, positions_rad: ArrayLike) -> None:
        """Move the joints toward ``positions_rad`` (one per ``info.joints``), radians,
        within each joint's ``info.limits["<joint>"]``."""
        ...

    # -- CommandMode.ASSIST_FORCE -----------------------------------------------------
    def set_assist_level(self, level: float) -> None:
        """Set the assistance level within ``info.limits["assist_level"]`` (0..1 of the
        device's maximum grasp assistance)."""
        ...


@runtime_checkable
class Arm(Device, Protocol):
    """A robot arm commanded in Cartesian space (a wrist pose set-point), e.g. an
    impedance-controlled manipulator carrying a hand.

    Same lifecycle as a :class:`Hand`: ``open()`` makes its state readable, ``enable()``
    makes it commandable; a command before ``enable()`` raises
    :class:`~handctl.errors.NotEnabledError`. ``info.limits`` gives the workspace box
    (``"x_m"``, ``"y_m"``, ``"z_m"``, base frame, m) and the speed limits
    (``"velocity_m_s"``, ``"angular_velocity_rad_s"``); a target outside the box raises
    :class:`~handctl.errors.CommandRangeError` (never clamped). A watchdog stops the arm
    (holds its pose) when neither a command nor a heartbeat arrives within
    ``info.extra["watchdog_s"]``.
    """

    @property
    def is_enabled(self) -> bool: ...

    def enable(self) -> None:
        """Accept Cartesian commands from now on; the set-point starts at the measured pose.

        :raises NotOpenError: when not open.
        """
        ...

    def disable(self) -> None:
        """Hold the current pose and refuse further commands. Idempotent."""
        ...

    def read(self, timeout: float | None = None) -> ArmState:
        """The newest measured and commanded pose."""
        ...

    def heartbeat(self) -> None:
        """Tell the watchdog the controlling loop is alive (every command counts as one)."""
        ...

    def stop(self) -> None:
        """Hold the pose the arm has now (the set-point becomes the measured pose).
        Accepted whenever the arm is open."""
        ...

    def set_cartesian_target(self, position_m: ArrayLike, orientation_xyzw: ArrayLike) -> None:
        """Move the end effector toward ``position_m`` (3,), m, and ``orientation_xyzw``
        (4,), a unit quaternion scalar last; returns at once.

        :raises CommandRangeError: a position outside the workspace box, a non-finite
            value, or a quaternion whose norm is not 1 (within 1e-6).
        :raises NotEnabledError: before ``enable()``.
        """
        ...


#: interface name -> Protocol, as used by ``DeviceInfo.interface`` and the backend table
INTERFACES: dict[str, type[Any]] = {
    "Hand": Hand,
    "ProximityArray": ProximityArray,
    "PoseTracker": PoseTracker,
    "EMGChannel": EMGChannel,
    "FSRBand": FSRBand,
    "Camera": Camera,
    "Arm": Arm,
}
