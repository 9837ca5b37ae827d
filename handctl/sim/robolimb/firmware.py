"""The Robo-Limb firmware as the host sees it over CAN, on a :class:`~handctl.clock.SimClock`.

:class:`RoboLimbFirmware` takes host frames (``receive``) and transmits feedback through a
callback every 20 ms at exact simulated instants (``clock.call_at``). It is transport-free:
:mod:`handctl.sim.robolimb.bus` puts it on a python-can ``virtual`` bus, the listener
evaluation calls it directly.

Kinematics reuse :class:`~handctl.sim.digits.DigitKinematics` with the thesis's Table 3.2
full-travel times at velocity 297. Speed is taken as proportional to the velocity
command (travel time = table time x 297 / velocity): the thesis used only 297, so this
scaling is an assumption. Optional per-unit variation of the travel times and per-motion
speed jitter make a calibration worth doing. The firmware stalls a digit (status 3/4)
when it meets an obstacle or its end stop, and the current follows
:class:`~handctl.sim.robolimb.currents.CurrentModel`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ...clock import SimClock, TimerHandle
from ...drivers.robolimb import codec
from ...errors import ProtocolError
from ...robolimb_table import RANGE_DEG as ROBOLIMB_RANGE_DEG
from ...robolimb_table import TRAVEL_S as ROBOLIMB_TRAVEL_S
from ...robolimb_table import VELOCITY_MAX as V_MAX
from ...types import DigitMotion, DigitStatus
from ..digits import DigitKinematics
from ..fakes.hand import FEEDBACK_PERIOD_S
from .currents import CurrentModel

__all__ = ["RoboLimbFirmware", "Obstacle", "FirmwareFaults", "QUICK_GRIP_POSES"]

Transmit = Callable[[int, bytes], None]

#: quick grip -> (digit motions, digits that ignore commands until NORMAL). Only a few
#: grips are modelled; the others are accepted and remembered without moving anything.
QUICK_GRIP_POSES: dict[codec.QuickGrip, tuple[dict[str, DigitMotion], frozenset[str]]] = {
    codec.QuickGrip.LATERAL: ({"index": DigitMotion.CLOSE, "middle": DigitMotion.CLOSE, "ring": DigitMotion.CLOSE,
                               "little": DigitMotion.CLOSE, "rotator": DigitMotion.OPEN},
                              frozenset({"index", "middle", "ring", "little", "rotator"})),
    codec.QuickGrip.INDEX_POINT: ({"index": DigitMotion.OPEN, "middle": DigitMotion.CLOSE, "ring": DigitMotion.CLOSE,
                                   "little": DigitMotion.CLOSE, "thumb": DigitMotion.CLOSE},
                                  frozenset({"middle", "ring", "little"})),
    codec.QuickGrip.STANDARD_TRIPOD_CLOSED: ({"thumb": DigitMotion.CLOSE, "index": DigitMotion.CLOSE,
                                              "middle": DigitMotion.CLOSE, "rotator": DigitMotion.CLOSE},
                                             frozenset({"ring", "little", "rotator"})),
    codec.QuickGrip.COVER: ({d: DigitMotion.OPEN for d in ROBOLIMB_TRAVEL_S}, frozenset(ROBOLIMB_TRAVEL_S)),
}


@dataclass(frozen=True)
class Obstacle:
    """Something in a digit's closing path.

    :ivar closure: closure at contact, 0..1.
    :ivar give: closure span a compliant object yields after contact (0: hard).
    :ivar give_rate: speed while pressing into the object, fraction of free speed.
    """

    closure: float
    give: float = 0.0
    give_rate: float = 0.25


@dataclass
class FirmwareFaults:
    """Fault injection, changeable at any time.

    :ivar drop_rate: probability that a feedback frame is not sent.
    :ivar mute_digits: digits whose feedback is never sent (feedback loss).
    :ivar delay_s: extra latency of every feedback frame, s.
    :ivar corrupt_rate: probability that a feedback frame is sent malformed.
    :ivar silent: stop responding altogether (no feedback, commands ignored).
    :ivar spurious_rate_hz: rate of current bursts on resting ``spurious_digits`` (the
        "sporadic failure" the thesis saw on the thumb: current oscillating while the digit
        stands still and its status says stopped).
    :ivar delay_jitter_s: each frame is delayed by a further uniform 0..this, s.
    :ivar spare_bits: set bits outside the documented feedback fields in every frame (edge
        byte bit 7, current bits 15..12 when right-aligned), as a firmware that uses them
        for something the public notes do not describe would.
    """

    drop_rate: float = 0.0
    mute_digits: set[str] = field(default_factory=set)
    delay_s: float = 0.0
    corrupt_rate: float = 0.0
    silent: bool = False
    spurious_rate_hz: float = 0.0
    spurious_digits: set[str] = field(default_factory=set)
    spare_bits: bool = False
    delay_jitter_s: float = 0.0


class RoboLimbFirmware:
    """Emulated Robo-Limb firmware. See the module docstring.

    :param clock: the simulation clock (feedback is scheduled on it).
    :param transmit: called with ``(arbitration_id, data)`` for every frame the hand sends.
    :param seed: seeds current noise, unit variation, speed jitter and fault injection.
    :param unit_variation: relative s.d. of this unit's travel times around Table 3.2.
    :param speed_jitter: relative s.d. of the speed of each new motion.
    :param alignment: bit alignment of the current field on the wire.
    :param serial: the serial number this unit reports.
    :param battery_droop_per_h: relative speed lost per hour of simulated time (capped at 0.3).
    :param load_slowdown: relative speed lost per other digit moving when a motion starts.
    :param coast_s: after a stop the current is cut at once but the digit moves on this long, s.
    :param contact_stall_s: ``None``: the status byte follows the kinematics (STALLED_CLOSED
        only once a compliant object has given all it will). A number: the firmware, which
        judges a stall from the current (thesis section 2.3.1), reports STALLED_CLOSED once
        the digit has pushed on an object this long, s, while a soft object may still give.

    :ivar speed_scale: every new motion's speed is multiplied by this (1: as calibrated). The
        listener evaluation's speed-change case sets it after calibration, as a battery
        swapped for a weaker one or a heavier load would (issue 17: 10-17 %).
    """

    def __init__(self, clock: SimClock, transmit: Transmit, *, seed: int = 0, unit_variation: float = 0.0,
                 speed_jitter: float = 0.0, currents: CurrentModel | None = None, alignment: codec.Alignment = "right",
                 serial: tuple[str, int] = ("TB", 1234), feedback_period_s: float = FEEDBACK_PERIOD_S,
                 battery_droop_per_h: float = 0.0, load_slowdown: float = 0.0, coast_s: float = 0.0,
                 contact_stall_s: float | None = None) -> None:
        self.clock = clock
        self._transmit = transmit
        self._rng = np.random.default_rng(np.random.SeedSequence([seed, 0x0B0]))
        self._noise_rng = np.random.default_rng(np.random.SeedSequence([seed, 0xC0]))
        self._fault_rng = np.random.default_rng(np.random.SeedSequence([seed, 0xFA]))
        self.currents = currents if currents is not None else CurrentModel()
        self.alignment: codec.Alignment = alignment
        self.serial = serial
        self.period_s = feedback_period_s
        self.speed_jitter = speed_jitter
        self.battery_droop_per_h = battery_droop_per_h
        self.load_slowdown = load_slowdown
        self.coast_s = coast_s
        self.contact_stall_s = contact_stall_s
        self.speed_scale = 1.0
        self._coasting: dict[str, TimerHandle] = {}
        self._t0 = clock.now()
        self.faults = FirmwareFaults()
        self.range_deg = dict(ROBOLIMB_RANGE_DEG)
        scale = 1.0 + unit_variation * self._rng.standard_normal(len(ROBOLIMB_TRAVEL_S))
        #: this unit's true (open_s, close_s) at velocity 297
        self.travel_s = {d: (o * float(k), c * float(k)) for (d, (o, c)), k in zip(ROBOLIMB_TRAVEL_S.items(), scale)}
        self.digits = {d: DigitKinematics(close_s=c, open_s=o, v_max=V_MAX) for d, (o, c) in self.travel_s.items()}
        self.grip = codec.QuickGrip.NORMAL
        self._locked: frozenset[str] = frozenset()
        self._synced_s = clock.now()
        self._timer: TimerHandle | None = None
        self._tick_k = 0
        self._burst_until: dict[str, float] = {}
        self.rx_errors = 0
        self.frames_sent = 0

    # -- lifecycle -----------------------------------------------------------------------
    def start(self) -> None:
        """Begin sending feedback, on the next multiple of the feedback period."""
        if self._timer is None:
            # tick k is at exactly k * period (no accumulated rounding)
            self._tick_k = math.floor(self.clock.now() / self.period_s + 1e-9) + 1
            self._timer = self.clock.call_at(self._tick_k * self.period_s, self._tick)

    def stop(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None

    # -- ground truth --------------------------------------------------------------------
    def closure(self, digit: str) -> float:
        """True closure of ``digit`` now, 0 open .. 1 closed."""
        self._sync(self.clock.now())
        return self.digits[digit].closure

    def angle_deg(self, digit: str) -> float:
        """True angle from fully open, degrees."""
        return self.closure(digit) * self.range_deg[digit]

    def set_closure(self, digit: str, closure: float) -> None:
        """Place a resting digit (test set-up)."""
        now = self.clock.now()
        self._sync(now)
        kin = self.digits[digit]
        kin.closure = min(1.0, max(0.0, float(closure)))
        kin.segment_closure, kin.segment_start_s = kin.closure, now  # a moving digit continues from here

    def set_obstacle(self, digit: str, obstacle: Obstacle | float | None) -> None:
        """Put an obstacle in ``digit``'s closing path (``None`` removes it)."""
        now = self.clock.now()
        self._sync(now)
        kin = self.digits[digit]
        # closure is integrated from the segment start: restart the segment so a change
        # while the digit moves takes effect from now, not retroactively
        kin.segment_closure, kin.segment_start_s = kin.closure, now
        ob = Obstacle(float(obstacle)) if isinstance(obstacle, (int, float)) else obstacle
        kin.obstacle = None if ob is None else ob.closure
        kin.obstacle_give = 0.0 if ob is None else ob.give
        kin.give_rate = 0.25 if ob is None else ob.give_rate

    # -- host frames ---------------------------------------------------------------------
    def receive(self, arbitration_id: int, data: bytes, is_extended_id: bool = False) -> None:
        """Handle one frame from the host at ``clock.now()``; malformed frames are counted and ignored."""
        if self.faults.silent:
            return
        now = self.clock.now()
        self._sync(now)
        try:
            if codec.COMMAND_BASE_ID < arbitration_id <= codec.COMMAND_BASE_ID + 6:
                cmd = codec.decode_digit_command(arbitration_id, data, is_extended_id)
                # a digit locked by a quick grip ignores moves; a stop is assumed to be obeyed
                if cmd.name not in self._locked or cmd.motion == DigitMotion.STOP:
                    self._command(cmd.name, cmd.motion, cmd.velocity, now)
            elif arbitration_id == codec.QUICK_GRIP_ID:
                self._quick_grip(codec.decode_quick_grip(arbitration_id, data, is_extended_id), now)
            elif arbitration_id == codec.GRIP_REQUEST_ID:
                self._transmit(*codec.encode_grip_reply(self.grip))
            elif arbitration_id == codec.SERIAL_REQUEST_ID:
                self._transmit(*codec.encode_serial_reply(*self.serial))
            # 0x404 configuration and any other id: accepted, no effect known
        except ProtocolError:
            # the strictest reading of the protocol notes: a frame with a field out of its
            # documented range (a stop with velocity 0 included) is dropped, not obeyed
            self.rx_errors += 1

    def speed_factor(self, digit: str, now: float) -> float:
        """Battery and load factor on the speed of a motion of ``digit`` starting at ``now`` (no jitter)."""
        battery = 1.0 - min(0.3, self.battery_droop_per_h * (now - self._t0) / 3600.0)
        others = sum(1 for d, k in self.digits.items()
                     if d != digit and k.status in (DigitStatus.CLOSING, DigitStatus.OPENING) and d not in self._coasting)
        return battery * max(0.5, 1.0 - self.load_slowdown * others)

    def _command(self, digit: str, motion: DigitMotion, velocity: float, now: float) -> None:
        kin = self.digits[digit]
        coast = self._coasting.pop(digit, None)
        if coast is not None:
            coast.cancel()
            kin.command(DigitMotion.STOP, 0.0, now)  # a new command ends the coast
        if motion == DigitMotion.STOP and self.coast_s > 0 and kin.status in (DigitStatus.CLOSING, DigitStatus.OPENING):
            def halt() -> None:
                self._sync(self.clock.now())
                self._coasting.pop(digit, None)
                kin.command(DigitMotion.STOP, 0.0, self.clock.now())

            self._coasting[digit] = self.clock.call_later(self.coast_s, halt)
            return
        if motion != DigitMotion.STOP and (motion != kin.motion or kin.status not in (DigitStatus.CLOSING, DigitStatus.OPENING)):
            factor = 1.0 + self.speed_jitter * float(self._rng.standard_normal())
            if self.battery_droop_per_h or self.load_slowdown:
                factor *= self.speed_factor(digit, now)
            velocity = velocity * self.speed_scale
            velocity = velocity * max(0.5, factor)
        kin.command(motion, velocity, now)

    def _quick_grip(self, grip: codec.QuickGrip, now: float) -> None:
        self.grip = grip
        motions, locked = QUICK_GRIP_POSES.get(grip, ({}, frozenset()))
        self._locked = frozenset() if grip == codec.QuickGrip.NORMAL else locked
        for digit, motion in motions.items():
            self.digits[digit].command(motion, V_MAX, now)

    # -- simulation ----------------------------------------------------------------------
    def _sync(self, t: float) -> None:
        if t > self._synced_s:
            for kin in self.digits.values():
                kin.advance(self._synced_s, t)
            self._synced_s = t

    def _tick(self) -> None:
        t = self.clock.now()
        self._tick_k += 1
        self._timer = self.clock.call_at(self._tick_k * self.period_s, self._tick)
        self._sync(t)
        if self.faults.silent:
            return
        rotator = self.digits["rotator"].closure
        edge = rotator <= 1e-6 or rotator >= 1 - 1e-6
        for number, name in codec.DIGITS.items():
            kin = self.digits[name]
            coasting = name in self._coasting
            mean = 0.0 if coasting else self.currents.mean_current(kin, t)
            if mean == 0.0 and name in self.faults.spurious_digits:
                mean = self._spurious(name, t)
            current = max(0.0, mean + self.currents.noise_a * float(self._noise_rng.standard_normal())) if mean > 0 else 0.0
            status = DigitStatus.STOPPED if coasting else kin.status
            if (self.contact_stall_s is not None and status == DigitStatus.CLOSING and kin.contact_s is not None
                    and t - kin.contact_s >= self.contact_stall_s - 1e-9):
                status = DigitStatus.STALLED_CLOSED  # high current: a stall to the firmware, yielding or not
            frame = codec.encode_feedback(number, status, codec.current_to_raw(current),
                                          edge and name == "rotator", self.alignment)
            self._emit(name, frame)

    def _spurious(self, name: str, t: float) -> float:
        """Current of a spurious burst on a resting digit (0 outside bursts)."""
        until = self._burst_until.get(name, -math.inf)
        if t >= until and self._fault_rng.random() < self.faults.spurious_rate_hz * self.period_s:
            until = t + float(self._fault_rng.uniform(0.1, 0.4))
            self._burst_until[name] = until
        if t >= until:
            return 0.0
        c = self.currents
        return c.running_a + c.ripple_a * math.sin(2 * math.pi * c.ripple_hz * t)

    def _emit(self, name: str, frame: tuple[int, bytes]) -> None:
        f = self.faults
        if name in f.mute_digits or (f.drop_rate > 0 and self._fault_rng.random() < f.drop_rate):
            return
        if f.spare_bits:
            frame_id, data = frame
            frame = (frame_id, bytes((data[0] | 0x80, data[1], data[2] | (0xA0 if self.alignment == "right" else 0), data[3])))
        if f.corrupt_rate > 0 and self._fault_rng.random() < f.corrupt_rate:
            frame_id, data = frame
            # alternate the two ways frames get mangled: a bad status byte, a short frame
            frame = (frame_id, data[:1] + b"\xee" + data[2:]) if self._fault_rng.random() < 0.5 else (frame_id, data[:3])
        delay = f.delay_s
        if f.delay_jitter_s > 0:
            delay += float(self._fault_rng.uniform(0.0, f.delay_jitter_s))
        if delay > 0:
            delayed = frame

            def send_late() -> None:
                self._send(delayed)

            self.clock.call_later(delay, send_late)
        else:
            self._send(frame)

    def _send(self, frame: tuple[int, bytes]) -> None:
        self.frames_sent += 1
        self._transmit(*frame)
