"""Plain data exchanged between devices and algorithms.

Frames are small frozen dataclasses holding numpy arrays. Units are in field names
(``distance_mm``, ``current_a``), and every frame carries ``timestamp``: monotonic seconds
from the clock of the device that produced it. Arrays are made read-only on construction
so a frame handed to several consumers cannot be altered by one of them.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import CommandRangeError, ConfigError
from .robolimb_table import RANGE_DEG as _TABLE_RANGE_DEG
from .robolimb_table import TRAVEL_S as _TABLE_TRAVEL_S
from .robolimb_table import VELOCITY_MAX as _TABLE_V_MAX

__all__ = [
    "CommandMode",
    "DigitMotion",
    "DigitStatus",
    "FaultKind",
    "HandFault",
    "LATCHING_FAULTS",
    "DeviceInfo",
    "DigitTravel",
    "ProximityFrame",
    "Pose",
    "EMGChunk",
    "FSRFrame",
    "HandState",
    "ImageFrame",
    "ArmState",
    "frozen_array",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]


def frozen_array(values: Any, dtype: Any = np.float64, ndim: int | None = None, name: str = "array") -> NDArray[Any]:
    """Return ``values`` as a read-only numpy array of ``dtype`` (a copy when it must convert).

    :raises ValueError: when ``ndim`` is given and does not match.
    """
    arr = np.array(values, dtype=dtype, copy=True)
    if ndim is not None and arr.ndim != ndim:
        raise ConfigError(f"{name} must have {ndim} dimension(s), got shape {arr.shape}")
    arr.flags.writeable = False
    return arr


class CommandMode(str, enum.Enum):
    """How a :class:`~handctl.interfaces.Hand` can be commanded.

    A backend lists the modes it has in ``DeviceInfo.command_modes``; calling a command of
    another mode raises :class:`~handctl.errors.UnsupportedCommandError`.
    """

    #: per-digit open / close / stop at a velocity, optionally timed (Robo-Limb, i-Limb)
    DIGIT_VELOCITY = "digit_velocity"
    #: joint position targets in radians (Allegro-style multi-joint hands)
    JOINT_POSITION = "joint_position"
    #: an assistance level 0..1 (soft exoskeletons such as the SEM Glove)
    ASSIST_FORCE = "assist_force"


class DigitMotion(enum.IntEnum):
    """A digit command; values match the Robo-Limb CAN ``state`` byte."""

    STOP = 0
    CLOSE = 1
    OPEN = 2


class DigitStatus(enum.IntEnum):
    """Per-digit motion status; 0..4 match the Robo-Limb feedback ``status`` byte."""

    STOPPED = 0
    CLOSING = 1
    OPENING = 2
    STALLED_CLOSED = 3
    STALLED_OPEN = 4
    #: no feedback (never received, or lost beyond the backend's bound)
    UNKNOWN = 255

    def __str__(self) -> str:  # a name in logs and f-strings, not the raw byte (IntEnum prints 3 on 3.11+)
        return self.name


class FaultKind(str, enum.Enum):
    """What went wrong, as reported in ``HandState.faults``."""

    WATCHDOG = "watchdog"  # the controlling loop stopped refreshing commands
    FEEDBACK_LOST = "feedback_lost"  # no feedback frame within the bound
    STALL = "stall"  # a digit stalled against an obstacle or its end stop
    CORRUPT_FRAME = "corrupt_frame"  # a frame failed to decode
    BUS_ERROR = "bus_error"  # send failure, bus-off, port gone
    SENSOR = "sensor"  # an embedded sensor reported an error
    OVER_CURRENT = "over_current"  # a motor drew more than its bound and was stopped
    BRIDGE = "bridge"  # the device's serial bridge rebooted (its boot counter changed) or was lost: its state was reset

    def __str__(self) -> str:
        return self.value


#: the kinds that latch (``HandState.latched``) until acknowledged; see ``docs/lifecycle-and-safety.md``.
#: The others (corrupt frames, bus and sensor errors) are diagnostic events, reported once.
LATCHING_FAULTS: frozenset[FaultKind] = frozenset(
    {FaultKind.STALL, FaultKind.FEEDBACK_LOST, FaultKind.WATCHDOG, FaultKind.OVER_CURRENT, FaultKind.BRIDGE})


@dataclass(frozen=True)
class HandFault:
    """A typed fault. ``digit`` is ``None`` for faults of the whole device.

    :ivar kind: what went wrong.
    :ivar timestamp: s, on the hand's clock, when it happened (for a latched fault: when it latched).
    :ivar digit: the digit concerned, or ``None`` for the whole hand.
    :ivar detail: a human-readable explanation.
    :ivar motion: for a STALL, the motion that ran into the stop (the one the latch refuses).
    """

    kind: FaultKind
    timestamp: float
    digit: str | None = None
    detail: str = ""
    motion: DigitMotion | None = None

    @property
    def latching(self) -> bool:
        """True for the kinds in :data:`LATCHING_FAULTS`."""
        return self.kind in LATCHING_FAULTS

    def __str__(self) -> str:
        where = f" ({self.digit})" if self.digit else ""
        return f"{self.kind.value}{where} at {self.timestamp:.3f} s" + (f": {self.detail}" if self.detail else "")


@dataclass(frozen=True)
class DigitTravel:
    """How long a velocity-commanded hand's digits take to travel (the one digit-travel type).

    A hand without position encoders (the Robo-Limb) is pre-shaped by motion *time*: a digit
    moves at a rate proportional to the velocity command, so a closure change ``dc`` at
    velocity ``v`` takes ``dc * full_travel_s * v_max / v`` seconds. A hand gives its own in
    ``DeviceInfo.travel`` (the Robo-Limb: its listener calibration), so algorithms read it
    from the hand they drive; the default is the thesis's Table 3.2.

    :ivar open_close_s: digit -> (open_s, close_s), full travel at ``v_max``, s.
    :ivar v_max: the velocity command the times hold for (device units).
    :ivar range_deg: digit -> range of motion from fully open to fully closed, degrees.
    """

    open_close_s: Mapping[str, tuple[float, float]] = field(default_factory=lambda: _TABLE_TRAVEL_S)
    v_max: float = float(_TABLE_V_MAX)
    range_deg: Mapping[str, float] = field(default_factory=lambda: _TABLE_RANGE_DEG)

    def full_s(self, digit: str, motion: DigitMotion, velocity: float | None = None) -> float:
        """Seconds for a full open (``OPEN``) or close (``CLOSE``) of ``digit`` at ``velocity``.

        :raises KeyError: for an unknown digit. :raises CommandRangeError: for ``STOP``.
        """
        open_s, close_s = self.open_close_s[digit]
        v = self.v_max if velocity is None else float(velocity)
        if motion == DigitMotion.CLOSE:
            return close_s * self.v_max / v
        if motion == DigitMotion.OPEN:
            return open_s * self.v_max / v
        raise CommandRangeError("a stop command has no travel time: give CLOSE or OPEN")

    def seconds_for(self, digit: str, delta_closure: float, velocity: float | None = None) -> float:
        """Seconds to change ``digit``'s closure by ``delta_closure`` (sign = direction)."""
        motion = DigitMotion.CLOSE if delta_closure > 0 else DigitMotion.OPEN
        return abs(delta_closure) * self.full_s(digit, motion, velocity)

    def closure_change(self, digit: str, motion: DigitMotion, velocity: float, seconds: float) -> float:
        """Signed closure change of a free digit after ``seconds`` of ``motion``."""
        if motion == DigitMotion.STOP or seconds <= 0:
            return 0.0
        sign = 1.0 if motion == DigitMotion.CLOSE else -1.0
        return sign * seconds / self.full_s(digit, motion, velocity)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready view."""
        return {"v_max": self.v_max, "open_close_s": {d: list(t) for d, t in self.open_close_s.items()},
                "range_deg": dict(self.range_deg)}


@dataclass(frozen=True)
class DeviceInfo:
    """Capabilities of a device, as data, so algorithms never hard-code a layout.

    :ivar interface: ``"Hand"``, ``"ProximityArray"``, ``"PoseTracker"``, ``"EMGChannel"``,
        ``"FSRBand"``, ``"Camera"`` or ``"Arm"``.
    :ivar backend: the URL form of the backend, e.g. ``"sim://emg"``.
    :ivar model: the device model, e.g. ``"Touch Bionics Robo-Limb"``.
    :ivar channels: names of the values a sensor's ``read()`` returns, in order (sensor
        names, EMG channels, FSR sensors); for a hand, its digits.
    :ivar units: unit of the channel values (``"mm"``, ``"V"``, ``"m"``...).
    :ivar sample_rate_hz: nominal rate of new data (frames or samples per second).
    :ivar digits: a hand's digit names, in the order ``HandState`` arrays use.
    :ivar joints: a hand's joint names, in the order of ``HandState.joint_angles_rad``.
    :ivar command_modes: the :class:`CommandMode` s a hand accepts (empty for sensors).
    :ivar limits: named ``(low, high)`` ranges, e.g. ``{"velocity": (10, 297)}``; a
        command outside a range raises :class:`~handctl.errors.CommandRangeError`.
    :ivar serial_number: when the device reports one (``None`` before ``open()``).
    :ivar extra: backend-specific capabilities.
    :ivar travel: a velocity-mode hand's digit travel times (:class:`DigitTravel`), else ``None``.
    """

    interface: str
    backend: str
    model: str
    channels: tuple[str, ...] = ()
    units: str = ""
    sample_rate_hz: float | None = None
    digits: tuple[str, ...] = ()
    joints: tuple[str, ...] = ()
    command_modes: frozenset[CommandMode] = frozenset()
    limits: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    serial_number: str | None = None
    extra: Mapping[str, Any] = field(default_factory=dict)
    travel: DigitTravel | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "channels", tuple(self.channels))
        object.__setattr__(self, "digits", tuple(self.digits))
        object.__setattr__(self, "joints", tuple(self.joints))
        object.__setattr__(self, "command_modes", frozenset(CommandMode(m) for m in self.command_modes))
        object.__setattr__(self, "limits", MappingProxyType({k: (float(v[0]), float(v[1])) for k, v in self.limits.items()}))
        object.__setattr__(self, "extra", MappingProxyType(dict(self.extra)))

    def limit(self, name: str) -> tuple[float, float]:
        """The ``(low, high)`` range called ``name``.

        :raises KeyError: naming the limits the device has.
        """
        try:
            return self.limits[name]
        except KeyError:
            raise KeyError(f"{self.backend} has no limit {name!r}; it has {sorted(self.limits)}") from None

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready view (for ``handctl info --json``; ``travel`` only where there is one,
        so the headers of recordings made before it existed still match)."""
        out = {
            "interface": self.interface,
            "backend": self.backend,
            "model": self.model,
            "channels": list(self.channels),
            "units": self.units,
            "sample_rate_hz": self.sample_rate_hz,
            "digits": list(self.digits),
            "joints": list(self.joints),
            "command_modes": sorted(m.value for m in self.command_modes),
            "limits": {k: list(v) for k, v in sorted(self.limits.items())},
            "serial_number": self.serial_number,
            "extra": {k: v for k, v in sorted(self.extra.items())},
        }
        if self.travel is not None:
            out["travel"] = self.travel.to_dict()
        return out


