"""``robolimb+can``: the Touch Bionics Robo-Limb as a :class:`~handctl.interfaces.Hand`.

Works over any python-can bus (PCAN, SocketCAN, slcan, ``virtual``)::

    robolimb+can://pcan/PCAN_USBBUS1?bitrate=1000000&watchdog_s=0.5
    robolimb+can://socketcan/can0
    robolimb+can://virtual/<channel>

Frames go through :mod:`~handctl.drivers.robolimb.codec`. On a real clock one
``can.Notifier`` thread handles feedback and one timer thread runs timed stops and the
safety service; on a :class:`~handctl.clock.SchedulingClock` (a SimClock) both run as clock
callbacks (the bus is drained on every service tick), which makes a driver on the emulator
deterministic.

``open()`` proves the hand is there: it waits up to ``open_timeout_s`` for feedback from
every digit and up to ``serial_timeout_s`` for the serial-number answer, else raises
:class:`~handctl.errors.DeviceNotFoundError` saying what was heard; a failed ``open()``
releases the bus, the Notifier and the timer thread it started.

Safety (:mod:`~handctl.drivers.robolimb.safety`, the Hand latch rule of
``Hand.clear_faults``): commands only when enabled; a watchdog stops every digit and
disables the hand when nothing refreshed it for ``watchdog_s``; a digit without feedback
for ``feedback_timeout_s`` is reported (``FEEDBACK_LOST``, status UNKNOWN), stopped and
latched; a stall is latched, the digit is sent a stop, and further commands into the stall
are refused until it is moved the other way or acknowledged; send failures are retried
``send_retries`` times and then raised as :class:`~handctl.errors.DeviceError`, and a stop
that still failed is sent again every ``STOP_RETRY_S`` until the bus takes it; ``close()``
always tries to stop every digit first. Every stop carries velocity 297 (``codec.STOP_VELOCITY``).
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from ...clock import Clock, SchedulingClock
from ...errors import DeviceError, DeviceNotFoundError, DeviceTimeoutError, ProtocolError, SafetyFaultError
from ...lifecycle import DeviceBase, HandBase
from ...registry import BackendURL, config_from_url, url_form_of
from ...robolimb_listener import CurrentListener, ListenerCalibration
from ...robolimb_table import DIGITS
from ...types import CommandMode, DeviceInfo, DigitMotion, DigitStatus, DigitTravel, FaultKind, HandFault, HandState
from . import codec
from .adapter import ClosureEstimator, NotifierListener, can_open_hint
from .config import RoboLimbConfig
from .safety import STOP_RETRY_S, DigitState, SafetyService
from .timing import Scheduler, Timer, scheduler_for

__all__ = ["RoboLimbHand", "RoboLimbConfig", "ClosureEstimator", "can_open_hint", "STOP_RETRY_S"]

log = logging.getLogger(__name__)
DIGIT_NAMES = DIGITS
#: how long a quick grip may keep digits moving (the slowest digit's full travel, with margin), s
QUICK_GRIP_MOTION_S = 2.0


class RoboLimbHand(HandBase):
    """The Robo-Limb over CAN. See the module docstring.

    :param config: options (or give them as keyword arguments).
    :param bus: an already-built ``can.BusABC``; the driver then neither creates nor shuts it down.
    :param clock: time source (WallClock by default; the emulator's SimClock in simulation).
    :param calibration: listener calibration (overrides ``config.calibration``).
    :param estimator: what turns feedback into closure (a :class:`ClosureEstimator`); the
        current listener with ``calibration`` when ``None``.
    """

    interface: ClassVar[str] = "Hand"
    url_form: ClassVar[str] = url_form_of("robolimb+can")
    description: ClassVar[str] = "Touch Bionics Robo-Limb over CAN (python-can: pcan, socketcan, virtual...)"

    def __init__(self, config: RoboLimbConfig | None = None, *, bus: Any = None, clock: Clock | None = None,
                 calibration: ListenerCalibration | None = None, estimator: ClosureEstimator | None = None,
                 **options: Any) -> None:
        super().__init__(clock=clock)
        self.config = config if config is not None else RoboLimbConfig(**options)
        self._given_bus = bus
        self._bus: Any = None
        self._notifier: Any = None
        self._scheduler: Scheduler | None = None
        self._service_timer: Timer | None = None
        self._running = False
        #: feedback loss is supervised once open() has returned
        self._supervising = False
        self._lock = threading.RLock()
        # python-can buses are not all thread-safe; sends come from the caller, the Notifier
        # (stall stops) and the timer thread (watchdog, timed stops)
        self._send_lock = threading.Lock()
        self._grip_until = -math.inf
        self._digits = {d: DigitState() for d in DIGIT_NAMES}
        self._safety = SafetyService(self)
        self._replies: dict[int, Any] = {}
        self._reply_event = threading.Event()
        self._rotator_edge = False
        self._calibration = calibration
        self._given_estimator = estimator
        self.listener: ClosureEstimator = estimator if estimator is not None else CurrentListener(calibration)
        self.rx_ignored = 0
        self._info = self._make_info(None)

    @classmethod
    def from_url(cls, url: BackendURL, **kwargs: Any) -> RoboLimbHand:
        path = url.path[1:] if url.path.startswith("/") else url.path  # keep a channel's own leading "/"
        if not url.host or not path:
            from ...errors import ConfigError

            raise ConfigError(f"{url.raw!r}: give the python-can interface and channel; expected {cls.url_form}")
        config = config_from_url(RoboLimbConfig, url, cls.url_form, interface=url.host, channel=path)
        return cls(config, **kwargs)

    def _make_info(self, serial: str | None) -> DeviceInfo:
        c = self.config
        return DeviceInfo(
            interface="Hand", backend=f"robolimb+can://{c.interface}/{c.channel}", model="Touch Bionics Robo-Limb",
            channels=DIGIT_NAMES, units="closure", sample_rate_hz=50.0, digits=DIGIT_NAMES,
            command_modes=frozenset({CommandMode.DIGIT_VELOCITY}),
            limits={"velocity": (codec.VELOCITY_MIN, codec.VELOCITY_MAX), "closure": (0.0, 1.0)},
            serial_number=serial,
            travel=self.listener.calibration.travel() if isinstance(self.listener, CurrentListener) else DigitTravel(),
            extra={"bitrate": c.bitrate, "watchdog_s": c.watchdog_s, "feedback_timeout_s": c.feedback_timeout_s,
                   "current_alignment": c.current_alignment, "quick_grips": [g.name for g in codec.QuickGrip]},
        )

    # -- lifecycle -----------------------------------------------------------------------
    def _poll_mode(self) -> bool:
        mode = self.config.receive
        return mode == "poll" or (mode == "auto" and isinstance(self.clock, SchedulingClock))

    def _open(self) -> None:
        import can  # lazily: python-can is only needed once a real bus is opened

        if self.config.calibration is not None and self._calibration is None and self._given_estimator is None:
            self.listener = CurrentListener(ListenerCalibration.load(self.config.calibration))
        if self._given_bus is not None:
            self._bus = self._given_bus
        else:
            c = self.config
            try:
                self._bus = can.Bus(interface=c.interface, channel=c.channel, bitrate=c.bitrate)
            except (can.CanError, OSError, ValueError, ImportError) as exc:
                raise DeviceNotFoundError(f"cannot open CAN {c.interface}/{c.channel}: "
                                          f"{can_open_hint(c.interface, c.channel, exc)}") from exc
        try:
            self._start()
            self._prove_presence()
        except BaseException:
            self._release()  # a failed open() leaves nothing running or held
            raise
        with self._lock:  # supervise feedback from now on (open() waited for it on its own terms)
            now = self.clock.now()
            for st in self._digits.values():
                if st.feedback is None:
                    st.feedback_t = now
            self._supervising = True

    def _start(self) -> None:
        import can

        now = self.clock.now()
        with self._lock:
            for st in self._digits.values():
                st.feedback, st.feedback_t, st.lost, st.commanded, st.stop_pending = None, now, False, DigitMotion.STOP, False
        self._safety.reset()
        self._scheduler = scheduler_for(self.clock)
        self._running = True  # before the first service tick, which may run inside open()
        if not self._poll_mode():
            self._notifier = can.Notifier(self._bus, [NotifierListener(self)], timeout=0.05)
        self._service_timer = self._scheduler.call_at(now + self.config.service_period_s, self._service)

    def _prove_presence(self) -> None:
        """Wait for feedback from every digit and for the serial number (see the module docstring)."""
        c = self.config
        where = f"{c.interface}/{c.channel}"
        heard = ""
        if c.open_timeout_s > 0:
            try:
                self._wait_for(lambda: all(st.feedback is not None for st in self._digits.values()), c.open_timeout_s,
                               "feedback from every digit")
            except DeviceTimeoutError as exc:
                raise DeviceNotFoundError(f"no Robo-Limb on CAN {where}: {self._heard(c.open_timeout_s)}; check that the "
                                          f"hand is powered, wired (CAN-H, CAN-L, ground, 120 ohm ends) and at "
                                          f"{c.bitrate} bit/s") from exc
            heard = "feedback from every digit"
        serial: str | None = None
        if c.serial_timeout_s > 0:
            try:
                serial = str(self._request(codec.encode_serial_request(), codec.SERIAL_REPLY_ID, c.serial_timeout_s))
            except DeviceTimeoutError as exc:
                raise DeviceNotFoundError(f"no Robo-Limb on CAN {where}: {heard or self._heard(c.serial_timeout_s)} but no "
                                          f"serial-number answer (0x{codec.SERIAL_REPLY_ID:03X}) within {c.serial_timeout_s:g} s;"
                                          " a firmware that does not answer it: open with serial_timeout_s=0") from exc
        self._info = self._make_info(serial)

    def _heard(self, waited_s: float) -> str:
        with self._lock:
            got = [n for n, st in self._digits.items() if st.feedback is not None]
        missing = [n for n in DIGIT_NAMES if n not in got]
        if not got:
            other = f", {self.rx_ignored} other frame(s)" if self.rx_ignored else ""
            return f"no feedback from any digit within {waited_s:g} s{other}"
        return f"feedback from {', '.join(got)} but none from {', '.join(missing)} within {waited_s:g} s"

    def close(self) -> None:
        """Stop every digit (enabled or not; failures are logged as faults), then release the bus."""
        if not self._is_open:
            return
        try:
            self._send_stops(DIGIT_NAMES, raise_errors=False)
        finally:
            self._is_enabled = False
            DeviceBase.close(self)  # the stops are sent: skip HandBase.disable's second round

    def _close(self) -> None:
        self._release()

    def _release(self) -> None:
        """Stop the service, the Notifier and the timer thread; shut the bus down if we built it."""
        self._running = False
        self._supervising = False
        if self._service_timer is not None:
            self._service_timer.cancel()
            self._service_timer = None
        with self._lock:
            for st in self._digits.values():
                self._cancel_timers(st)
        if self._notifier is not None:
            self._notifier.stop(timeout=1.0)
            self._notifier = None
        if self._scheduler is not None:
            self._scheduler.close()
            self._scheduler = None
        if self._bus is not None and self._given_bus is None:
            try:
                self._bus.shutdown()
            except Exception as exc:
                log.warning("CAN shutdown failed: %s", exc)
        self._bus = None

    # -- receive path ----------------------------------------------------------------------
    def on_message(self, msg: Any) -> None:
        """Handle one received ``can.Message`` (the Notifier's callback). Never raises."""
        try:
            self._handle(msg)
        except Exception as exc:
            self._fault(FaultKind.CORRUPT_FRAME, None, f"frame handling failed: {type(exc).__name__}: {exc}")

    def _handle(self, msg: Any) -> None:
        if msg.is_error_frame:
            self._fault(FaultKind.BUS_ERROR, None, "error frame on the bus")
            return
        if msg.is_remote_frame or msg.is_extended_id:
            self.rx_ignored += 1
            return
        frame_id, data = int(msg.arbitration_id), bytes(msg.data)
        if codec.FEEDBACK_BASE_ID < frame_id <= codec.FEEDBACK_BASE_ID + 6:
            try:
                fb = codec.decode_feedback(frame_id, data, alignment=self.config.current_alignment)
            except ProtocolError as exc:  # wrong length: nothing in it can be trusted
                self._fault(FaultKind.CORRUPT_FRAME, codec.DIGITS[frame_id - codec.FEEDBACK_BASE_ID], str(exc))
                return
            self._on_feedback(fb)
        elif frame_id in (codec.GRIP_REPLY_ID, codec.SERIAL_REPLY_ID):
            decode = codec.decode_grip_reply if frame_id == codec.GRIP_REPLY_ID else codec.decode_serial_reply
            try:
                value: Any = decode(frame_id, data)
            except ProtocolError as exc:
                self._fault(FaultKind.CORRUPT_FRAME, None, str(exc))
                return
            with self._lock:
                self._replies[frame_id] = value
            self._reply_event.set()
        else:
            self.rx_ignored += 1  # our own commands echoed, other nodes: not for us

    def _on_feedback(self, fb: codec.DigitFeedback) -> None:
        now = self.clock.now()
        name = fb.name
        with self._lock:
            st = self._digits[name]
            if fb.unexpected_bits:
                st.unexpected_frames += 1
                if st.unexpected_frames == 1:  # once per digit: a firmware that uses those bits sends them always
                    log.warning("robolimb %s feedback has bits outside the documented fields (payload mask 0x%08X);"
                                " decoded anyway, counted in unexpected_feedback_bits()", name, fb.unexpected_bits)
            if name == "rotator":
                self._rotator_edge = fb.rotator_edge
            if fb.status != DigitStatus.UNKNOWN:
                self.listener.update(name, now, int(fb.status), fb.current_a)
            stop_needed = self._safety.on_feedback(st, fb, now)
        if stop_needed:
            self._send_stops((name,), raise_errors=False)

    def unexpected_feedback_bits(self) -> dict[str, int]:
        """Per digit, how many feedback frames carried bits outside the documented fields."""
        with self._lock:
            return {d: st.unexpected_frames for d, st in self._digits.items()}

    # -- safety service ------------------------------------------------------------------------
    def _service(self) -> None:
        if not self._running or self._scheduler is None:
            return
        now = self.clock.now()
        self._service_timer = self._scheduler.call_at(now + self.config.service_period_s, self._service)
        if self._poll_mode():
            self.drain()
        self._safety.tick(now)

    def drain(self) -> int:
        """Handle every frame waiting on the bus now (poll mode); returns how many."""
        n = 0
        bus = self._bus
        while bus is not None:
            try:
                msg = bus.recv(timeout=0)
            except Exception as exc:
                self._fault(FaultKind.BUS_ERROR, None, f"receive failed: {exc}")
                break
            if msg is None:
                break
            self.on_message(msg)
            n += 1
        return n

    def _fault(self, kind: FaultKind, digit: str | None, detail: str, *, direction: DigitMotion | None = None) -> HandFault:
        fault = self._report(kind, digit, detail, direction=direction)
        # stalls happen on every grasp and corrupt frames can come by the hundred on a noisy
        # bus: both are in HandState.faults; only the safety stops go to the warning log
        level = {FaultKind.CORRUPT_FRAME: logging.DEBUG, FaultKind.STALL: logging.INFO}.get(kind, logging.WARNING)
        log.log(level, "robolimb %s%s: %s", kind.value, f" ({digit})" if digit else "", detail)
        return fault

    def _fault_persists(self, fault: HandFault) -> bool:
        # a digit still without feedback cannot be acknowledged back into use
        return fault.kind == FaultKind.FEEDBACK_LOST and fault.digit is not None and self._digits[fault.digit].lost

    # -- send path -----------------------------------------------------------------------------
    def _send(self, frame: tuple[int, bytes]) -> None:
        import can

        bus = self._bus
        if bus is None:
            raise DeviceError("the CAN bus is not open")
        msg = can.Message(arbitration_id=frame[0], data=frame[1], is_extended_id=False)
        last: Exception | None = None
        for _ in range(1 + self.config.send_retries):
            try:
                with self._send_lock:
                    bus.send(msg, timeout=self.config.send_timeout_s)
                return
            except (can.CanError, OSError) as exc:
                last = exc
        self._fault(FaultKind.BUS_ERROR, None, f"send of 0x{frame[0]:03X} failed {1 + self.config.send_retries} times: {last}")
        raise DeviceError(f"CAN send of 0x{frame[0]:03X} failed after {1 + self.config.send_retries} attempts: {last}") from last

    def _send_stops(self, digits: Sequence[str], *, raise_errors: bool) -> None:
        """Send stop to every digit in ``digits`` (all are tried even if one fails)."""
        if tuple(digits) == DIGIT_NAMES:
            self._grip_until = -math.inf
        first: DeviceError | None = None
        for name in digits:
            st = self._digits[name]
            with st.command_lock:
                with self._lock:
                    self._cancel_timers(st)
                    st.commanded = DigitMotion.STOP
                try:
                    self._send(codec.encode_digit_command(codec.DIGIT_NUMBERS[name], DigitMotion.STOP, codec.STOP_VELOCITY))
                except DeviceError as exc:
                    first = first or exc
                    with self._lock:
                        st.stop_pending = True
                else:
                    with self._lock:
                        st.stop_pending = False
        if first is not None and raise_errors:
            raise first

    @staticmethod
    def _cancel_timers(st: DigitState) -> None:
        for t in st.timers:
            t.cancel()
        st.timers.clear()

    # -- HandBase hooks ------------------------------------------------------------------------
    def _stop(self, digits: Sequence[str]) -> None:
        self._send_stops(digits, raise_errors=True)

    def _move_digit(self, digit: str, motion: DigitMotion, velocity: float, duration_s: float | None) -> None:
        st = self._digits[digit]
        with st.command_lock:
            with self._lock:
                # checked again under the lock: a stall or loss may have latched since HandBase looked
                why = self._blocked(digit, motion) if motion != DigitMotion.STOP else None
                if why is not None:
                    raise SafetyFaultError(why)
                self._cancel_timers(st)
            self._command(digit, motion, velocity)
            if duration_s is not None and motion != DigitMotion.STOP:
                self._schedule(digit, self.clock.now() + duration_s, DigitMotion.STOP, codec.STOP_VELOCITY)

    def _command(self, digit: str, motion: DigitMotion, velocity: float) -> None:
        v = int(round(velocity)) if motion != DigitMotion.STOP else codec.STOP_VELOCITY
        self._send(codec.encode_digit_command(codec.DIGIT_NUMBERS[digit], motion, v))
        with self._lock:
            st = self._digits[digit]
            st.commanded, st.stop_pending = motion, False  # sent: it supersedes a failed stop

    def _schedule(self, digit: str, when: float, motion: DigitMotion, velocity: float) -> None:
        assert self._scheduler is not None

        def fire() -> None:
            with st.command_lock:
                with self._lock:
                    if not any(t is timer for t in st.timers):
                        return  # cancelled by a command or stop after the scheduler picked it
                    st.timers = [t for t in st.timers if t is not timer]
                try:
                    if motion == DigitMotion.STOP:
                        self._send_stops((digit,), raise_errors=False)
                    elif self._is_enabled and self._blocked(digit, motion) is None:
                        self._command(digit, motion, velocity)
                except DeviceError:
                    pass  # already recorded as a BUS_ERROR fault

        st = self._digits[digit]
        timer = self._scheduler.call_at(when, fire)
        with self._lock:
            st.timers.append(timer)

    def _sequence(self, first: Sequence[str], later: Sequence[str], motion: DigitMotion, velocity: float) -> None:
        # HandBase refused the call if a digit is lost; digits stalled that way are skipped
        now = self.clock.now()
        with self._lock:
            for d in tuple(first) + tuple(later):
                self._cancel_timers(self._digits[d])
        for d in first:
            with self._digits[d].command_lock:
                if self._blocked(d, motion) is None:  # already against that stop: nothing to do
                    self._command(d, motion, velocity)
        for d in later:
            with self._digits[d].command_lock:
                if self._blocked(d, motion) is None:
                    self._schedule(d, now + self.config.rotator_delay_s, motion, velocity)

    def _open_all(self, velocity: float) -> None:
        # Flex the thumb open before swinging the rotator so it clears the index finger.
        self._sequence(("thumb", "index", "middle", "ring", "little"), ("rotator",), DigitMotion.OPEN, velocity)

    def _close_all(self, velocity: float) -> None:
        # Fingers and rotator first; the thumb closes over them after the rotator delay.
        self._sequence(("index", "middle", "ring", "little", "rotator"), ("thumb",), DigitMotion.CLOSE, velocity)

    def _read(self, timeout: float | None) -> HandState:
        if self._poll_mode():
            self.drain()
        if timeout is not None and all(st.feedback is None for st in self._digits.values()):
            self._wait_for(lambda: any(st.feedback is not None for st in self._digits.values()), timeout, "feedback")
        now = self.clock.now()
        with self._lock:
            sts = [self._digits[d] for d in DIGIT_NAMES]
            status = [int(DigitStatus.UNKNOWN) if st.feedback is None or st.lost else int(st.feedback.status) for st in sts]
            current = [st.feedback.current_a if st.feedback is not None and not st.lost else math.nan for st in sts]
            age = [now - st.feedback_t if st.feedback is not None else math.nan for st in sts]
            closure = self.listener.closures(DIGIT_NAMES, now)
        faults, latched = self._take_faults()
        return HandState(timestamp=now, digits=DIGIT_NAMES, status=np.array(status, dtype=np.uint8),
                         current_a=np.array(current), closure=closure, feedback_age_s=np.array(age),
                         enabled=self._is_enabled, faults=faults, latched=latched)

    # -- extras ----------------------------------------------------------------------------------
    def stalled(self) -> dict[str, DigitMotion]:
        """Digits refused further motion into a stall, and the refused direction (the same
        as the STALL entries of ``HandState.latched``, with the direction)."""
        with self._fault_lock:
            return dict(self._stall_dir)

    @property
    def rotator_edge(self) -> bool:
        """True when the last rotator feedback said it is fully palmar or lateral."""
        return self._rotator_edge

    def quick_grip(self, grip: codec.QuickGrip | int) -> None:
        """Select a firmware quick grip (``QuickGrip.NORMAL`` gives digit control back).

        :raises CommandRangeError: unknown code. :raises NotEnabledError: not enabled.
        :raises SafetyFaultError: a digit's feedback is lost (the firmware, not the driver,
            picks which digits a grip moves, so any lost digit refuses every moving grip).
        """
        self._require_command(CommandMode.DIGIT_VELOCITY)
        frame = codec.encode_quick_grip(grip)
        if frame[1][3] != codec.QuickGrip.NORMAL:
            with self._lock:
                lost = [d for d, st in self._digits.items() if st.lost or (FaultKind.FEEDBACK_LOST, d) in self._latched]
            if lost:
                raise SafetyFaultError(f"{', '.join(lost)} has no feedback (lost for > {self.config.feedback_timeout_s:g} s):"
                                       " refusing a quick grip that may move it; clear_faults() once it reports again")
        self._touch()
        self._send(frame)
        # the firmware moves the digits itself; keep the watchdog armed while it may
        self._grip_until = self.clock.now() + QUICK_GRIP_MOTION_S

    def request_grip(self, timeout: float = 0.1) -> codec.QuickGrip:
        """Ask the hand which grip is active. :raises DeviceTimeoutError: no reply in time."""
        self._require_open()
        return self._request(codec.encode_grip_request(), codec.GRIP_REPLY_ID, timeout)  # type: ignore[no-any-return]

    def request_serial_number(self, timeout: float = 0.1) -> str:
        """Ask the hand for its serial number. :raises DeviceTimeoutError: no reply in time."""
        self._require_open()
        return str(self._request(codec.encode_serial_request(), codec.SERIAL_REPLY_ID, timeout))

    def _request(self, frame: tuple[int, bytes], reply_id: int, timeout: float) -> Any:
        with self._lock:
            self._replies.pop(reply_id, None)
            self._reply_event.clear()
        self._send(frame)
        self._wait_for(lambda: reply_id in self._replies, timeout, f"reply 0x{reply_id:03X}")
        with self._lock:
            return self._replies.pop(reply_id)

    def _wait_for(self, done: Any, timeout: float, what: str) -> None:
        """Wait until ``done()``: advancing a SimClock in service steps, or on the reply event."""
        deadline = self.clock.now() + timeout
        while not done():
            left = deadline - self.clock.now()
            if left <= 1e-12:
                raise DeviceTimeoutError(f"{self._info.backend}: no {what} within {timeout:g} s")
            if self._poll_mode():
                self.clock.sleep(min(left, self.config.service_period_s))
                self.drain()
            else:
                self._reply_event.wait(min(left, self.config.service_period_s))
                self._reply_event.clear()
