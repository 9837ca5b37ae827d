"""Optional base classes with the lifecycle machinery every backend needs.

They follow python-can's template-method pattern: public methods (``open``, ``read``,
``move_digit``...) check state and arguments, then call a small hook that a backend
implements (``_open``, ``_read``, ``_move_digit``...). Backends need not inherit from
these; the :mod:`handctl.interfaces` protocols are the contract.
"""

from __future__ import annotations

import collections
import math
import threading
from collections.abc import Iterator, Sequence
from types import TracebackType
from typing import Generic, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from .clock import Clock, WallClock
from .errors import (
    CommandRangeError,
    ConfigError,
    DeviceTimeoutError,
    NotEnabledError,
    NotOpenError,
    SafetyFaultError,
    UnsupportedCommandError,
)
from .types import LATCHING_FAULTS, ArmState, CommandMode, DeviceInfo, DigitMotion, FaultKind, HandFault, HandState

__all__ = ["DeviceBase", "SensorBase", "ActuatorBase", "HandBase", "ArmBase", "check_timeout", "DIAGNOSTIC_EVENTS_KEPT"]

#: latched faults of the whole hand that also disable it (enable() acknowledges them)
_DISABLING = frozenset({FaultKind.WATCHDOG, FaultKind.BRIDGE, FaultKind.OVER_CURRENT})
#: diagnostic fault events (corrupt frames, bus errors) kept between two reads; older ones
#: are dropped (and still counted in ``HandBase.fault_counts``). Safety events are never dropped.
DIAGNOSTIC_EVENTS_KEPT = 256

FrameT = TypeVar("FrameT")
_Self = TypeVar("_Self", bound="DeviceBase")


def check_timeout(timeout: float | None) -> float | None:
    """Validate a ``timeout`` argument (s, >= 0, or ``None``)."""
    if timeout is None:
        return None
    t = float(timeout)
    if not (t >= 0 and not math.isnan(t)):
        raise ConfigError(f"timeout must be None or a number of seconds >= 0, got {timeout!r}")
    return t


class DeviceBase:
    """Constructor does no I/O; ``open()``/``close()`` are idempotent; context manager.

    Subclasses implement ``_open()`` and ``_close()`` and set ``_info``.

    :param clock: time source; :class:`~handctl.clock.WallClock` by default.
    """

    _info: DeviceInfo

    def __init__(self, *, clock: Clock | None = None) -> None:
        self.clock: Clock = clock if clock is not None else WallClock()
        self._is_open = False

    @property
    def info(self) -> DeviceInfo:
        return self._info

    @property
    def is_open(self) -> bool:
        return self._is_open

    def open(self) -> None:
        if self._is_open:
            return
        self._open()
        self._is_open = True

    def close(self) -> None:
        if not self._is_open:
            return
        try:
            self._close()
        finally:
            self._is_open = False

    def _open(self) -> None:
        """Connect to the device (hook)."""

    def _close(self) -> None:
        """Release the device (hook); must not raise for a device that vanished."""

    def _require_open(self) -> None:
        if not self._is_open:
            raise NotOpenError(f"{self._info.backend} is not open: call open() or use it in a `with` block")

    def __enter__(self: _Self) -> _Self:
        self.open()
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "open" if self._is_open else "closed"
        return f"<{type(self).__name__} {self._info.backend} ({state})>"


class SensorBase(DeviceBase, Generic[FrameT]):
    """A device that delivers frames: implement ``_read(timeout)``."""

    def read(self, timeout: float | None = None) -> FrameT:
        self._require_open()
        return self._read(check_timeout(timeout))

    def _read(self, timeout: float | None) -> FrameT:
        raise NotImplementedError

    def poll(self) -> FrameT | None:
        """The next frame if one has already arrived, else ``None``, without waiting:
        ``read(timeout=0)`` with ``None`` where that raises :class:`DeviceTimeoutError`.

        :raises NotOpenError: when the device is not open.
        """
        self._require_open()
        return self._poll()

    def _poll(self) -> FrameT | None:
        """Hook for :meth:`poll`; a backend that can tell cheaply that nothing is there
        overrides it (and must return what ``_read(0.0)`` would)."""
        try:
            return self._read(0.0)
        except DeviceTimeoutError:
            return None

    def __iter__(self) -> Iterator[FrameT]:
        while self._is_open:
            yield self.read()