@dataclass(frozen=True, eq=False)
class ProximityFrame:
    """One reading of every sensor of a proximity array.

    :ivar timestamp: s, when the frame was assembled.
    :ivar distance_mm: (N,) measured distance per sensor, mm; ``nan`` where not valid.
    :ivar valid: (N,) True where the distance is a real measurement.
    :ivar status: (N,) device status code per sensor (0 = valid; for the VL6180X the
        ``RESULT__RANGE_STATUS`` error code, 255 when the sensor did not answer).
    """

    timestamp: float
    distance_mm: FloatArray
    valid: BoolArray
    status: NDArray[np.uint8]

    def __post_init__(self) -> None:
        d = frozen_array(self.distance_mm, np.float64, 1, "distance_mm")
        v = frozen_array(self.valid, np.bool_, 1, "valid")
        s = frozen_array(self.status, np.uint8, 1, "status")
        if not (d.shape == v.shape == s.shape):
            raise ConfigError(f"distance_mm, valid and status must have one shape, got {d.shape}, {v.shape}, {s.shape}")
        object.__setattr__(self, "distance_mm", d)
        object.__setattr__(self, "valid", v)
        object.__setattr__(self, "status", s)

    def __len__(self) -> int:
        return int(self.distance_mm.shape[0])


@dataclass(frozen=True, eq=False)
class Pose:
    """A 6-D pose with its rates.

    Orientation is a unit quaternion in **scalar-last** order ``(x, y, z, w)``, the order
    of the T265 API and of ``scipy.spatial.transform.Rotation.from_quat``.

    :ivar timestamp: s.
    :ivar position_m: (3,) position, m, in the tracker's world frame.
    :ivar orientation_xyzw: (4,) unit quaternion, scalar last.
    :ivar velocity_m_s: (3,) linear velocity, m/s.
    :ivar angular_velocity_rad_s: (3,) angular velocity, rad/s.
    :ivar tracker_confidence: 0 failed, 1 low, 2 medium, 3 high.
    :ivar mapper_confidence: 0..3 as above (0 where the tracker has no mapper).
    :ivar confident: False when the tracker confidence is below the backend's threshold;
        such poses are delivered, flagged, never silently dropped.
    :ivar origin_reset: True when this pose starts a new world origin (the first pose after
        ``open()``, or tracking restarted, e.g. after a reconnect): positions before and
        after it are not in the same frame.
    """

    timestamp: float
    position_m: FloatArray
    orientation_xyzw: FloatArray
    velocity_m_s: FloatArray = field(default_factory=lambda: np.zeros(3))
    angular_velocity_rad_s: FloatArray = field(default_factory=lambda: np.zeros(3))
    tracker_confidence: int = 3
    mapper_confidence: int = 0
    confident: bool = True
    origin_reset: bool = False

    def __post_init__(self) -> None:
        for name, n in (("position_m", 3), ("orientation_xyzw", 4), ("velocity_m_s", 3), ("angular_velocity_rad_s", 3)):
            arr = frozen_array(getattr(self, name), np.float64, 1, name)
            if arr.shape != (n,):
                raise ConfigError(f"{name} must have shape ({n},), got {arr.shape}")
            object.__setattr__(self, name, arr)


