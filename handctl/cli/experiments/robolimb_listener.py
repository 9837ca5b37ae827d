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

That is the ``ideal`` emulation profile. The ``thesis`` profile
(:mod:`handctl.sim.robolimb.profile`) instead runs the pre-shape step of a random Table 3.1
grip per trial, from whatever pose the hand is in, scores every digit it commanded, and
turns on battery and load-dependent speed, 5 % per-motion speed variation, coasting after a
stop, feedback lag and drops, thumb bursts, softer objects and tracker error.

The thesis profile's firmware also judges a stall from the current, so its status byte
says stalled while a soft object still gives. ``listener="adaptive"`` scores
``CurrentListener.adaptive`` instead of the thesis's fixed-time listener, ``"tracking"``
``CurrentListener.tracking`` (adaptive, and following a hand whose speed changes after
calibration; ``speed_change`` makes it change), and
``yield_oracle`` turns a run into a bound: the listener is told each contact's true yield.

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
from ...listener import CurrentListener, ListenerCalibration, MotionEstimate, calibrate_hand
from ...sim.robolimb.firmware import Obstacle, RoboLimbFirmware
from ...sim.robolimb.profile import EmulationProfile, profile
from ...types import CommandMode, DeviceInfo, DigitMotion, DigitStatus, HandState

__all__ = ["run_listener_experiment", "evaluate_listeners", "THESIS_WITHIN_5DEG", "preshape_plan", "LISTENERS",
           "SPEED_CHANGES"]

DIGITS = tuple(codec.DIGITS.values())
#: the listeners the evaluation can score (``run_listener_experiment(listener=...)``)
LISTENERS = ("thesis", "adaptive", "tracking")
#: thesis Table 4.1, share of moves within 5 degrees
THESIS_WITHIN_5DEG: dict[str | None, dict[str, float]] = {None: {"thumb": 0.805, "index": 0.918}, "index": {"index": 0.645}}


class _FirmwareHost:
    """The minimal :class:`~handctl.interfaces.Hand` surface the calibration routine uses,
    talking to the firmware through the codec and feeding a listener."""

    def __init__(self, clock: SimClock, firmware: RoboLimbFirmware) -> None:
        self.clock = clock
        self.firmware = firmware
        self.listener: CurrentListener | None = None
        #: called with each estimate the listener makes (the yield oracle listens here)
        self.on_motion: Callable[[MotionEstimate], None] | None = None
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
            est = self.listener.update(fb.name, t, int(fb.status), fb.current_a)
            if est is not None and self.on_motion is not None:
                self.on_motion(est)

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


def _yield_oracle(firmware: RoboLimbFirmware, listener: CurrentListener, digit: str) -> Callable[[MotionEstimate], None]:
    """Credit ``listener`` with the closure ``digit`` truly gained past its obstacle in each closing motion."""
    credited = [0.0]

    def tell(est: MotionEstimate) -> None:
        if est.digit != digit:
            return
        kin = firmware.digits[digit]
        closure = firmware.closure(digit)
        given = max(0.0, closure - kin.obstacle) if kin.obstacle is not None else 0.0
        if est.segment.direction == DigitMotion.CLOSE:
            listener.credit(digit, given - credited[0])
        credited[0] = given

    return tell


def preshape_plan() -> list[tuple[str, list[tuple[str, DigitMotion, float, float]]]]:
    """The nine Table 3.1 pre-shapes as ``(name, [(digit, motion, start_s, duration_s), ...])``,
    from the shipped grip library (each grip's pre-shape step)."""
    from ...grips.catalog import load_library

    return [(g.name, [(c.digit_name, c.state, c.start_ms / 1000.0, c.send_ms / 1000.0) for c in g.preshape.ordered()
                      if c.state != DigitMotion.STOP])
            for g in load_library().with_objects()]