class ActuatorBase(DeviceBase):
    """The enable / disable / watchdog rules every actuator shares (hands and arms).

    A new device starts disabled; ``enable()`` engages it, ``disable()`` stops it first
    (``_stop_all``) and then releases it, ``close()`` disables before closing. Every
    accepted command and every :meth:`heartbeat` refreshes the watchdog's reference time
    ``_last_command_s`` (seconds on :attr:`clock`). Subclasses implement ``_stop_all`` and
    may override ``_enable``, ``_disable``, ``_catch_up`` and ``_on_enabled``.
    """

    def __init__(self, *, clock: Clock | None = None) -> None:
        super().__init__(clock=clock)
        self._is_enabled = False
        self._last_command_s = -math.inf

    @property
    def is_enabled(self) -> bool:
        return self._is_enabled

    def enable(self) -> None:
        """Accept motion commands (no-op when enabled).

        :raises NotOpenError: when not open.
        """
        self._require_open()
        self._catch_up()
        if self._is_enabled:
            return
        self._enable()
        self._on_enabled()
        self._is_enabled = True
        self._touch()

    def disable(self) -> None:
        """Stop every motion, then release the actuators (no-op when closed or disabled)."""
        if not self._is_open or not self._is_enabled:
            self._is_enabled = False
            return
        try:
            self._stop_all()
        finally:
            self._is_enabled = False
            self._disable()

    def close(self) -> None:
        if self._is_open:
            try:
                self.disable()
            finally:
                super().close()

    def heartbeat(self) -> None:
        """Refresh the watchdog without commanding anything.

        :raises NotOpenError: when not open.
        """
        self._require_open()
        self._catch_up()
        self._touch()

    def _enable(self) -> None:
        """Power / engage the actuators (hook)."""

    def _disable(self) -> None:
        """Unpower / release the actuators after they were stopped (hook)."""

    def _on_enabled(self) -> None:
        """Bookkeeping once ``_enable`` succeeded, before commands are accepted (hook)."""

    def _stop_all(self) -> None:
        """Stop every motion (the first step of ``disable``)."""
        raise NotImplementedError

    def _catch_up(self) -> None:
        """Bring a lazily simulated device up to now before the watchdog is refreshed (hook).

        Simulations that integrate on demand override this, so a watchdog expiry that
        already happened is applied before a heartbeat or command could erase it.
        """

    def _touch(self) -> None:
        self._last_command_s = self.clock.now()