@dataclass(frozen=True, eq=False)
class EMGChunk:
    """Consecutive EMG samples.

    :ivar timestamp: s, time of the **first** sample.
    :ivar samples_v: (n_samples, n_channels) volts at the electrode (after amplifier gain
        is removed).
    :ivar sample_rate_hz: sampling rate; sample ``i`` is at ``timestamp + i / sample_rate_hz``.
    """

    timestamp: float
    samples_v: FloatArray
    sample_rate_hz: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "samples_v", frozen_array(self.samples_v, np.float64, 2, "samples_v"))
        if not self.sample_rate_hz > 0:
            raise ConfigError(f"sample_rate_hz must be positive, got {self.sample_rate_hz!r}")

    @property
    def n_samples(self) -> int:
        return int(self.samples_v.shape[0])

    @property
    def n_channels(self) -> int:
        return int(self.samples_v.shape[1])

    @property
    def duration_s(self) -> float:
        return self.n_samples / self.sample_rate_hz

    def sample_times(self) -> FloatArray:
        """(n_samples,) time of every sample, s."""
        return self.timestamp + np.arange(self.n_samples) / self.sample_rate_hz


@dataclass(frozen=True, eq=False)
class FSRFrame:
    """Consecutive readings of every force-sensitive resistor of one or more sensor bands.

    A block, as :class:`EMGChunk` is: the samples a device delivered at once, all taken at
    the same excitation (a backend starts a new block where Vin changes, or where samples
    were lost, so sample ``i`` is always at ``timestamp + i / sample_rate_hz``).

    :ivar timestamp: s, time of the **first** sample.
    :ivar voltage_v: (n_samples, n_channels) amplifier output per sample and sensor, V.
    :ivar excitation_v: (n_channels,) excitation voltage Vin feeding each sensor's
        amplifier over the whole block, V (sensors of one band share their band's Vin).
    :ivar sample_rate_hz: sampling rate, Hz (> 0).
    """

    timestamp: float
    voltage_v: FloatArray
    excitation_v: FloatArray
    sample_rate_hz: float

    def __post_init__(self) -> None:
        v = frozen_array(self.voltage_v, np.float64, 2, "voltage_v")
        e = frozen_array(self.excitation_v, np.float64, 1, "excitation_v")
        if v.shape[1:] != e.shape:
            raise ConfigError(f"voltage_v (n_samples, n_channels) and excitation_v (n_channels,) disagree on the "
                              f"channels: shapes {v.shape} and {e.shape}")
        if v.shape[0] < 1:
            raise ConfigError("an FSRFrame holds at least one sample")
        if not self.sample_rate_hz > 0:
            raise ConfigError(f"sample_rate_hz must be positive, got {self.sample_rate_hz!r}")
        object.__setattr__(self, "voltage_v", v)
        object.__setattr__(self, "excitation_v", e)

    @property
    def n_samples(self) -> int:
        return int(self.voltage_v.shape[0])

    @property
    def n_channels(self) -> int:
        return int(self.voltage_v.shape[1])

    @property
    def duration_s(self) -> float:
        """n_samples / sample_rate_hz, s."""
        return self.n_samples / self.sample_rate_hz

    @property
    def last_timestamp(self) -> float:
        """Time of the newest (last) sample, s."""
        return self.timestamp + (self.n_samples - 1) / self.sample_rate_hz

    def sample_times(self) -> FloatArray:
        """(n_samples,) time of every sample, s."""
        return self.timestamp + np.arange(self.n_samples) / self.sample_rate_hz


