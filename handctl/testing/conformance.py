"""The backend conformance kit, in the spirit of scikit-learn's ``check_estimator``.

:func:`check_backend` takes a factory ``make(seed) -> device`` that builds a fresh,
unopened device (with its own simulated world, emulator or bus) and checks what every
handctl backend promises: lifecycle order, idempotent open/close, typed errors when closed
or not enabled, unsupported and out-of-range commands refused, ``DeviceInfo`` consistent
with what ``read()`` returns, and bit-for-bit determinism under a seed. Built-in backends
run it in the test suite; third-party backends should too.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..clock import SimClock
from ..errors import CommandRangeError, NotEnabledError, NotOpenError, UnsupportedCommandError
from ..interfaces import INTERFACES
from ..types import (
    LATCHING_FAULTS,
    ArmState,
    CommandMode,
    DeviceInfo,
    DigitMotion,
    EMGChunk,
    FaultKind,
    FSRFrame,
    HandFault,
    HandState,
    ImageFrame,
    Pose,
    ProximityFrame,
)

__all__ = ["check_backend", "ConformanceReport", "frame_digest"]

FRAME_TYPES: dict[str, type[Any]] = {
    "ProximityArray": ProximityFrame,
    "PoseTracker": Pose,
    "EMGChannel": EMGChunk,
    "FSRBand": FSRFrame,
    "Camera": ImageFrame,
    "Hand": HandState,
    "Arm": ArmState,
}


@dataclass
class ConformanceReport:
    """What :func:`check_backend` verified (``passed``) and chose not to (``skipped``)."""

    backend: str
    interface: str
    passed: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)

    def __str__(self) -> str:
        return f"{self.backend} ({self.interface}): {len(self.passed)} checks passed, {len(self.skipped)} skipped"


def frame_digest(frame: Any) -> str:
    """A SHA-256 over every field of a frame (array bytes, dtypes, shapes, scalars)."""
    h = hashlib.sha256()

    def feed(value: Any) -> None:
        if isinstance(value, np.ndarray):
            h.update(str((value.dtype.str, value.shape)).encode())
            h.update(np.ascontiguousarray(value).tobytes())
        elif dataclasses.is_dataclass(value) and not isinstance(value, type):
            h.update(type(value).__name__.encode())
            for f in dataclasses.fields(value):
                h.update(f.name.encode())
                feed(getattr(value, f.name))
        elif isinstance(value, (list, tuple)):
            h.update(b"[")
            for v in value:
                feed(v)
            h.update(b"]")
        else:
            h.update(repr(value).encode())

    feed(frame)
    return h.hexdigest()


def _expect(exc: type[BaseException], what: str, fn: Callable[..., Any], *args: Any) -> None:
    try:
        fn(*args)
    except exc:
        return
    except Exception as other:
        raise AssertionError(f"{what}: expected {exc.__name__}, got {type(other).__name__}: {other}") from other
    raise AssertionError(f"{what}: expected {exc.__name__}, nothing was raised")


def _let_time_pass(device: Any, seconds: float) -> None:
    clock = getattr(device, "clock", None)
    if isinstance(clock, SimClock):
        clock.advance(seconds)


def _check_info(info: Any) -> DeviceInfo:
    assert isinstance(info, DeviceInfo), f"info must be a DeviceInfo, got {type(info).__name__}"
    assert info.interface in INTERFACES, f"info.interface {info.interface!r} is not one of {sorted(INTERFACES)}"
    assert info.backend, "info.backend must name the backend URL form"
    if info.interface == "Hand":
        assert info.digits, "a Hand must list its digits"
        assert info.command_modes, "a Hand must list at least one command mode"
        if CommandMode.DIGIT_VELOCITY in info.command_modes:
            assert "velocity" in info.limits, "a digit-velocity hand must give limits['velocity']"
            assert info.travel is not None and set(info.digits) <= set(info.travel.open_close_s), \
                "a digit-velocity hand must give every digit's travel times in info.travel (algorithms plan with them)"
        if CommandMode.JOINT_POSITION in info.command_modes:
            assert info.joints, "a joint-position hand must list its joints"
            missing = [j for j in info.joints if j not in info.limits]
            assert not missing, f"joint limits missing from info.limits: {missing}"
        if CommandMode.ASSIST_FORCE in info.command_modes:
            assert "assist_level" in info.limits, "an assist-force hand must give limits['assist_level']"
    if info.interface == "Arm":
        for name in (*_ARM_BOX, "velocity_m_s", "angular_velocity_rad_s"):
            assert name in info.limits, f"an Arm must give limits[{name!r}] (workspace box and speed limits)"
        assert "watchdog_s" in info.extra, "an Arm must give extra['watchdog_s']"
    return info


def _check_frame(info: DeviceInfo, frame: Any) -> None:  # frame: any of FRAME_TYPES
    expected = FRAME_TYPES[info.interface]
    assert isinstance(frame, expected), f"read() returned {type(frame).__name__}, expected {expected.__name__}"
    assert math.isfinite(frame.timestamp), f"frame timestamp must be finite, got {frame.timestamp!r}"
    n = len(info.channels)
    if isinstance(frame, ProximityFrame):
        assert len(frame) == n, f"ProximityFrame has {len(frame)} sensors, info.channels lists {n}"
        assert not np.any(frame.valid & ~np.isfinite(frame.distance_mm)), "a valid distance must be finite"
    elif isinstance(frame, FSRFrame):
        assert frame.n_channels == n, f"FSRFrame has {frame.n_channels} sensors, info.channels lists {n}"
        assert frame.n_samples >= 1, "an FSRFrame must hold at least one sample"
        assert frame.excitation_v.shape == (n,), "FSRFrame.excitation_v must give one Vin per sensor"
        if info.sample_rate_hz:
            assert abs(frame.sample_rate_hz - info.sample_rate_hz) < 1e-6 * info.sample_rate_hz, "block rate differs from info"
    elif isinstance(frame, EMGChunk):
        assert frame.n_channels == n, f"EMGChunk has {frame.n_channels} channels, info.channels lists {n}"
        assert frame.n_samples >= 1, "an EMGChunk must hold at least one sample"
        if info.sample_rate_hz:
            assert abs(frame.sample_rate_hz - info.sample_rate_hz) < 1e-6 * info.sample_rate_hz, "chunk rate differs from info"
    elif isinstance(frame, ImageFrame):
        if n == 3:
            assert frame.image.ndim == 3, "info lists 3 colour channels but the image is grey"
        w, h = info.extra.get("width"), info.extra.get("height")
        if isinstance(w, int) and isinstance(h, int):
            assert frame.image.shape[:2] == (h, w), f"image is {frame.image.shape[:2]}, info.extra says {(h, w)} (h, w)"
    elif isinstance(frame, ArmState):
        for name in ("position_m", "target_position_m"):
            p = getattr(frame, name)
            if np.all(np.isfinite(p)):
                for axis, box in enumerate(_ARM_BOX):
                    lo, hi = info.limits[box]
                    assert lo - 1e-9 <= p[axis] <= hi + 1e-9, f"ArmState.{name} {p} lies outside the workspace {box}"
    elif isinstance(frame, HandState):
        assert frame.digits == info.digits, f"HandState digits {frame.digits} differ from info.digits {info.digits}"
        if info.joints:
            assert frame.joint_angles_rad is not None and frame.joint_angles_rad.shape == (len(info.joints),), \
                "HandState.joint_angles_rad must have one angle per info.joints"


_ARM_BOX = ("x_m", "y_m", "z_m")
_IDENTITY_XYZW = np.array([0.0, 0.0, 0.0, 1.0])


def _arm_centre(info: DeviceInfo) -> np.ndarray:
    return np.array([(info.limits[b][0] + info.limits[b][1]) / 2 for b in _ARM_BOX])


def _arm_command(info: DeviceInfo) -> Callable[[Any], Any]:
    return lambda d: d.set_cartesian_target(_arm_centre(info), _IDENTITY_XYZW)


def _target_command(position: np.ndarray) -> Callable[[Any], Any]:
    return lambda d: d.set_cartesian_target(position, _IDENTITY_XYZW)


def _arm_out_of_range(info: DeviceInfo) -> list[tuple[str, Callable[[Any], Any]]]:
    cases: list[tuple[str, Callable[[Any], Any]]] = []
    for axis, box in enumerate(_ARM_BOX):
        for side, delta in ((0, -0.01), (1, 0.01)):
            p = _arm_centre(info)
            p[axis] = info.limits[box][side] + delta
            cases.append((f"target {box} {'below' if side == 0 else 'above'} the workspace", _target_command(p)))
    nan = _arm_centre(info)
    nan[0] = np.nan
    cases.append(("target position NaN", lambda d: d.set_cartesian_target(nan, _IDENTITY_XYZW)))
    cases.append(("orientation not a unit quaternion",
                  lambda d: d.set_cartesian_target(_arm_centre(info), np.array([0.0, 0.0, 0.0, 2.0]))))
    cases.append(("position of the wrong shape", lambda d: d.set_cartesian_target(np.zeros(2), _IDENTITY_XYZW)))
    return cases


def _check_arm(device: Any, info: DeviceInfo, report: ConformanceReport, timeout: float, reads: int) -> None:
    state = device.read(timeout=timeout)
    _check_frame(info, state)
    assert not device.is_enabled, "an arm must not be enabled by open()"
    _expect(NotEnabledError, "set_cartesian_target before enable()", _arm_command(info), device)
    report.passed.append("commands refused before enable()")
    device.stop()  # always accepted while open
    device.enable()
    device.enable()
    assert device.is_enabled, "is_enabled must be True after enable()"
    for what, bad in _arm_out_of_range(info):
        _expect(CommandRangeError, what, bad, device)
    report.passed.append("out-of-range targets raise CommandRangeError")
    _arm_command(info)(device)
    device.heartbeat()
    stamps = []
    for _ in range(reads):
        _let_time_pass(device, 0.02)
        device.heartbeat()
        state = device.read(timeout=timeout)
        _check_frame(info, state)
        stamps.append(state.timestamp)
    assert all(b >= a for a, b in zip(stamps, stamps[1:])), f"state timestamps went backwards: {stamps}"
    assert state.enabled, "ArmState.enabled must be True while enabled"
    assert np.allclose(state.target_position_m, _arm_centre(info)), "ArmState.target_position_m must be the set-point"
    report.passed.append("accepted targets; states match info")
    device.disable()
    assert not device.is_enabled, "is_enabled must be False after disable()"
    _let_time_pass(device, 0.02)
    assert not device.read(timeout=timeout).enabled, "ArmState.enabled must be False after disable()"
    _expect(NotEnabledError, "set_cartesian_target after disable()", _arm_command(info), device)
    report.passed.append("disable() holds and refuses commands")
    if isinstance(getattr(device, "clock", None), SimClock):
        device.enable()
        _arm_command(info)(device)
        _let_time_pass(device, 2.0 * float(info.extra["watchdog_s"]) + 0.01)
        state = device.read(timeout=timeout)
        assert not device.is_enabled and not state.enabled, "the watchdog must disable a silent arm"
        assert any(f.kind.value == "watchdog" for f in state.faults), "a watchdog expiry must be reported as a fault"
        report.passed.append("watchdog holds and reports a silent arm")
    else:
        report.skipped.append("watchdog (the device's clock is not a SimClock)")


def _valid_commands(info: DeviceInfo) -> dict[CommandMode, Callable[[Any], Any]]:
    commands: dict[CommandMode, Callable[[Any], Any]] = {}
    if CommandMode.DIGIT_VELOCITY in info.command_modes:
        v = info.limit("velocity")[1]
        commands[CommandMode.DIGIT_VELOCITY] = lambda d: d.move_digit(info.digits[0], DigitMotion.CLOSE, v, 0.1)
    if CommandMode.JOINT_POSITION in info.command_modes:
        mid = np.array([(info.limits[j][0] + info.limits[j][1]) / 2 for j in info.joints])
        commands[CommandMode.JOINT_POSITION] = lambda d: d.set_joint_positions(mid)
    if CommandMode.ASSIST_FORCE in info.command_modes:
        lo, hi = info.limit("assist_level")
        commands[CommandMode.ASSIST_FORCE] = lambda d: d.set_assist_level(lo + 0.5 * (hi - lo))
    return commands


def _long_motions(info: DeviceInfo) -> dict[CommandMode, Callable[[Any], Any]]:
    """Commands whose motion outlasts any watchdog: the slowest open (or close) of every
    digit, a joint target at one end of the range, half assistance."""
    commands = _valid_commands(info)
    if CommandMode.DIGIT_VELOCITY in info.command_modes:
        v = info.limit("velocity")[0]

        def slow(d: Any) -> None:
            state = d.read()
            for name in info.digits:  # away from whichever end the digit is nearer
                c = state.closure[state.digit(name)]
                d.move_digit(name, DigitMotion.OPEN if math.isfinite(c) and c > 0.5 else DigitMotion.CLOSE, v)
        commands[CommandMode.DIGIT_VELOCITY] = slow
    if CommandMode.JOINT_POSITION in info.command_modes:
        far = np.array([info.limits[j][0] + 0.95 * (info.limits[j][1] - info.limits[j][0]) for j in info.joints])
        commands[CommandMode.JOINT_POSITION] = lambda d: d.set_joint_positions(far)
    return commands


def _any_command(mode: CommandMode, info: DeviceInfo) -> Callable[[Any], Any]:
    if mode is CommandMode.DIGIT_VELOCITY:
        return lambda d: d.move_digit(info.digits[0], DigitMotion.CLOSE)
    if mode is CommandMode.JOINT_POSITION:
        return lambda d: d.set_joint_positions(np.zeros(len(info.joints)))
    return lambda d: d.set_assist_level(0.0)


def _out_of_range(info: DeviceInfo) -> list[tuple[str, Callable[[Any], Any]]]:
    cases: list[tuple[str, Callable[[Any], Any]]] = []
    if CommandMode.DIGIT_VELOCITY in info.command_modes:
        lo, hi = info.limit("velocity")
        cases.append(("velocity above the maximum", lambda d: d.move_digit(info.digits[0], DigitMotion.CLOSE, hi + 1)))
        cases.append(("velocity below the minimum", lambda d: d.move_digit(info.digits[0], DigitMotion.CLOSE, lo - 1)))
        cases.append(("velocity NaN", lambda d: d.move_digit(info.digits[0], DigitMotion.CLOSE, float("nan"))))
        cases.append(("unknown digit", lambda d: d.move_digit("no-such-digit", DigitMotion.CLOSE)))
        cases.append(("negative duration", lambda d: d.move_digit(info.digits[0], DigitMotion.CLOSE, hi, -1.0)))
    if CommandMode.JOINT_POSITION in info.command_modes:
        over = np.array([info.limits[j][1] + 0.5 for j in info.joints])
        under = np.array([info.limits[j][0] - 0.5 for j in info.joints])
        nan = np.array([(info.limits[j][0] + info.limits[j][1]) / 2 for j in info.joints])
        nan[-1] = np.nan
        cases.append(("joint beyond its limit", lambda d: d.set_joint_positions(over)))
        cases.append(("joint below its limit", lambda d: d.set_joint_positions(under)))
        cases.append(("joint target NaN", lambda d: d.set_joint_positions(nan)))
        cases.append(("wrong number of joints", lambda d: d.set_joint_positions(np.zeros(len(info.joints) + 1))))
    if CommandMode.ASSIST_FORCE in info.command_modes:
        lo, hi = info.limit("assist_level")
        cases.append(("assist level above the maximum", lambda d: d.set_assist_level(hi + 0.1)))
        cases.append(("assist level below the minimum", lambda d: d.set_assist_level(lo - 0.1)))
        cases.append(("assist level NaN", lambda d: d.set_assist_level(float("nan"))))
    return cases


def _trace(make: Callable[[int], Any], seed: int, reads: int, timeout: float) -> list[str]:
    device: Any = make(seed)
    digests = []
    with device:
        info = device.info
        if info.interface == "Hand":
            device.enable()
            commands = _valid_commands(info)
            for command in commands.values():
                command(device)
        if info.interface == "Arm":
            device.enable()
            _arm_command(info)(device)
        for _ in range(reads):
            if info.interface in ("Hand", "Arm"):
                _let_time_pass(device, 0.02)
            digests.append(frame_digest(device.read(timeout=timeout)))
    return digests


def check_backend(make: Callable[[int], Any], *, seed: int = 0, reads: int = 3, timeout: float = 2.0,
                  deterministic: bool = True) -> ConformanceReport:
    """Check a backend against the handctl contract.

    :param make: builds a **fresh, unopened** device for a seed (its own world or emulator).
    :param seed: seed for the determinism check.
    :param reads: frames read in each phase.
    :param timeout: s passed to every ``read()``.
    :param deterministic: also require that two devices made with the same seed give
        bit-identical frames (set False for drivers whose emulator runs on bus threads).
    :raises AssertionError: describing the first broken promise.
    """
    device: Any = make(seed)
    info = _check_info(device.info)
    report = ConformanceReport(info.backend, info.interface)
    protocol = INTERFACES[info.interface]
    assert isinstance(device, protocol), f"{type(device).__name__} does not implement {info.interface}"
    assert not device.is_open, "a new device must not be open: constructors do no I/O"
    report.passed.append("constructed closed, implements its interface")

    _expect(NotOpenError, "read() before open()", lambda: device.read(timeout=timeout))
    is_hand = info.interface == "Hand"
    is_arm = info.interface == "Arm"
    if is_arm:
        _expect(NotOpenError, "enable() before open()", device.enable)  # type: ignore[attr-defined]
        _expect(NotOpenError, "set_cartesian_target before open()", _arm_command(info), device)
    if is_hand:
        _expect(NotOpenError, "enable() before open()", device.enable)  # type: ignore[attr-defined]
        for mode, command in _valid_commands(info).items():
            _expect(NotOpenError, f"{mode.value} command before open()", command, device)
    report.passed.append("NotOpenError before open()")

    device.open()
    device.open()
    assert device.is_open, "is_open must be True after open()"
    report.passed.append("open() is idempotent")
    _check_info(device.info)

    try:
        if is_hand:
            _check_hand(device, info, report, timeout, reads)
        elif is_arm:
            _check_arm(device, info, report, timeout, reads)
        else:
            clock = getattr(device, "clock", None)
            started = math.inf

            def clock_moved() -> bool:
                return len(stamps) >= 2 and clock is not None and clock.now() > started

            stamps = []
            for _ in range(reads):
                frame = device.read(timeout=timeout)
                _check_frame(device.info, frame)
                stamps.append(frame.timestamp)
                if len(stamps) == 1 and clock is not None:
                    started = clock.now()  # time after the first frame: later reads must show it passing
            assert all(b >= a for a, b in zip(stamps, stamps[1:])), f"timestamps went backwards: {stamps}"
            # frames stamped with the device's clock must move on when that clock did (a stamp
            # stuck at open time would break every rate and latency computed from it)
            if clock_moved():
                assert stamps[-1] > stamps[0], f"timestamps must increase while the clock runs: {stamps}"
            frame = next(iter(device))  # type: ignore[call-overload]
            _check_frame(device.info, frame)
            report.passed.append(f"{reads + 1} frames match info; timestamps monotonic; iterator yields frames")
            # poll(): at once, None or the next frame (read(timeout=0) without the exception)
            polled = device.poll()  # type: ignore[attr-defined]
            if polled is not None:
                _check_frame(device.info, polled)
                assert polled.timestamp >= frame.timestamp, "poll() returned a frame older than the last read"
            report.passed.append("poll() returns None or a frame that matches info")
            if info.interface == "FSRBand":
                lo, hi = info.limit("excitation_v")
                band = info.extra["bands"][0]
                _expect(CommandRangeError, "set_excitation above the limit",
                        lambda: device.set_excitation(band, hi + 1.0))  # type: ignore[attr-defined]
                _expect(CommandRangeError, "set_excitation below the limit",
                        lambda: device.set_excitation(band, lo - 1.0))  # type: ignore[attr-defined]
                _expect(CommandRangeError, "set_excitation NaN",
                        lambda: device.set_excitation(band, float("nan")))  # type: ignore[attr-defined]
                _expect(CommandRangeError, "set_excitation to an unknown band",
                        lambda: device.set_excitation("no-such-band", lo))  # type: ignore[attr-defined]
                report.passed.append("set_excitation refuses out-of-range requests")
    finally:
        device.close()
    device.close()
    assert not device.is_open, "is_open must be False after close()"
    _expect(NotOpenError, "read() after close()", lambda: device.read(timeout=timeout))
    if not (is_hand or is_arm):
        _expect(NotOpenError, "poll() after close()", device.poll)  # type: ignore[attr-defined]
    if is_hand:
        assert not device.is_enabled, "is_enabled must be False after close()"
        for mode, command in _valid_commands(info).items():
            _expect(NotOpenError, f"{mode.value} command after close()", command, device)
        _expect(NotOpenError, "clear_faults() after close()", device.clear_faults)
    if is_arm:
        assert not device.is_enabled, "is_enabled must be False after close()"
        _expect(NotOpenError, "set_cartesian_target after close()", _arm_command(info), device)
    report.passed.append("close() is idempotent; NotOpenError after close()")

    with make(seed) as fresh:
        assert fresh.is_open, "`with` must open the device"
        if is_hand:
            # leaving the block while enabled and moving must disable the hand (a crashed script)
            fresh.enable()
            for command in _valid_commands(info).values():
                command(fresh)
        if is_arm:
            fresh.enable()
            _arm_command(info)(fresh)
    assert not fresh.is_open, "leaving `with` must close the device"
    if is_hand or is_arm:
        assert not fresh.is_enabled, "closing an enabled hand or arm must disable it"
    report.passed.append("context manager opens and closes")

    if deterministic:
        first, second = _trace(make, seed, reads, timeout), _trace(make, seed, reads, timeout)
        assert first == second, "two devices built with the same seed gave different frames"
        report.passed.append("same seed, bit-identical frames")
    else:
        report.skipped.append("determinism (deterministic=False)")
    return report


def _check_hand(device: Any, info: DeviceInfo, report: ConformanceReport, timeout: float, reads: int) -> None:
    state = device.read(timeout=timeout)
    _check_frame(info, state)
    assert not device.is_enabled, "a hand must not be enabled by open()"
    commands = _valid_commands(info)
    for mode, command in commands.items():
        _expect(NotEnabledError, f"{mode.value} command before enable()", command, device)
    report.passed.append("commands refused before enable()")
    device.stop()  # stop is always accepted while open
    device.enable()
    device.enable()
    assert device.is_enabled, "is_enabled must be True after enable()"
    for mode in CommandMode:
        if mode not in info.command_modes:
            _expect(UnsupportedCommandError, f"{mode.value} command on a hand without that mode",
                    _any_command(mode, info), device)
    report.passed.append("unsupported command modes raise UnsupportedCommandError")
    for what, bad in _out_of_range(info):
        _expect(CommandRangeError, what, bad, device)
    report.passed.append("out-of-range commands raise CommandRangeError")
    for command in commands.values():
        command(device)
        device.heartbeat()
    stamps = []
    for _ in range(reads):
        _let_time_pass(device, 0.02)
        state = device.read(timeout=timeout)
        _check_frame(info, state)
        stamps.append(state.timestamp)
    assert all(b >= a for a, b in zip(stamps, stamps[1:])), f"state timestamps went backwards: {stamps}"
    assert state.enabled, "HandState.enabled must be True while enabled"
    report.passed.append("accepted commands; states match info")
    device.disable()  # no stop() first: disable() itself must stop the digits
    assert not device.is_enabled, "is_enabled must be False after disable()"
    _let_time_pass(device, 0.02)
    assert not device.read(timeout=timeout).enabled, "HandState.enabled must be False after disable()"
    for mode, command in commands.items():
        _expect(NotEnabledError, f"{mode.value} command after disable()", command, device)
    report.passed.append("disable() stops and refuses commands")
    _check_latch_rule(device, info, report, timeout, commands)


def _check_latch_rule(device: Any, info: DeviceInfo, report: ConformanceReport, timeout: float,
                      commands: dict[CommandMode, Callable[[Any], Any]]) -> None:
    """The Hand latch rule (``Hand.clear_faults``), checked through a watchdog trip."""
    _expect(CommandRangeError, "clear_faults() of an unknown digit", device.clear_faults, ["no-such-digit"])
    device.clear_faults()
    state = device.read(timeout=timeout)
    bad = [f for f in state.latched if f.kind not in LATCHING_FAULTS]
    assert not bad, f"HandState.latched holds kinds that do not latch: {bad}"
    watchdog_s = info.extra.get("watchdog_s")
    if not isinstance(getattr(device, "clock", None), SimClock) or not isinstance(watchdog_s, (int, float)):
        report.skipped.append("latch rule through a watchdog trip (needs a SimClock and info.extra['watchdog_s'])")
        return
    device.enable()
    for command in _long_motions(info).values():  # still running when the watchdog expires
        command(device)
    events: list[HandFault] = []
    for _ in range(int(math.ceil(3 * watchdog_s / 0.02))):  # the loop hangs: no command, no heartbeat
        _let_time_pass(device, 0.02)
        state = device.read(timeout=timeout)
        events += [f for f in state.faults if f.kind == FaultKind.WATCHDOG]
    if not events and device.is_enabled and not np.any(np.isin(state.status, (1, 2))):
        # the motion ended before the watchdog expired (a fast joint-position hand): nothing to trip
        report.skipped.append("latch rule through a watchdog trip (the motion ended before the watchdog)")
        device.disable()
        return
    assert len(events) == 1, f"a watchdog trip must be reported once in HandState.faults, got {events}"
    assert [f.kind for f in state.latched_for(None)] == [FaultKind.WATCHDOG], \
        f"a watchdog trip must stay latched (HandState.latched) until acknowledged, got {state.latched}"
    assert not device.is_enabled and not state.enabled, "a watchdog trip must disable the hand"
    for mode, command in commands.items():
        _expect(NotEnabledError, f"{mode.value} command after a watchdog trip", command, device)
    assert device.read(timeout=timeout).latched_for(None), "a latched fault must be reported on every read"
    device.enable()
    assert not device.read(timeout=timeout).latched_for(None), "enable() must acknowledge a fault of the whole hand"
    device.clear_faults()
    device.disable()
    report.passed.append("latch rule: a watchdog trip is reported once, latched, disables; enable() acknowledges")