class HandBase(ActuatorBase):
    """Lifecycle, validation and command-mode dispatch for hands.

    Subclasses implement ``_read``, ``_stop`` and the hooks of the modes they list in
    ``info.command_modes``: ``_move_digit``, ``_set_joint_positions``,
    ``_set_assist_level``; optionally ``_enable``/``_disable``/``_open_all``/``_close_all``.
    Every accepted command refreshes the watchdog (``_last_command_s``).
    """

    def __init__(self, *, clock: Clock | None = None) -> None:
        super().__init__(clock=clock)
        # the fault contract (see clear_faults): receive threads report, the caller reads
        self._fault_lock = threading.RLock()
        self._latched: dict[tuple[FaultKind, str | None], HandFault] = {}
        self._stall_dir: dict[str, DigitMotion] = {}
        self._safety_events: list[HandFault] = []
        self._diagnostic_events: collections.deque[HandFault] = collections.deque(maxlen=DIAGNOSTIC_EVENTS_KEPT)
        #: every fault reported since construction, by kind (diagnostic counters; never reset)
        self.fault_counts: collections.Counter[FaultKind] = collections.Counter()

    # -- lifecycle ---------------------------------------------------------------------
    def _on_enabled(self) -> None:
        """Enabling acknowledges the latched faults of the whole hand (a watchdog trip, a
        bridge reboot): they disabled it, and enabling again is the operator's decision to
        resume (digit faults need :meth:`clear_faults`)."""
        with self._fault_lock:
            for key in [k for k in self._latched if k[1] is None and not self._fault_persists(self._latched[k])]:
                del self._latched[key]

    def _stop_all(self) -> None:
        self._stop(self._info.digits)

    # -- state ---------------------------------------------------------------------------
    def read(self, timeout: float | None = None) -> HandState:
        self._require_open()
        return self._read(check_timeout(timeout))

    def _read(self, timeout: float | None) -> HandState:
        raise NotImplementedError

    # -- commands ------------------------------------------------------------------------
    def stop(self, digits: Sequence[str] | None = None) -> None:
        self._require_open()
        names = self._info.digits if digits is None else tuple(self._check_digit(d) for d in digits)
        self._stop(names)

    def _stop(self, digits: Sequence[str]) -> None:
        raise NotImplementedError

    def move_digit(
        self, digit: str, motion: DigitMotion, velocity: float | None = None, duration_s: float | None = None
    ) -> None:
        self._require_command(CommandMode.DIGIT_VELOCITY)
        name = self._check_digit(digit)
        try:
            m = DigitMotion(motion)
        except ValueError:
            raise CommandRangeError(f"motion must be a DigitMotion (STOP, CLOSE, OPEN), got {motion!r}") from None
        v = self._check_velocity(velocity)
        if duration_s is not None:
            duration_s = float(duration_s)
            if not (math.isfinite(duration_s) and duration_s > 0):
                raise CommandRangeError(f"duration_s must be a positive number of seconds or None, got {duration_s!r}")
        if m != DigitMotion.STOP:
            self._refuse_latched((name,), m)
        self._touch()
        self._move_digit(name, m, v, duration_s)
        if m != DigitMotion.STOP:
            self._leave_stall(name, m)

    def open_all(self, velocity: float | None = None) -> None:
        self._require_command(CommandMode.DIGIT_VELOCITY)
        v = self._check_velocity(velocity)
        self._refuse_latched(self._info.digits, DigitMotion.OPEN, skip_stalls=True)
        self._touch()
        self._open_all(v)
        for d in self._info.digits:
            self._leave_stall(d, DigitMotion.OPEN)

    def close_all(self, velocity: float | None = None) -> None:
        self._require_command(CommandMode.DIGIT_VELOCITY)
        v = self._check_velocity(velocity)
        self._refuse_latched(self._info.digits, DigitMotion.CLOSE, skip_stalls=True)
        self._touch()
        self._close_all(v)
        for d in self._info.digits:
            self._leave_stall(d, DigitMotion.CLOSE)

    # -- the fault contract ----------------------------------------------------------------
    def clear_faults(self, digits: Sequence[str] | None = None) -> None:
        """Acknowledge latched faults (the fault reset of ros2_control / CiA 402 drives).

        ``digits=None`` acknowledges every latched fault, the whole hand's included; a list
        acknowledges those digits' faults only. A fault whose cause is still present (a
        digit whose feedback has not come back) stays latched. Enabling is separate: a
        hand disabled by a fault of the whole hand needs ``enable()`` again.

        :raises NotOpenError: when not open. :raises CommandRangeError: unknown digit.
        """
        self._require_open()
        self._catch_up()
        names = set(self._info.digits if digits is None else (self._check_digit(d) for d in digits))
        with self._fault_lock:
            for key, fault in list(self._latched.items()):
                kind, digit = key
                if (digit is None and digits is not None) or (digit is not None and digit not in names):
                    continue
                if self._fault_persists(fault):
                    continue
                del self._latched[key]
                if kind == FaultKind.STALL and digit is not None:
                    self._stall_dir.pop(digit, None)

    def _report(self, kind: FaultKind, digit: str | None, detail: str, t: float | None = None,
                *, direction: DigitMotion | None = None) -> HandFault:
        """Record a fault (any thread): once as an event in the next ``HandState.faults``; a
        latching kind also latches until acknowledged (a STALL refuses ``direction``), and
        a latching fault of the whole hand disables it. The backend has already made the
        hand safe (stopped what the fault concerns) before it reports."""
        fault = HandFault(kind, self.clock.now() if t is None else t, digit, detail,
                          direction if kind == FaultKind.STALL else None)
        with self._fault_lock:
            self.fault_counts[kind] += 1
            if kind not in LATCHING_FAULTS:
                self._diagnostic_events.append(fault)
                return fault
            self._safety_events.append(fault)
            self._latch(fault)
        return fault

    def _latch(self, fault: HandFault, *, disable: bool = True) -> None:
        """Latch ``fault`` (any thread; no event: for backends that keep their own event list).
        A watchdog trip, bridge reboot or over-current of the whole hand disables it (a
        backend that disables the device itself, with the stops that takes, passes ``disable=False``)."""
        with self._fault_lock:
            self._latched.setdefault((fault.kind, fault.digit), fault)
            if fault.kind == FaultKind.STALL and fault.digit is not None and fault.motion is not None:
                self._stall_dir[fault.digit] = fault.motion
            if disable and fault.digit is None and fault.kind in _DISABLING:
                self._is_enabled = False

    def _latched_now(self) -> tuple[HandFault, ...]:
        """The faults latched now, oldest first (``HandState.latched``)."""
        with self._fault_lock:
            return tuple(sorted(self._latched.values(), key=lambda f: (f.timestamp, f.digit or "")))

    def _take_faults(self) -> tuple[tuple[HandFault, ...], tuple[HandFault, ...]]:
        """``(events since the last call, faults latched now)`` for the next ``HandState``."""
        with self._fault_lock:
            events = sorted((*self._safety_events, *self._diagnostic_events), key=lambda f: f.timestamp)
            self._safety_events.clear()
            self._diagnostic_events.clear()
        return tuple(events), self._latched_now()

    def _fault_persists(self, fault: HandFault) -> bool:
        """True when ``fault``'s cause is still present, so acknowledging cannot clear it (hook)."""
        return False

    def _blocked(self, digit: str, motion: DigitMotion) -> str | None:
        """Why the latch rule refuses ``motion`` of ``digit`` now, or ``None``."""
        with self._fault_lock:
            lost = self._latched.get((FaultKind.FEEDBACK_LOST, digit))
            if lost is not None:
                return f"{digit} lost its feedback ({lost}): refusing to move it; call clear_faults() once it reports again"
            over = self._latched.get((FaultKind.OVER_CURRENT, digit))
            if over is not None:
                return f"{digit} was stopped for over-current ({over}): call clear_faults([{digit!r}]) before moving it"
            if self._stall_dir.get(digit) == motion:
                way = "closing" if motion == DigitMotion.CLOSE else "opening"
                return (f"{digit} stalled while {way}: move it the other way, or call clear_faults([{digit!r}]) "
                        f"once the obstacle is gone, before driving it that way again")
        return None

    def _unblocked(self, digits: Sequence[str], motion: DigitMotion) -> tuple[str, ...]:
        """``digits`` that the latch rule lets move ``motion`` (an open_all/close_all skips the others)."""
        return tuple(d for d in digits if self._blocked(d, motion) is None)

    def _refuse_latched(self, digits: Sequence[str], motion: DigitMotion, *, skip_stalls: bool = False) -> None:
        for d in digits:
            why = self._blocked(d, motion)
            if why is not None and not (skip_stalls and self._stall_dir.get(d) == motion
                                        and (FaultKind.FEEDBACK_LOST, d) not in self._latched
                                        and (FaultKind.OVER_CURRENT, d) not in self._latched):
                raise SafetyFaultError(why)

    def _leave_stall(self, digit: str, motion: DigitMotion) -> None:
        """A digit commanded away from the stop it stalled against leaves it: the stall ends."""
        with self._fault_lock:
            if self._stall_dir.get(digit, motion) != motion:
                del self._stall_dir[digit]
                self._latched.pop((FaultKind.STALL, digit), None)

    def set_joint_positions(self, positions_rad: ArrayLike) -> None:
        self._require_command(CommandMode.JOINT_POSITION)
        q = np.asarray(positions_rad, dtype=np.float64)
        joints = self._info.joints
        if q.shape != (len(joints),):
            raise CommandRangeError(f"expected {len(joints)} joint positions (one per info.joints), got shape {q.shape}")
        for name, value in zip(joints, q):
            lo, hi = self._info.limits.get(name, (-math.inf, math.inf))
            if not (lo <= value <= hi):
                raise CommandRangeError(f"joint {name} target {value:.4f} rad is outside its limits [{lo:.4f}, {hi:.4f}] rad")
        self._touch()
        self._set_joint_positions(q.copy())

    def set_assist_level(self, level: float) -> None:
        self._require_command(CommandMode.ASSIST_FORCE)
        lo, hi = self._info.limit("assist_level")
        value = float(level)
        if not (lo <= value <= hi):
            raise CommandRangeError(f"assist level {level!r} is outside the device range [{lo}, {hi}]")
        self._touch()
        self._set_assist_level(value)

    def _move_digit(self, digit: str, motion: DigitMotion, velocity: float, duration_s: float | None) -> None:
        raise UnsupportedCommandError(f"{self._info.backend} has no digit velocity mode")

    def _open_all(self, velocity: float) -> None:
        for d in self._unblocked(self._info.digits, DigitMotion.OPEN):
            self._move_digit(d, DigitMotion.OPEN, velocity, None)

    def _close_all(self, velocity: float) -> None:
        for d in self._unblocked(self._info.digits, DigitMotion.CLOSE):
            self._move_digit(d, DigitMotion.CLOSE, velocity, None)

    def _set_joint_positions(self, positions_rad: np.ndarray) -> None:
        raise UnsupportedCommandError(f"{self._info.backend} has no joint position mode")

    def _set_assist_level(self, level: float) -> None:
        raise UnsupportedCommandError(f"{self._info.backend} has no assist force mode")

    # -- helpers -------------------------------------------------------------------------
    def _require_command(self, mode: CommandMode) -> None:
        self._require_open()
        # Before the enabled check: a lazily simulated hand may have tripped its watchdog
        # (and disabled itself) since the last call.
        self._catch_up()
        if mode not in self._info.command_modes:
            have = sorted(m.value for m in self._info.command_modes)
            raise UnsupportedCommandError(f"{self._info.backend} cannot take {mode.value} commands; it supports {have}")
        if not self._is_enabled:
            raise NotEnabledError(f"{self._info.backend} is not enabled: call enable() before commanding it")

    def _check_digit(self, digit: str) -> str:
        if digit not in self._info.digits:
            raise CommandRangeError(f"unknown digit {digit!r}; {self._info.backend} has {list(self._info.digits)}")
        return digit

    def _check_velocity(self, velocity: float | None) -> float:
        lo, hi = self._info.limit("velocity")
        if velocity is None:
            return hi
        v = float(velocity)
        if not (lo <= v <= hi):
            raise CommandRangeError(f"velocity {velocity!r} is outside the device range [{lo:g}, {hi:g}]")
        return v