@dataclass(frozen=True, eq=False)
class HandState:
    """What a hand reports about itself. Arrays are per digit, in ``digits`` order.

    Values a hand cannot report are ``nan`` (or ``None`` for whole fields).

    :ivar timestamp: s, newest information in the state.
    :ivar digits: digit names.
    :ivar status: (n_digits,) :class:`DigitStatus` codes.
    :ivar current_a: (n_digits,) motor current, A.
    :ivar closure: (n_digits,) estimated closure, 0 fully open .. 1 fully closed.
    :ivar feedback_age_s: (n_digits,) age of the newest feedback per digit, s.
    :ivar joint_angles_rad: (n_joints,) joint angles for hands that have them, else ``None``.
    :ivar force_n: (n_digits,) fingertip force where measured (SEM Glove), N.
    :ivar assist_level: current assistance level 0..1 for assist-force hands.
    :ivar enabled: whether the hand accepts commands.
    :ivar faults: fault events raised since the previous ``read()``, each reported once,
        oldest first (diagnostic events may be dropped on a flood, safety events never are).
    :ivar latched: the faults in force now (:data:`LATCHING_FAULTS` kinds), reported on every
        ``read()`` until they are acknowledged with ``Hand.clear_faults()`` (or ``enable()`` for
        faults of the whole hand); see the latch rule in ``docs/lifecycle-and-safety.md``.
    """

    timestamp: float
    digits: tuple[str, ...]
    status: NDArray[np.uint8]
    current_a: FloatArray
    closure: FloatArray
    feedback_age_s: FloatArray | None = None
    joint_angles_rad: FloatArray | None = None
    force_n: FloatArray | None = None
    assist_level: float | None = None
    enabled: bool = False
    faults: tuple[HandFault, ...] = ()
    latched: tuple[HandFault, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.digits)
        object.__setattr__(self, "digits", tuple(self.digits))
        for name, dtype in (("status", np.uint8), ("current_a", np.float64), ("closure", np.float64),
                            ("feedback_age_s", np.float64), ("force_n", np.float64)):
            value = getattr(self, name)
            if value is None:
                continue
            arr = frozen_array(value, dtype, 1, name)
            if arr.shape != (n,):
                raise ConfigError(f"{name} must have one value per digit ({n}), got shape {arr.shape}")
            object.__setattr__(self, name, arr)
        if self.joint_angles_rad is not None:
            object.__setattr__(self, "joint_angles_rad", frozen_array(self.joint_angles_rad, np.float64, 1, "joint_angles_rad"))
        object.__setattr__(self, "faults", tuple(self.faults))
        object.__setattr__(self, "latched", tuple(self.latched))

    def status_of(self, name: str) -> DigitStatus:
        """Status of digit ``name`` as a :class:`DigitStatus`. :raises KeyError: unknown digit."""
        return _digit_status(int(self.status[self.digit(name)]))

    def status_names(self) -> tuple[str, ...]:
        """Every digit's status as a name (``"STALLED_CLOSED"``), in ``digits`` order."""
        return tuple(_digit_status(int(s)).name for s in self.status)

    def latched_for(self, digit: str | None) -> tuple[HandFault, ...]:
        """The latched faults of ``digit`` (``None``: those of the whole hand)."""
        return tuple(f for f in self.latched if f.digit == digit)

    def stalled(self, digit: str, motion: DigitMotion) -> bool:
        """True when a STALL latched on ``digit`` refuses ``motion`` (the digit rests against that stop)."""
        return any(f.kind == FaultKind.STALL and f.motion == motion for f in self.latched_for(digit))

    def __repr__(self) -> str:
        def floats(a: Any) -> str:
            return "None" if a is None else "[" + ", ".join(f"{float(v):.4g}" for v in a) + "]"

        status = ", ".join(f"{d}={s}" for d, s in zip(self.digits, self.status_names()))
        parts = [f"t={self.timestamp:.3f} s", f"status=({status})", f"current_a={floats(self.current_a)}",
                 f"closure={floats(self.closure)}", f"enabled={self.enabled}"]
        if self.joint_angles_rad is not None:
            parts.append(f"joint_angles_rad={floats(self.joint_angles_rad)}")
        if self.force_n is not None:
            parts.append(f"force_n={floats(self.force_n)}")
        if self.assist_level is not None:
            parts.append(f"assist_level={self.assist_level:.3f}")
        parts.append("faults=[" + "; ".join(str(f) for f in self.faults) + "]")
        parts.append("latched=[" + "; ".join(str(f) for f in self.latched) + "]")
        return "HandState(" + ", ".join(parts) + ")"

    __str__ = __repr__

    def digit(self, name: str) -> int:
        """Index of digit ``name`` in the arrays.

        :raises KeyError: naming the digits the hand has.
        """
        try:
            return self.digits.index(name)
        except ValueError:
            raise KeyError(f"no digit {name!r}; digits are {self.digits}") from None


