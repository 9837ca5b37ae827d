"""The thesis's Experiment I in emulation: current-listener angle estimates vs true angles.

The thesis commanded 450 random pre-shapes and compared the listener's angle with a
Polhemus tracker on the thumb and index, with and without an object in the index's path
(Table 4.1: within-5-degree accuracy 80.5 % thumb, 91.8 % index; 64.5 % index with the
obstacle). Here the "tracker" is the emulator's true closure x range of motion, and every
digit is scored.

Set-up, all seeded: a unit whose travel times differ from Table 3.2 (``unit_variation``)
and whose every motion runs at a slightly different speed (``speed_jitter``); the listener
is first calibrated on it with 1.5x commands (:func:`~handctl.listener.calibrate_hand`,
median of three close/open pairs per digit),
then each trial gives every digit, with probability 3/4, an open or close command of
0.1..1.5 s at velocity 297 (timed exactly, like the driver's timed motions), waits for
the longest plus 0.6 s of rest, and scores each digit that moved. With ``obstacle="index"``
a compliant object (contact closure 0.35..0.75, give 0..0.1 closure at 30 % speed) stands
in the index's path; it is moved to a new random place only while the index is open.

With ``spurious`` digits the firmware also shows the thesis's "sporadic failure": bursts
of current while the digit rests and reports status 0.

The host talks to the firmware in-process through the codec (no bus): the driver over a
virtual bus gives the same frames but is slower to simulate.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np

from ...clock import SimClock
from ...drivers.robolimb import codec
from ...errors import ConfigError, SafetyFaultError
from ...listener import CurrentListener, ListenerCalibration, calibrate_hand
from ...sim.robolimb.firmware import Obstacle, RoboLimbFirmware
from ...types import CommandMode, DeviceInfo, DigitMotion, DigitStatus, HandState

__all__ = ["run_listener_experiment", "THESIS_WITHIN_5DEG"]

DIGITS = tuple(codec.DIGITS.values())
#: thesis Table 4.1, share of moves within 5 degrees
THESIS_WITHIN_5DEG: dict[str | None, dict[str, float]] = {None: {"thumb": 0.805, "index": 0.918}, "index": {"index": 0.645}}


class _FirmwareHost:
    """The minimal :class:`~handctl.interfaces.Hand` surface the calibration routine uses,
    talking to the firmware through the codec and feeding a listener."""

    def __init__(self, clock: SimClock, firmware: RoboLimbFirmware) -> None:
        self.clock = clock
        self.firmware = firmware
        self.listener: CurrentListener | None = None
        self._last: dict[int, tuple[float, codec.DigitFeedback]] = {}
        self.info = DeviceInfo(interface="Hand", backend="experiment", model="emulator", digits=DIGITS,
                               command_modes=frozenset({CommandMode.DIGIT_VELOCITY}), limits={"velocity": (10, 297)})
        self._stops: dict[str, Any] = {}

    def on_frame(self, arbitration_id: int, data: bytes) -> None:
        if not codec.FEEDBACK_BASE_ID < arbitration_id <= codec.FEEDBACK_BASE_ID + 6:
            return
        fb = codec.decode_feedback(arbitration_id, data)
        t = self.clock.now()
        self._last[fb.digit] = (t, fb)
        if self.listener is not None:
            self.listener.update(fb.name, t, int(fb.status), fb.current_a)

    def move_digit(self, digit: str, motion: DigitMotion, velocity: float | None = None,
                   duration_s: float | None = None) -> None:
        number = codec.DIGIT_NUMBERS[digit]
        old = self._stops.pop(digit, None)
        if old is not None:
            old.cancel()
        self.firmware.receive(*codec.encode_digit_command(number, motion, int(velocity or 297)))
        if duration_s is not None:
            self._stops[digit] = self.clock.call_later(
                duration_s, lambda: self.firmware.receive(*codec.encode_digit_command(number, DigitMotion.STOP,
                                                                                      codec.STOP_VELOCITY)))

    def heartbeat(self) -> None:
        pass

    def clear_faults(self, digits: object = None) -> None:
        pass  # no driver in between: nothing latches

    def read(self, timeout: float | None = None) -> HandState:
        now = self.clock.now()
        rows = [self._last.get(n) for n in codec.DIGITS]
        return HandState(
            timestamp=now, digits=DIGITS,
            status=np.array([r[1].status if r else DigitStatus.UNKNOWN for r in rows], dtype=np.uint8),
            current_a=np.array([r[1].current_a if r else math.nan for r in rows]),
            closure=np.full(len(DIGITS), math.nan),
            feedback_age_s=np.array([now - r[0] if r else math.nan for r in rows]))


def _in_process(seed: int, unit_variation: float, speed_jitter: float) -> tuple[Any, RoboLimbFirmware, SimClock, Any]:
    """Host and firmware linked through the codec, no bus; the host owns a listener."""
    clock = SimClock()
    host: _FirmwareHost | None = None

    def transmit(arbitration_id: int, data: bytes) -> None:
        assert host is not None
        host.on_frame(arbitration_id, data)

    firmware = RoboLimbFirmware(clock, transmit, seed=seed, unit_variation=unit_variation, speed_jitter=speed_jitter)
    host = _FirmwareHost(clock, firmware)
    firmware.start()
    return host, firmware, clock, None


def _through_driver(seed: int, unit_variation: float, speed_jitter: float) -> tuple[Any, RoboLimbFirmware, SimClock, Any]:
    """The real driver on the emulator over a virtual bus (``sim://robolimb``)."""
    from ...sim.robolimb.hand import SimRoboLimb
    from ...sim.world import SimWorld

    world = SimWorld(seed=seed)
    hand = SimRoboLimb(world=world, unit_variation=unit_variation, speed_jitter=speed_jitter, watchdog_s=1.0)
    hand.open()
    hand.enable()
    assert isinstance(world.clock, SimClock)
    return hand, hand.emulator.firmware, world.clock, hand


def run_listener_experiment(trials: int = 450, seed: int = 0, obstacle: str | None = None, *,
                            unit_variation: float = 0.03, speed_jitter: float = 0.02, calibrate: bool = True,
                            calibration_repeats: int = 3, spurious: Sequence[str] = (), spurious_rate_hz: float = 0.5,
                            via_driver: bool = False, digits: Sequence[str] = DIGITS,
                            progress: Callable[[Iterable[int], int, str], Iterable[int]] | None = None) -> dict[str, Any]:
    """Run Experiment I; returns per-digit ``mae_deg`` and ``within_5deg`` (see the module docstring).

    :param via_driver: run through ``sim://robolimb`` (the real driver over a virtual bus,
        scoring ``HandState.closure``); the driver stops stalled digits and refuses to drive
        them further into a stall, and such refused commands are counted per digit.
    :param progress: wraps the trial loop (``handctl.cli.common.progress``) to show a bar.
    :raises ValueError: for an unknown obstacle digit or a non-positive trial count.
    """
    if trials <= 0:
        raise ConfigError(f"trials must be positive, got {trials}")
    if obstacle is not None and obstacle not in DIGITS:
        raise ConfigError(f"obstacle must be one of {DIGITS} or None, got {obstacle!r}")
    make = _through_driver if via_driver else _in_process
    host, firmware, clock, driver = make(seed, unit_variation, speed_jitter)
    firmware.faults.spurious_digits = set(spurious)
    firmware.faults.spurious_rate_hz = spurious_rate_hz if spurious else 0.0
    calibration = calibrate_hand(host, clock=clock, repeats=calibration_repeats) if calibrate else ListenerCalibration.nominal()
    listener = CurrentListener(calibration)  # calibration leaves every digit fully open
    host.listener = listener
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0xE1]))
    errors: dict[str, list[float]] = {d: [] for d in digits}
    refused: dict[str, int] = {d: 0 for d in digits}
    trial_numbers: Iterable[int] = range(trials)
    if progress is not None:
        trial_numbers = progress(trial_numbers, trials, "listener trials")
    try:
        for _ in trial_numbers:
            if obstacle is not None and firmware.closure(obstacle) < 0.3:
                firmware.set_obstacle(obstacle, Obstacle(float(rng.uniform(0.35, 0.75)), give=float(rng.uniform(0.0, 0.1)),
                                                         give_rate=0.3))
            moved: list[str] = []
            longest = 0.0
            for d in DIGITS:
                go, close, duration = rng.random() < 0.75, rng.random() < 0.5, float(rng.uniform(0.1, 1.5))
                if not go:
                    continue
                try:
                    host.move_digit(d, DigitMotion.CLOSE if close else DigitMotion.OPEN, 297, duration)
                except SafetyFaultError:
                    refused[d] = refused.get(d, 0) + 1
                    continue
                moved.append(d)
                longest = max(longest, duration)
            end = clock.now() + longest + 0.6
            while clock.now() < end - 1e-9:  # a 50 Hz loop that keeps the driver's watchdog fed
                clock.advance(min(0.02, end - clock.now()))
                host.heartbeat()
            now = clock.now()
            for d in moved:
                if d in errors:
                    errors[d].append(abs(listener.angle_deg(d, now) - firmware.angle_deg(d)))
    finally:
        if driver is not None:
            driver.close()
        firmware.stop()
    result: dict[str, Any] = {"trials": trials, "seed": seed, "obstacle": obstacle, "digits": {},
                              "spurious": sorted(spurious), "via_driver": via_driver}
    for d, errs in errors.items():
        e = np.array(errs)
        result["digits"][d] = {"mae_deg": float(e.mean()) if e.size else None,
                               "within_5deg": float(np.mean(e <= 5.0)) if e.size else None, "moves": int(e.size)}
        if via_driver:
            result["digits"][d]["refused"] = refused[d]
    result["thesis_within_5deg"] = THESIS_WITHIN_5DEG.get(obstacle, {})
    result["calibration"] = {d: {"open_s": t.open_s, "close_s": t.close_s} for d, t in calibration.digits.items()}
    result["true_travel_s"] = {d: {"open_s": o, "close_s": c} for d, (o, c) in firmware.travel_s.items()}
    return result
