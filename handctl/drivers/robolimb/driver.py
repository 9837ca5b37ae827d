"""``robolimb+can``: the Touch Bionics Robo-Limb as a :class:`~handctl.interfaces.Hand`.

Works over any python-can bus (PCAN, SocketCAN, slcan, ``virtual``)::

    robolimb+can://pcan/PCAN_USBBUS1?bitrate=1000000&watchdog_s=0.5
    robolimb+can://socketcan/can0
    robolimb+can://virtual/<channel>

Frames go through :mod:`~handctl.drivers.robolimb.codec`. On a real clock one
``can.Notifier`` thread handles feedback and one timer thread runs timed stops and the
safety service; on a :class:`~handctl.clock.SimClock` both run as clock callbacks (the bus
is drained on every service tick), which makes a driver on the emulator deterministic.

Safety: commands only when enabled; a watchdog stops every digit when nothing refreshed
it for ``watchdog_s``; a digit without feedback for ``feedback_timeout_s`` is reported
(``FEEDBACK_LOST``, status UNKNOWN) and stopped; a stall is reported, the digit is sent a
stop, and further commands into the stall are refused until it is moved the other way;
send failures are retried ``send_retries`` times and then raised as
:class:`~handctl.errors.DeviceError`, and a stop that still failed is sent again every
``STOP_RETRY_S`` until the bus takes it; ``close()`` always tries to stop every digit first.
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import math
import threading
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from ...clock import Clock
from ...errors import DeviceError, DeviceTimeoutError, ProtocolError, SafetyFaultError
from ...lifecycle import DeviceBase, HandBase
from ...listener import CurrentListener, ListenerCalibration
from ...registry import BackendURL, config_from_url, url_form_of
from ...types import CommandMode, DeviceInfo, DigitMotion, DigitStatus, FaultKind, HandFault, HandState
from . import codec
from .config import RoboLimbConfig
from .timing import Scheduler, Timer, scheduler_for

__all__ = ["RoboLimbHand", "RoboLimbConfig"]

log = logging.getLogger(__name__)
DIGIT_NAMES = tuple(codec.DIGITS.values())
#: how long a quick grip may keep digits moving (the slowest digit's full travel, with margin), s
QUICK_GRIP_MOTION_S = 2.0
#: how often a stop that failed to send is tried again (one feedback period: a dead adapter
#: is not hammered, and its BUS_ERROR faults do not flood the log at the service rate), s
STOP_RETRY_S = 0.02
_STALL_OF = {DigitStatus.STALLED_CLOSED: DigitMotion.CLOSE, DigitStatus.STALLED_OPEN: DigitMotion.OPEN}


@dataclasses.dataclass
class _Digit:
    """What the driver knows about one digit (guarded by the driver lock)."""

    feedback: codec.DigitFeedback | None = None
    feedback_t: float = math.nan
    lost: bool = False
    commanded: DigitMotion = DigitMotion.STOP
    stall_block: DigitMotion | None = None
    #: a stop (timed, stall, watchdog, stop()...) failed to send: retried every STOP_RETRY_S
    stop_pending: bool = False
    timers: list[Timer] = dataclasses.field(default_factory=list)
    #: held while deciding and sending one command to this digit, so a timer that is already
    #: running cannot send its motion after a stop from another thread (taken before ``_lock``)
    command_lock: threading.RLock = dataclasses.field(default_factory=threading.RLock)


class _NotifierListener:
    """What the driver gives ``can.Notifier``: its frames go to ``on_message``; an error from
    ``bus.recv`` is recorded and the receive thread carries on (a plain callback has no
    ``on_error``, and python-can then lets the error end the thread: feedback would be lost
    for good after one transient adapter error)."""

    #: pause after a receive error so a dead adapter does not spin the thread, s
    ERROR_BACKOFF_S = 0.01

    def __init__(self, hand: RoboLimbHand) -> None:
        self._hand = hand

    def __call__(self, msg: Any) -> None:
        self._hand.on_message(msg)

    def on_error(self, exc: Exception) -> None:
        self._hand._fault(FaultKind.BUS_ERROR, None, f"receive failed: {type(exc).__name__}: {exc}")
        self._hand.clock.sleep(self.ERROR_BACKOFF_S)


class RoboLimbHand(HandBase):
    """The Robo-Limb over CAN. See the module docstring.

    :param config: options (or give them as keyword arguments).
    :param bus: an already-built ``can.BusABC``; the driver then neither creates nor shuts it down.
    :param clock: time source (WallClock by default; the emulator's SimClock in simulation).
    :param calibration: listener calibration (overrides ``config.calibration``).
    """

    interface: ClassVar[str] = "Hand"
    url_form: ClassVar[str] = url_form_of("robolimb+can")
    description: ClassVar[str] = "Touch Bionics Robo-Limb over CAN (python-can: pcan, socketcan, virtual...)"

    def __init__(self, config: RoboLimbConfig | None = None, *, bus: Any = None, clock: Clock | None = None,
                 calibration: ListenerCalibration | None = None, **options: Any) -> None:
        super().__init__(clock=clock)
        self.config = config if config is not None else RoboLimbConfig(**options)
        self._given_bus = bus
        self._bus: Any = None
        self._notifier: Any = None
        self._scheduler: Scheduler | None = None
        self._service_timer: Timer | None = None
        self._running = False
        self._lock = threading.RLock()
        # python-can buses are not all thread-safe; sends come from the caller, the Notifier
        # (stall stops) and the timer thread (watchdog, timed stops)
        self._send_lock = threading.Lock()
        self._grip_until = -math.inf
        self._next_stop_retry = -math.inf
        self._digits = {d: _Digit() for d in DIGIT_NAMES}
        self._faults: collections.deque[HandFault] = collections.deque(maxlen=256)
        self._replies: dict[int, Any] = {}
        self._reply_event = threading.Event()
        self._rotator_edge = False
        self._calibration = calibration
        self.listener = CurrentListener(calibration)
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
            extra={"bitrate": c.bitrate, "watchdog_s": c.watchdog_s, "feedback_timeout_s": c.feedback_timeout_s,
                   "current_alignment": c.current_alignment, "quick_grips": [g.name for g in codec.QuickGrip]},
        )

    # -- lifecycle -----------------------------------------------------------------------
    def _poll_mode(self) -> bool:
        mode = self.config.receive
        return mode == "poll" or (mode == "auto" and callable(getattr(self.clock, "call_at", None)))

    def _open(self) -> None:
        import can  # lazily: python-can is only needed once a real bus is opened

        if self.config.calibration is not None and self._calibration is None:
            self.listener = CurrentListener(ListenerCalibration.load(self.config.calibration))
        if self._given_bus is not None:
            self._bus = self._given_bus
        else:
            try:
                self._bus = can.Bus(interface=self.config.interface, channel=self.config.channel, bitrate=self.config.bitrate)
            except (can.CanError, OSError, ValueError, ImportError) as exc:
                raise DeviceError(f"cannot open CAN {self.config.interface}/{self.config.channel}: {exc}") from exc
        now = self.clock.now()
        with self._lock:
            for st in self._digits.values():
                st.feedback, st.feedback_t, st.lost, st.commanded, st.stall_block = None, now, False, DigitMotion.STOP, None
                st.stop_pending = False
        self._scheduler = scheduler_for(self.clock)
        self._running = True  # before the first service tick, which may run inside open()
        if not self._poll_mode():
            self._notifier = can.Notifier(self._bus, [_NotifierListener(self)], timeout=0.05)
        self._service_timer = self._scheduler.call_at(now + self.config.service_period_s, self._service)
        serial = self._fetch_serial()
        self._info = self._make_info(serial)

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
        self._running = False
        if self._service_timer is not None:
            self._service_timer.cancel()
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
        if getattr(msg, "is_error_frame", False):
            self._fault(FaultKind.BUS_ERROR, None, "error frame on the bus")
            return
        if getattr(msg, "is_remote_frame", False) or getattr(msg, "is_extended_id", False):
            self.rx_ignored += 1
            return
        frame_id, data = int(msg.arbitration_id), bytes(msg.data)
        if codec.FEEDBACK_BASE_ID < frame_id <= codec.FEEDBACK_BASE_ID + 6:
            try:
                fb = codec.decode_feedback(frame_id, data, alignment=self.config.current_alignment)
            except ProtocolError as exc:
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
        stop_needed = False
        with self._lock:
            st = self._digits[name]
            st.feedback, st.feedback_t = fb, now
            if st.lost:
                st.lost = False
            if name == "rotator":
                self._rotator_edge = fb.rotator_edge
            self.listener.update(name, now, int(fb.status), fb.current_a)
            stalled_dir = _STALL_OF.get(fb.status)
            if stalled_dir is not None and st.commanded == stalled_dir:
                st.commanded, st.stall_block = DigitMotion.STOP, stalled_dir
                self._cancel_timers(st)
                self._fault(FaultKind.STALL, name, f"{name} stalled {'closed' if stalled_dir == DigitMotion.CLOSE else 'open'}"
                            f" at {fb.current_a * 1000:.1f} mA: stopped")
                stop_needed = True
        if stop_needed:
            self._send_stops((name,), raise_errors=False)

    # -- safety service ------------------------------------------------------------------------
    def _service(self) -> None:
        if not self._running or self._scheduler is None:
            return
        now = self.clock.now()
        self._service_timer = self._scheduler.call_at(now + self.config.service_period_s, self._service)
        if self._poll_mode():
            self.drain()
        lost: list[str] = []
        with self._lock:
            # a stop that could not be sent leaves the digit running while the driver thinks
            # it stopped (commanded STOP, no timers): keep trying until the bus takes it
            retry = [name for name, st in self._digits.items() if st.stop_pending] if now >= self._next_stop_retry else []
            if retry:
                self._next_stop_retry = now + STOP_RETRY_S
            for name, st in self._digits.items():
                if not st.lost and now - st.feedback_t > self.config.feedback_timeout_s:
                    st.lost = True
                    self._fault(FaultKind.FEEDBACK_LOST, name, f"no feedback from {name} for {now - st.feedback_t:.3f} s")
                    if self.config.stop_on_feedback_loss and st.commanded != DigitMotion.STOP:
                        lost.append(name)
            moving = now < self._grip_until or any(st.commanded != DigitMotion.STOP or st.timers for st in self._digits.values())
            expired = self._is_enabled and moving and now - self._last_command_s > self.config.watchdog_s
        if retry:
            self._send_stops(tuple(retry), raise_errors=False)
        if lost:
            self._send_stops(tuple(lost), raise_errors=False)
        if expired:
            self._fault(FaultKind.WATCHDOG, None, f"no command or heartbeat for {now - self._last_command_s:.3f} s: stopped every digit")
            self._send_stops(DIGIT_NAMES, raise_errors=False)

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

    def _fault(self, kind: FaultKind, digit: str | None, detail: str) -> None:
        with self._lock:
            self._faults.append(HandFault(kind, self.clock.now(), digit, detail))
        # stalls happen on every grasp and corrupt frames can come by the hundred on a noisy
        # bus: both are in HandState.faults; only the safety stops go to the warning log
        level = {FaultKind.CORRUPT_FRAME: logging.DEBUG, FaultKind.STALL: logging.INFO}.get(kind, logging.WARNING)
        log.log(level, "robolimb %s%s: %s", kind.value, f" ({digit})" if digit else "", detail)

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
                    self._send(codec.encode_digit_command(codec.DIGIT_NUMBERS[name], DigitMotion.STOP, 0))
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
    def _cancel_timers(st: _Digit) -> None:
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
                if motion != DigitMotion.STOP:
                    if st.lost:
                        raise SafetyFaultError(f"{digit} has no feedback (lost for > {self.config.feedback_timeout_s:g} s): refusing to move it")
                    if st.stall_block == motion:
                        raise SafetyFaultError(f"{digit} stalled while {'closing' if motion == DigitMotion.CLOSE else 'opening'};"
                                               " move it the other way before driving it that way again")
                self._cancel_timers(st)
            self._command(digit, motion, velocity)
            if duration_s is not None and motion != DigitMotion.STOP:
                self._schedule(digit, self.clock.now() + duration_s, DigitMotion.STOP, 0)

    def _command(self, digit: str, motion: DigitMotion, velocity: float) -> None:
        v = int(round(velocity)) if motion != DigitMotion.STOP else 0
        self._send(codec.encode_digit_command(codec.DIGIT_NUMBERS[digit], motion, v))
        with self._lock:
            st = self._digits[digit]
            st.commanded, st.stop_pending = motion, False  # sent: it supersedes a failed stop
            if motion != DigitMotion.STOP:
                st.stall_block = None if st.stall_block != motion else st.stall_block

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
                    elif self._is_enabled and st.stall_block != motion and not st.lost:
                        self._command(digit, motion, velocity)
                except DeviceError:
                    pass  # already recorded as a BUS_ERROR fault

        st = self._digits[digit]
        timer = self._scheduler.call_at(when, fire)
        with self._lock:
            st.timers.append(timer)

    def _sequence(self, first: Sequence[str], later: Sequence[str], motion: DigitMotion, velocity: float) -> None:
        now = self.clock.now()
        with self._lock:
            # as move_digit: a digit without feedback is not driven (checked before any is)
            lost = [d for d in tuple(first) + tuple(later) if self._digits[d].lost]
            if lost:
                raise SafetyFaultError(f"{', '.join(lost)} has no feedback (lost for > {self.config.feedback_timeout_s:g} s):"
                                       " refusing to move the hand")
            for d in tuple(first) + tuple(later):
                self._cancel_timers(self._digits[d])
        for d in first:
            with self._digits[d].command_lock:
                if self._digits[d].stall_block != motion:  # already against that stop: nothing to do
                    self._command(d, motion, velocity)
        for d in later:
            with self._digits[d].command_lock:
                if self._digits[d].stall_block != motion:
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
            faults = tuple(self._faults)
            self._faults.clear()
            closure = self.listener.closures(DIGIT_NAMES, now)
        return HandState(timestamp=now, digits=DIGIT_NAMES, status=np.array(status, dtype=np.uint8),
                         current_a=np.array(current), closure=closure, feedback_age_s=np.array(age),
                         enabled=self._is_enabled, faults=faults)

    # -- extras ----------------------------------------------------------------------------------
    def stalled(self) -> dict[str, DigitMotion]:
        """Digits refused further motion into a stall, and the refused direction."""
        with self._lock:
            return {d: st.stall_block for d, st in self._digits.items() if st.stall_block is not None}

    def clear_stall(self, digits: Sequence[str] | None = None) -> None:
        """Acknowledge stalls (e.g. the object was taken away) so ``digits`` (all when
        ``None``) may be driven that way again. :raises CommandRangeError: unknown digit."""
        self._require_open()
        names = self._info.digits if digits is None else tuple(self._check_digit(d) for d in digits)
        with self._lock:
            for d in names:
                self._digits[d].stall_block = None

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
                lost = [d for d, st in self._digits.items() if st.lost]
            if lost:
                raise SafetyFaultError(f"{', '.join(lost)} has no feedback (lost for > {self.config.feedback_timeout_s:g} s):"
                                       " refusing a quick grip that may move it")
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

    def _fetch_serial(self) -> str | None:
        if self.config.serial_timeout_s <= 0:
            return None
        try:
            return str(self._request(codec.encode_serial_request(), codec.SERIAL_REPLY_ID, self.config.serial_timeout_s))
        except (DeviceTimeoutError, DeviceError) as exc:
            log.info("no serial number from the hand: %s", exc)
            return None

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