#: DeviceInfo.limits keys of an arm's workspace box, in base-frame axis order
ARM_WORKSPACE_LIMITS = ("x_m", "y_m", "z_m")


class ArmBase(ActuatorBase):
    """Lifecycle and validation for Cartesian arms (the :class:`ActuatorBase` rules).

    Subclasses implement ``_read``, ``_stop`` and ``_set_cartesian_target``; optionally
    ``_enable`` (engage the controller, set-point at the measured pose), ``_disable`` and
    ``_catch_up``. ``set_cartesian_target`` checks the position against the workspace box
    ``info.limits["x_m"|"y_m"|"z_m"]`` and the quaternion's norm, and raises rather than
    clamping. Every accepted command refreshes the watchdog.
    """

    def _stop_all(self) -> None:
        self._catch_up()
        self._stop()

    def read(self, timeout: float | None = None) -> ArmState:
        self._require_open()
        self._catch_up()
        return self._read(check_timeout(timeout))

    def _read(self, timeout: float | None) -> ArmState:
        raise NotImplementedError

    def stop(self) -> None:
        self._require_open()
        self._catch_up()
        self._stop()

    def _stop(self) -> None:
        raise NotImplementedError

    def set_cartesian_target(self, position_m: ArrayLike, orientation_xyzw: ArrayLike) -> None:
        self._require_open()
        # before the enabled check: a simulated arm may have tripped its watchdog meanwhile
        self._catch_up()
        if not self._is_enabled:
            raise NotEnabledError(f"{self._info.backend} is not enabled: call enable() before commanding it")
        p, q = self._check_pose(position_m, orientation_xyzw)
        self._touch()
        self._set_cartesian_target(p, q)

    def _set_cartesian_target(self, position_m: np.ndarray, orientation_xyzw: np.ndarray) -> None:
        raise NotImplementedError

    def _check_pose(self, position_m: ArrayLike, orientation_xyzw: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        p = np.asarray(position_m, dtype=np.float64)
        q = np.asarray(orientation_xyzw, dtype=np.float64)
        if p.shape != (3,) or q.shape != (4,):
            raise CommandRangeError(f"expected position_m of shape (3,) and orientation_xyzw of shape (4,), "
                                    f"got {p.shape} and {q.shape}")
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
            raise CommandRangeError(f"target pose must be finite, got position {p} and orientation {q}")
        for axis, name in enumerate(ARM_WORKSPACE_LIMITS):
            lo, hi = self._info.limit(name)
            if not (lo <= p[axis] <= hi):
                raise CommandRangeError(f"target {name[0]} = {p[axis]:.4f} m is outside the workspace [{lo:.4f}, {hi:.4f}] m "
                                        f"of {self._info.backend} (info.limits[{name!r}])")
        norm = math.sqrt(float(q @ q))
        if abs(norm - 1.0) > 1e-6:
            raise CommandRangeError(f"orientation_xyzw must be a unit quaternion (norm 1 within 1e-6), got norm {norm:.9f}")
        return p.copy(), q / norm