def _digit_status(code: int) -> DigitStatus:
    try:
        return DigitStatus(code)
    except ValueError:
        return DigitStatus.UNKNOWN


@dataclass(frozen=True, eq=False)
class ImageFrame:
    """A camera image.

    :ivar timestamp: s.
    :ivar image: (H, W, 3) uint8 BGR (OpenCV order) or (H, W) uint8 grey.
    """

    timestamp: float
    image: NDArray[np.uint8]

    def __post_init__(self) -> None:
        img = frozen_array(self.image, np.uint8, None, "image")
        if img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] != 3):
            raise ConfigError(f"image must be (H, W) or (H, W, 3), got shape {img.shape}")
        object.__setattr__(self, "image", img)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(int(s) for s in self.image.shape)


@dataclass(frozen=True, eq=False)
class ArmState:
    """What an :class:`~handctl.interfaces.Arm` reports: its measured and commanded wrist pose.

    Orientations are unit quaternions, scalar last ``(x, y, z, w)`` as in :class:`Pose`.
    Values a backend cannot measure (an arm behind a one-way stream) are ``nan``.

    :ivar timestamp: s.
    :ivar position_m: (3,) measured end-effector position in the arm's base frame, m.
    :ivar orientation_xyzw: (4,) measured end-effector orientation.
    :ivar velocity_m_s: (3,) measured linear velocity, m/s.
    :ivar angular_velocity_rad_s: (3,) measured angular velocity, rad/s.
    :ivar target_position_m: (3,) the Cartesian set-point in force, m.
    :ivar target_orientation_xyzw: (4,) the orientation set-point in force.
    :ivar enabled: whether the arm accepts commands.
    :ivar faults: fault events since the previous ``read()`` (``digit`` is ``None``).
    """

    timestamp: float
    position_m: FloatArray
    orientation_xyzw: FloatArray
    velocity_m_s: FloatArray
    angular_velocity_rad_s: FloatArray
    target_position_m: FloatArray
    target_orientation_xyzw: FloatArray
    enabled: bool = False
    faults: tuple[HandFault, ...] = ()

    def __post_init__(self) -> None:
        for name, n in (("position_m", 3), ("orientation_xyzw", 4), ("velocity_m_s", 3), ("angular_velocity_rad_s", 3),
                        ("target_position_m", 3), ("target_orientation_xyzw", 4)):
            arr = frozen_array(getattr(self, name), np.float64, 1, name)
            if arr.shape != (n,):
                raise ConfigError(f"{name} must have shape ({n},), got {arr.shape}")
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "faults", tuple(self.faults))