def run_listener_experiment(trials: int = 450, seed: int = 0, obstacle: str | None = None, *,
                            unit_variation: float | None = None, speed_jitter: float | None = None, calibrate: bool = True,
                            calibration_repeats: int = 3, calibration_average: str = "median", spurious: Sequence[str] = (), spurious_rate_hz: float = 0.5,
                            via_driver: bool = False, digits: Sequence[str] = DIGITS,
                            progress: Callable[[Iterable[int], int, str], Iterable[int]] | None = None,
                            emulation: str | EmulationProfile = "ideal", adapt_rate: float | None = None,
                            listener: str = "thesis", listener_options: dict[str, Any] | None = None,
                            yield_oracle: bool = False, trace: list[dict[str, Any]] | None = None,
                            speed_change: float = 0.0) -> dict[str, Any]:
    """Run Experiment I; returns per-digit ``mae_deg`` and ``within_5deg`` (see the module docstring).

    :param emulation: the emulation profile (:mod:`handctl.sim.robolimb.profile`): ``"ideal"``
        (random per-digit moves on a clean emulator) or ``"thesis"`` (Table 3.1 pre-shapes on an
        emulator with the error sources the thesis names); ``unit_variation``, ``speed_jitter``
        and ``spurious`` given explicitly override the profile's.
    :param adapt_rate: the listener's online re-estimation of full-travel times from motions
        between the end stops (:class:`~handctl.listener.CurrentListener`); 0: fixed times.

    :param listener: ``"thesis"`` (:class:`~handctl.listener.CurrentListener` with
        ``listener_options``), ``"adaptive"`` (``CurrentListener.adaptive``) or ``"tracking"``
        (``CurrentListener.tracking``: adaptive plus the hand-wide speed, load and step changes).
    :param speed_change: relative change of every motion's speed from the end of the
        calibration on (-0.15: 15 % slower, a weaker battery or a heavier load); 0: none.
    :param yield_oracle: a bound, not a listener: after each closing motion of the obstacle
        digit the listener is told how far the object truly gave in it
        (``CurrentListener.credit``), so what is left is every error except the yield.
    :param via_driver: run through ``sim://robolimb`` (the real driver over a virtual bus,
        scoring ``HandState.closure``); the driver stops stalled digits and refuses to drive
        them further into a stall, and such refused commands are counted per digit.
    :param calibration_repeats: close/open pairs per digit in the calibration (:func:`~handctl.listener.calibrate_hand`).
    :param calibration_average: how the calibration combines them, ``"median"`` or ``"trimmed"``
        (mean of the middle half).
    :param trace: if given, one dict per scored move is appended (digit, error, true angle, time,
        pre-shape, the obstacle's contact closure and give): for diagnosing where errors come from.
    :param progress: wraps the trial loop (``handctl.cli.common.progress``) to show a bar.
    :raises ValueError: for an unknown obstacle digit or a non-positive trial count.
    """
    if trials <= 0:
        raise ConfigError(f"trials must be positive, got {trials}")
    if obstacle is not None and obstacle not in DIGITS:
        raise ConfigError(f"obstacle must be one of {DIGITS} or None, got {obstacle!r}")
    prof = profile(emulation) if isinstance(emulation, str) else emulation
    unit_variation = prof.unit_variation if unit_variation is None else unit_variation
    speed_jitter = prof.speed_jitter if speed_jitter is None else speed_jitter
    if not spurious and prof.spurious_digits:
        spurious, spurious_rate_hz = prof.spurious_digits, prof.spurious_rate_hz
    make = _through_driver if via_driver else _in_process
    host, firmware, clock, driver = make(seed, unit_variation, speed_jitter)
    firmware.battery_droop_per_h, firmware.load_slowdown, firmware.coast_s = (prof.battery_droop_per_h,
                                                                              prof.load_slowdown, prof.coast_s)
    firmware.faults.spurious_digits = set(spurious)
    firmware.faults.spurious_rate_hz = spurious_rate_hz if spurious else 0.0
    firmware.contact_stall_s = prof.contact_stall_s
    firmware.faults.delay_jitter_s = prof.feedback_lag_s
    firmware.faults.drop_rate = prof.drop_rate
    calibration = (calibrate_hand(host, clock=clock, repeats=calibration_repeats, average=calibration_average)
                   if calibrate else ListenerCalibration.nominal())
    firmware.speed_scale = 1.0 + float(speed_change)
    options = dict(listener_options or {})
    if adapt_rate is not None:
        options["adapt_rate"] = adapt_rate
    # calibration leaves every digit fully open
    if listener not in LISTENERS:
        raise ConfigError(f"listener must be one of {LISTENERS}, got {listener!r}")
    est = (CurrentListener.adaptive(calibration, **options) if listener == "adaptive"
           else CurrentListener.tracking(calibration, **options) if listener == "tracking"
           else CurrentListener(calibration, **options))
    adapt_rate = est.adapt_rate
    host.listener = est
    if yield_oracle:
        if via_driver or obstacle is None:
            raise ConfigError("the yield oracle runs in-process with an obstacle")
        host.on_motion = _yield_oracle(firmware, est, obstacle)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0xE1]))
    truth_rng = np.random.default_rng(np.random.SeedSequence([seed, 0x9E]))  # the tracker's own error
    truth_offset = {d: prof.truth_offset_deg * float(truth_rng.standard_normal()) for d in DIGITS}
    plan = preshape_plan() if prof.preshape_trials else []
    shown: dict[str, int] = {}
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
                if prof.soft_give != (0.0, 0.1):  # (the ideal draw is kept as it was, for its figures)
                    firmware.set_obstacle(obstacle, Obstacle(float(rng.uniform(0.35, 0.75)),
                                                             give=float(rng.uniform(*prof.soft_give)),
                                                             give_rate=prof.soft_give_rate))
            moved: list[str] = []
            longest = 0.0
            if plan:
                name, commands = plan[int(rng.integers(len(plan)))]
                shown[name] = shown.get(name, 0) + 1
                moves = [(d, m, start, duration) for d, m, start, duration in commands]
            else:
                moves = []
                for d in DIGITS:
                    go, close, duration = rng.random() < 0.75, rng.random() < 0.5, float(rng.uniform(0.1, 1.5))
                    if go:
                        moves.append((d, DigitMotion.CLOSE if close else DigitMotion.OPEN, 0.0, duration))
            t_step = clock.now()
            for d, motion, start, duration in sorted(moves, key=lambda m: m[2]):
                if start > 0:
                    clock.advance(max(0.0, t_step + start - clock.now()))
                try:
                    host.move_digit(d, motion, 297, duration)
                except SafetyFaultError:
                    refused[d] = refused.get(d, 0) + 1
                    continue
                moved.append(d)
                longest = max(longest, start + duration)
            end = t_step + longest + 0.6
            while clock.now() < end - 1e-9:  # a 50 Hz loop that keeps the driver's watchdog fed
                clock.advance(min(0.02, end - clock.now()))
                host.heartbeat()
            now = clock.now()
            for d in moved:
                if d in errors:
                    measured = firmware.angle_deg(d) + truth_offset[d] + prof.truth_noise_deg * float(truth_rng.standard_normal())
                    errors[d].append(est.angle_deg(d, now) - measured)
                    if trace is not None:
                        trace.append({"digit": d, "error_deg": errors[d][-1], "true_deg": firmware.angle_deg(d),
                                      "t_s": now, "preshape": name if plan else None,
                                      "obstacle": firmware.digits[d].obstacle, "give": firmware.digits[d].obstacle_give})
    finally:
        if driver is not None:
            driver.close()
        firmware.stop()
    result: dict[str, Any] = {"trials": trials, "seed": seed, "obstacle": obstacle, "digits": {},
                              "spurious": sorted(spurious), "via_driver": via_driver, "profile": prof.name,
                              "adapt_rate": adapt_rate, "listener": listener,
                              "yield_oracle": yield_oracle, "speed_change": float(speed_change)}
    if plan:
        result["preshapes"] = dict(sorted(shown.items()))
    for d, errs in errors.items():
        signed = np.array(errs)
        e = np.abs(signed)
        result["digits"][d] = {"mae_deg": float(e.mean()) if e.size else None,
                               "within_5deg": float(np.mean(e <= 5.0)) if e.size else None, "moves": int(e.size),
                               "bias_deg": float(signed.mean()) if e.size else None}
        if via_driver:
            result["digits"][d]["refused"] = refused[d]
    result["thesis_within_5deg"] = THESIS_WITHIN_5DEG.get(obstacle, {})
    result["calibration"] = {d: {"open_s": t.open_s, "close_s": t.close_s} for d, t in calibration.digits.items()}
    if est.learn_coast or est.learn_yield:
        result["learned"] = {"coast_s": est.coast_s, "yield_rate": est.yield_rate, "yield_cap": est.yield_cap}
    if est.track_speed:
        result["learned"]["load_slowdown"] = est.load_slowdown
        result["learned"]["speed_changes"] = len(est._filter.changes) if est._filter is not None else 0
    if adapt_rate > 0:
        result["adapted_travel_s"] = {d: {"open_s": o, "close_s": c} for d, (o, c) in est.times.items()}
    result["true_travel_s"] = {d: {"open_s": o, "close_s": c} for d, (o, c) in firmware.travel_s.items()}
    # the calibration against the unit's true times (at full battery, unloaded), relative
    rel = np.array([[t.open_s / firmware.travel_s[d][0] - 1.0, t.close_s / firmware.travel_s[d][1] - 1.0]
                    for d, t in calibration.digits.items()])
    result["calibration_error"] = {"repeats": calibration_repeats if calibrate else 0, "average": calibration_average,
                                   "mean_rel": float(rel.mean()), "max_abs_rel": float(np.abs(rel).max()),
                                   "index_rel": {"open": float(rel[DIGITS.index("index"), 0]),
                                                 "close": float(rel[DIGITS.index("index"), 1])}}
    return result



