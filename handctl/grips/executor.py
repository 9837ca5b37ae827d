"""Run timed digit commands (a grip step or a transition plan) on any velocity-mode hand.

The executor is a small state machine the caller drives: :meth:`GripExecutor.start` takes a
plan, :meth:`GripExecutor.poll` sends every command that is due (starts ordered by start
time, each digit stopped once its send time has run), :meth:`GripExecutor.cancel` stops
everything. :meth:`GripExecutor.run` is the blocking convenience: it polls and sleeps on
the injected clock until the plan is done (on a :class:`~handctl.clock.SimClock` that takes
no real time). Between commands the executor refreshes the hand's watchdog with
``heartbeat()`` so long motions are not cut short. Any error from the hand stops every
digit before it propagates.
"""

from __future__ import annotations

import enum
import logging
import math
import threading
from dataclasses import dataclass

from ..clock import Clock
from ..errors import ConfigError, DeviceStateError, SafetyFaultError
from ..interfaces import Hand
from ..types import DigitMotion
from .model import GripStep

__all__ = ["TimedCommand", "MotionPlan", "GripExecutor", "ExecutorState", "ExecutionReport"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TimedCommand:
    """One digit motion of a plan.

    :ivar digit: digit name (``thumb`` .. ``rotator``).
    :ivar motion: close, open or stop.
    :ivar velocity: hand velocity units (10..297 on the Robo-Limb).
    :ivar start_s: s from the start of the plan.
    :ivar duration_s: s the motion lasts before the digit is stopped (0 for a stop).
    """

    digit: str
    motion: DigitMotion
    velocity: float
    start_s: float
    duration_s: float

    @property
    def end_s(self) -> float:
        return self.start_s + (self.duration_s if self.motion != DigitMotion.STOP else 0.0)


@dataclass(frozen=True)
class MotionPlan:
    """Timed commands, in the order they were planned."""

    commands: tuple[TimedCommand, ...] = ()

    @classmethod
    def from_step(cls, step: GripStep, offset_s: float = 0.0) -> MotionPlan:
        """The commands of an XML step (ms) as a plan (s), shifted by ``offset_s``."""
        return cls(tuple(TimedCommand(c.digit_name, c.state, float(c.velocity), offset_s + c.start_ms / 1000.0,
                                      c.send_ms / 1000.0 if c.state != DigitMotion.STOP else 0.0)
                         for c in step.commands))

    def __add__(self, other: MotionPlan) -> MotionPlan:
        return MotionPlan(self.commands + other.commands)

    @property
    def duration_s(self) -> float:
        """End of the last motion, s from the start of the plan."""
        return max((c.end_s for c in self.commands), default=0.0)

    def digits(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(c.digit for c in self.commands))


class ExecutorState(str, enum.Enum):
    IDLE = "idle"
    RUNNING = "running"
    DONE = "done"
    CANCELLED = "cancelled"
    FAILED = "failed"


@dataclass(frozen=True)
class ExecutionReport:
    """How a plan ran. Times are on the executor's clock, s.

    :ivar started_s: when the plan started. :ivar finished_s: when its last command was
        due (the last digit stopped), or when it was cancelled / failed.
    :ivar commands_sent: motion and stop commands sent to the hand.
    """

    state: ExecutorState
    started_s: float
    finished_s: float
    commands_sent: int
    error: str = ""

    @property
    def duration_s(self) -> float:
        return self.finished_s - self.started_s


# Event kinds at the same instant: stops before starts, so a digit stopped at t can be
# restarted at t.
_STOP, _START = 0, 1
# Times within this of each other are the same instant: float sums such as t0 + start + send
# must not leave a command a few ulps short of due (a sleep that small would not advance).
_TIME_EPS = 1e-9


class GripExecutor:
    """Non-blocking, cancellable executor of timed digit commands on one hand.

    :param hand: an open, enabled hand with the ``digit_velocity`` command mode.
    :param clock: the clock to schedule on (the hand's own clock for a fake).
    :param heartbeat_s: refresh the hand's watchdog at least this often while running, s.
    :param timed_motions: also pass each motion's duration to ``move_digit`` so the hand
        (or its driver) times the stop itself; the executor's own stop follows regardless.
    :param stop_at_stall: while a digit moves, read the hand every ``stall_poll_s`` and stop
        the digit as soon as the hand reports it stalled in that direction (it rests against
        a stop or an object and cannot go further); the motion then counts as ended there.
        Off by default: the thesis's strategies run their timed commands to the end.
    :param stall_poll_s: how often to read the hand for stalls, s (the Robo-Limb reports
        every 20 ms).
    """

    def __init__(self, hand: Hand, clock: Clock, *, heartbeat_s: float = 0.1, timed_motions: bool = True,
                 stop_at_stall: bool = False, stall_poll_s: float = 0.02) -> None:
        if not heartbeat_s > 0:
            raise ConfigError(f"heartbeat_s must be > 0, got {heartbeat_s!r}")
        if not stall_poll_s > 0:
            raise ConfigError(f"stall_poll_s must be > 0, got {stall_poll_s!r}")
        self.hand, self.clock, self.heartbeat_s, self.timed_motions = hand, clock, float(heartbeat_s), timed_motions
        self.stop_at_stall, self.stall_poll_s = bool(stop_at_stall), float(stall_poll_s)
        self.state = ExecutorState.IDLE
        self._events: list[tuple[float, int, int, TimedCommand]] = []
        self._moving: dict[str, int] = {}
        self._next = 0
        self._t0 = 0.0
        self._last_beat = -math.inf
        self._sent = 0
        self._finished_s = 0.0
        self._error = ""
        self._lock = threading.RLock()

    # -- control -------------------------------------------------------------------------
    def start(self, plan: MotionPlan | GripStep) -> None:
        """Begin ``plan`` now.

        :raises RuntimeError: while another plan is running.
        :raises ConfigError: when the plan names a digit the hand does not have.
        """
        if isinstance(plan, GripStep):
            plan = MotionPlan.from_step(plan)
        with self._lock:
            if self.state == ExecutorState.RUNNING:
                raise DeviceStateError("a plan is already running: cancel() it or wait until it is done")
            unknown = sorted(set(plan.digits()) - set(self.hand.info.digits))
            if unknown:
                raise ConfigError(f"the plan moves {unknown}, which {self.hand.info.backend} does not have "
                                  f"(digits: {list(self.hand.info.digits)})")
            self._t0 = self.clock.now()
            events = []
            for seq, c in enumerate(plan.commands):
                if c.motion == DigitMotion.STOP:
                    events.append((self._t0 + c.start_s, _STOP, seq, c))
                else:
                    events.append((self._t0 + c.start_s, _START, seq, c))
                    events.append((self._t0 + c.end_s, _STOP, seq, c))
            events.sort(key=lambda e: (e[0], e[1], e[2]))
            self._events, self._next, self._sent, self._error = events, 0, 0, ""
            self._moving = {}  # digit -> seq of the motion it is running
            self._finished_s = self._t0
            self.state = ExecutorState.RUNNING
            self._last_beat = -math.inf
        self.poll()

    def poll(self) -> ExecutorState:
        """Send every command due by now; returns the state afterwards.

        :raises Exception: whatever the hand raised, after every digit was stopped.
        """
        with self._lock:
            if self.state != ExecutorState.RUNNING:
                return self.state
            now = self.clock.now()
            try:
                while self._next < len(self._events) and self._events[self._next][0] <= now + _TIME_EPS:
                    t, kind, seq, c = self._events[self._next]
                    self._next += 1
                    if kind == _START:
                        try:
                            self.hand.move_digit(c.digit, c.motion, c.velocity, c.duration_s if self.timed_motions else None)
                        except SafetyFaultError:
                            # A step drives digits into their end stops on purpose: a digit that
                            # already rests against the stop it is sent to (its stall latched,
                            # Hand.clear_faults) has nothing to do. Any other refusal fails the plan.
                            if not self.hand.read().stalled(c.digit, c.motion):
                                raise
                            self._sent -= 1  # not sent; its end (a stop) still keeps the step's timing
                        self._moving[c.digit] = seq
                    elif c.motion == DigitMotion.STOP or self._moving.get(c.digit) == seq:
                        self.hand.stop([c.digit])
                        self._moving.pop(c.digit, None)
                    else:
                        # The end of a motion that a later command of the same digit already
                        # superseded (back-to-back commands whose float end time lands just
                        # after the next start): stopping now would cut the new motion short.
                        continue
                    self._sent += 1
                    self._finished_s = t
                    self._last_beat = now
                if self.stop_at_stall and self._moving:
                    self._stop_stalled(now)
                if self._next >= len(self._events):
                    self.state = ExecutorState.DONE
                elif now - self._last_beat >= self.heartbeat_s - _TIME_EPS:
                    self.hand.heartbeat()
                    self._last_beat = now
            except Exception as exc:
                self._fail(exc)
                raise
            return self.state

    def _stop_stalled(self, now: float) -> None:
        """Stop every moving digit the hand reports stalled in its direction; drop the plan's
        events that only end those motions, so the plan is done when nothing else is left."""
        state = self.hand.read()
        motions = {seq: c for _, kind, seq, c in self._events if kind == _START}
        for digit, seq in list(self._moving.items()):
            c = motions.get(seq)
            if c is not None and state.stalled(digit, c.motion):
                self.hand.stop([digit])
                self._moving.pop(digit)
                self._sent += 1
                self._finished_s = max(self._finished_s, now)
                self._last_beat = now
        pending = self._events[self._next:]
        if all(kind == _STOP and c.motion != DigitMotion.STOP and self._moving.get(c.digit) != seq
               for _, kind, seq, c in pending):
            self._next = len(self._events)  # only ends of motions that already stopped remain

    def cancel(self) -> None:
        """Stop every digit and abandon the plan (no-op when nothing runs)."""
        with self._lock:
            if self.state != ExecutorState.RUNNING:
                return
            self.state = ExecutorState.CANCELLED
            self._finished_s = self.clock.now()
            self.hand.stop()

    def run(self, plan: MotionPlan | GripStep) -> ExecutionReport:
        """Start ``plan`` and wait on the clock until it is done; returns the report."""
        self.start(plan)
        while self.state == ExecutorState.RUNNING:
            due = self.next_due_s()
            wake = self._last_beat + self.heartbeat_s if due is None else min(due, self._last_beat + self.heartbeat_s)
            if self.stop_at_stall and self._moving:
                wake = min(wake, self.clock.now() + self.stall_poll_s)
            self.clock.sleep(max(0.0, wake - self.clock.now()))
            self.poll()
        return self.report()

    # -- state ---------------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return self.state in (ExecutorState.DONE, ExecutorState.CANCELLED, ExecutorState.FAILED)

    def next_due_s(self) -> float | None:
        """Clock time of the next command, or ``None`` when none is pending."""
        with self._lock:
            if self.state != ExecutorState.RUNNING or self._next >= len(self._events):
                return None
            return self._events[self._next][0]

    def report(self) -> ExecutionReport:
        return ExecutionReport(self.state, self._t0, self._finished_s, self._sent, self._error)

    def _fail(self, exc: BaseException) -> None:
        self.state = ExecutorState.FAILED
        self._error = f"{type(exc).__name__}: {exc}"
        self._finished_s = self.clock.now()
        try:
            self.hand.stop()
        except Exception as stop_exc:
            log.error("could not stop the hand after %s: %s", self._error, stop_exc)
