"""Optional base classes with the lifecycle machinery every backend needs.

They follow python-can's template-method pattern: public methods (``open``, ``read``,
``move_digit``...) check state and arguments, then call a small hook that a backend
implements (``_open``, ``_read``, ``_move_digit``...). Backends need not inherit from
these; the :mod:`handctl.interfaces` protocols are the contract.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from types import TracebackType
from typing import Generic, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from .clock import Clock, WallClock
from .errors import CommandRangeError, ConfigError, NotEnabledError, NotOpenError, UnsupportedCommandError
from .types import ArmState, CommandMode, DeviceInfo, DigitMotion, HandState

__all__ = ["DeviceBase", "SensorBase", "HandBase", "ArmBase", "check_timeout"]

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

    def __iter__(self) -> Iterator[FrameT]:
        while self._is_open:
            yield self.read()


class HandBase(DeviceBase):
    """Lifecycle, validation and command-mode dispatch for hands.

    Subclasses implement ``_read``, ``_stop`` and the hooks of the modes they list in
    ``info.command_modes``: ``_move_digit``, ``_set_joint_positions``,
    ``_set_assist_level``; optionally ``_enable``/``_disable``/``_open_all``/``_close_all``.
    Every accepted command refreshes the watchdog (``_last_command_s``).
    """

    def __init__(self, *, clock: Clock | None = None) -> None:
        super().__init__(clock=clock)
        self._is_enabled = False
        self._last_command_s = -math.inf

    @property
    def is_enabled(self) -> bool:
        return self._is_enabled

    # -- lifecycle ---------------------------------------------------------------------
    def enable(self) -> None:
        self._require_open()
        if self._is_enabled:
            return
        self._enable()
        self._is_enabled = True
        self._last_command_s = self.clock.now()

    def disable(self) -> None:
        if not self._is_open or not self._is_enabled:
            self._is_enabled = False
            return
        try:
            self._stop(self._info.digits)
        finally:
            self._is_enabled = False
            self._disable()

    def close(self) -> None:
        if self._is_open:
            try:
                self.disable()
            finally:
                super().close()

    def _enable(self) -> None:
        """Power actuators (hook)."""

    def _disable(self) -> None:
        """Unpower actuators after they were stopped (hook)."""

    # -- state ---------------------------------------------------------------------------
    def read(self, timeout: float | None = None) -> HandState:
        self._require_open()
        return self._read(check_timeout(timeout))

    def _read(self, timeout: float | None) -> HandState:
        raise NotImplementedError

    def heartbeat(self) -> None:
        self._require_open()
        self._catch_up()
        self._last_command_s = self.clock.now()

    def _catch_up(self) -> None:
        """Bring a lazily simulated hand up to now before the watchdog is refreshed (hook).

        Simulations that integrate on demand override this, so a watchdog expiry that
        already happened is applied before a heartbeat or command could erase it.
        """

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
        self._touch()
        self._move_digit(name, m, v, duration_s)

    def open_all(self, velocity: float | None = None) -> None:
        self._require_command(CommandMode.DIGIT_VELOCITY)
        v = self._check_velocity(velocity)
        self._touch()
        self._open_all(v)

    def close_all(self, velocity: float | None = None) -> None:
        self._require_command(CommandMode.DIGIT_VELOCITY)
        v = self._check_velocity(velocity)
        self._touch()
        self._close_all(v)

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
        for d in self._info.digits:
            self._move_digit(d, DigitMotion.OPEN, velocity, None)

    def _close_all(self, velocity: float) -> None:
        for d in self._info.digits:
            self._move_digit(d, DigitMotion.CLOSE, velocity, None)

    def _set_joint_positions(self, positions_rad: np.ndarray) -> None:
        raise UnsupportedCommandError(f"{self._info.backend} has no joint position mode")

    def _set_assist_level(self, level: float) -> None:
        raise UnsupportedCommandError(f"{self._info.backend} has no assist force mode")

    # -- helpers -------------------------------------------------------------------------
    def _touch(self) -> None:
        self._last_command_s = self.clock.now()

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


class ArmBase(DeviceBase):
    """Lifecycle and validation for Cartesian arms (the :class:`HandBase` rules).

    Subclasses implement ``_read``, ``_stop`` and ``_set_cartesian_target``; optionally
    ``_enable``/``_disable``/``_catch_up``. ``set_cartesian_target`` checks the position
    against the workspace box ``info.limits["x_m"|"y_m"|"z_m"]`` and the quaternion's
    norm, and raises rather than clamping. Every accepted command refreshes the watchdog.
    """

    def __init__(self, *, clock: Clock | None = None) -> None:
        super().__init__(clock=clock)
        self._is_enabled = False
        self._last_command_s = -math.inf

    @property
    def is_enabled(self) -> bool:
        return self._is_enabled

    def enable(self) -> None:
        self._require_open()
        self._catch_up()
        if self._is_enabled:
            return
        self._enable()
        self._is_enabled = True
        self._last_command_s = self.clock.now()

    def disable(self) -> None:
        if not self._is_open or not self._is_enabled:
            self._is_enabled = False
            return
        try:
            self._catch_up()
            self._stop()
        finally:
            self._is_enabled = False
            self._disable()

    def close(self) -> None:
        if self._is_open:
            try:
                self.disable()
            finally:
                super().close()

    def _enable(self) -> None:
        """Engage the controller, set-point at the measured pose (hook)."""

    def _disable(self) -> None:
        """Release the controller after the arm was stopped (hook)."""

    def _catch_up(self) -> None:
        """Bring a lazily simulated arm up to now (hook; see :meth:`HandBase._catch_up`)."""

    def read(self, timeout: float | None = None) -> ArmState:
        self._require_open()
        self._catch_up()
        return self._read(check_timeout(timeout))

    def _read(self, timeout: float | None) -> ArmState:
        raise NotImplementedError

    def heartbeat(self) -> None:
        self._require_open()
        self._catch_up()
        self._last_command_s = self.clock.now()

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
        self._last_command_s = self.clock.now()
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