#: a progress-bar factory: ``bar(label_suffix)`` gives the ``progress`` callable of one run
BarFactory = Callable[[str], Callable[[Iterable[int], int, str], Iterable[int]] | None]


#: the speed changes after calibration the evaluation also runs (issue 17: "calibration that
#: survives a 10-17 % speed change"): every motion 10 % and 17 % slower than calibrated
SPEED_CHANGES: tuple[float, ...] = (-0.10, -0.17)


def evaluate_listeners(trials: int, seed: int, obstacle: str | None, *, profile_name: str = "thesis",
                       listener: str = "tracking", bars: BarFactory = lambda suffix: None,
                       speed_changes: Sequence[float] = SPEED_CHANGES, **options: Any) -> dict[str, Any]:
    """``handctl robolimb evaluate-listener``: Experiment I on both emulation profiles with every
    listener (:data:`LISTENERS`), the chosen pair's full result at the top level.

    :param profile_name: the profile whose result is reported in full (``"thesis"`` or ``"ideal"``).
    :param listener: the listener reported in full (``"tracking"``, ``"adaptive"`` or ``"thesis"``).
    :param bars: gives each run's progress callable from a label suffix.
    :param speed_changes: relative speed changes after calibration to run every listener at,
        on ``profile_name`` (``()``: none).
    :param options: passed to :func:`run_listener_experiment` (``unit_variation``,
        ``speed_jitter``, ``calibrate``, ``spurious``, ``via_driver``, ``adapt_rate``).
    :returns: the chosen run's result plus ``profiles`` (per-digit share within 5 deg per profile,
        chosen listener), ``listeners`` (the same per listener), ``speed_change`` (per change,
        per listener, on ``profile_name``) and, with an obstacle and not via the driver,
        ``yield_oracle_within_5deg`` (the chosen listener told each contact's true give).
    """
    runs: dict[tuple[str, str], dict[str, Any]] = {}
    order = [(profile_name, listener)] + [(p, ls) for p in ("thesis", "ideal") for ls in LISTENERS
                                          if (p, ls) != (profile_name, listener)]
    for name, kind in order:
        runs[name, kind] = run_listener_experiment(trials, seed, obstacle, emulation=name, listener=kind,
                                                   progress=bars(f"{name} profile, {kind} listener"), **options)
    result = dict(runs[profile_name, listener])

    def shares(r: dict[str, Any]) -> dict[str, float | None]:
        return {d: v["within_5deg"] for d, v in r["digits"].items()}

    result["profiles"] = {name: shares(r) for (name, kind), r in runs.items() if kind == listener}
    result["listeners"] = {kind: {name: shares(r) for (name, k), r in runs.items() if k == kind}
                           for kind in LISTENERS}
    result["speed_change"] = {
        f"{change:+.2f}": {kind: shares(run_listener_experiment(
            trials, seed, obstacle, emulation=profile_name, listener=kind, speed_change=change,
            progress=bars(f"speed {change:+.0%}, {kind} listener"), **options)) for kind in LISTENERS}
        for change in speed_changes}
    if obstacle is not None and not options.get("via_driver", False):
        oracle_options = {k: v for k, v in options.items() if k != "via_driver"}
        oracle = run_listener_experiment(trials, seed, obstacle, emulation=profile_name, listener=listener,
                                         listener_options={"learn_yield": False}, yield_oracle=True,
                                         progress=bars("yield oracle"), **oracle_options)
        result["yield_oracle_within_5deg"] = shares(oracle)
    return result
