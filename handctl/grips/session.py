"""The pre-grasp session of thesis section 3.1 / figure 4.7, on any Hand, Camera and trigger.

States::

    VISION --QR recognised--> PRESHAPING --done--> READY --close--> CLOSING --done--> HOLDING
                                  ^                  |  ^                             |   |
                                  +--new object------+  +--done-- OPENING <---open----+   |
                                                                                          |
                              (triple-step) HOLDING --close--> CLICKING --done--> HOLDING +

The camera is watched while the hand is empty (VISION, READY): a newly recognised object
pre-shapes the hand for its grip with the chosen transition strategy. While the hand holds
something, vision is ignored, so a code glimpsed mid-task never changes the grip. Trigger
commands that arrive while digits are moving, or that the grip does not use (a passive
grip has no close), are recorded as ignored.
"""

from __future__ import annotations

import enum
import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from ..clock import Clock
from ..interfaces import Hand
from ..triggers.grip import GripCommand, GripTrigger
from ..vision.selector import PregraspSelector
from .executor import ExecutorState, GripExecutor, MotionPlan
from .model import Grip, GripCategory
from .transitions import TransitionStrategy, make_strategy

__all__ = ["PreshapeSession", "SessionState", "SessionEvent"]

log = logging.getLogger(__name__)


class SessionState(str, enum.Enum):
    VISION = "vision"
    PRESHAPING = "preshaping"
    READY = "ready"
    CLOSING = "closing"
    HOLDING = "holding"
    CLICKING = "clicking"
    OPENING = "opening"
    FAILED = "failed"


@dataclass(frozen=True)
class SessionEvent:
    """Something that happened: ``kind`` is recognised, preshaped, closed, clicked,
    released, ignored or failed; ``grip`` the grip concerned; ``detail`` free text."""

    timestamp: float
    kind: str
    grip: str = ""
    detail: str = ""


_AFTER = {SessionState.PRESHAPING: (SessionState.READY, "preshaped"),
          SessionState.CLOSING: (SessionState.HOLDING, "closed"),
          SessionState.CLICKING: (SessionState.HOLDING, "clicked"),
          SessionState.OPENING: (SessionState.READY, "released")}


class PreshapeSession:
    """Vision -> automatic pre-shape -> triggered close -> triggered open -> release.

    :param hand: open, enabled, velocity mode.
    :param selector: camera + QR decoder + payload mapping.
    :param trigger: close / open commands (keyboard simulator or EMG).
    :param grips: grip name -> grip (e.g. :func:`~handctl.grips.load_library`).
    :param clock: the clock hand, camera and trigger run on.
    :param strategy: transition strategy name or object (default closed loop).
    :param on_event: called with every :class:`SessionEvent` as it happens.
    """

    def __init__(self, hand: Hand, selector: PregraspSelector, trigger: GripTrigger, grips: Mapping[str, Grip],
                 clock: Clock, *, strategy: str | TransitionStrategy = "closed_loop",
                 on_event: Callable[[SessionEvent], None] | None = None) -> None:
        self.hand, self.selector, self.trigger, self.grips, self.clock = hand, selector, trigger, grips, clock
        # by name: planned with the travel times of the hand it drives (DeviceInfo.travel)
        self.strategy = make_strategy(strategy, hand.info.travel) if isinstance(strategy, str) else strategy
        self.on_event = on_event
        self.executor = GripExecutor(hand, clock)
        self.state = SessionState.VISION
        self.grip: Grip | None = None
        self.events: list[SessionEvent] = []

    def _emit(self, kind: str, detail: str = "") -> None:
        ev = SessionEvent(self.clock.now(), kind, self.grip.name if self.grip else "", detail)
        self.events.append(ev)
        log.info("%.3f %s %s %s", ev.timestamp, kind, ev.grip, detail)
        if self.on_event is not None:
            self.on_event(ev)

    def _acknowledge_stalls(self) -> None:
        # A transition drives digits into their end stops on purpose, and every Hand latches
        # a stall and refuses that direction until it is acknowledged (Hand.clear_faults):
        # the previous grip's stalls are known and expected here.
        self.hand.clear_faults()

    def _start(self, plan: MotionPlan, state: SessionState) -> None:
        self.executor.start(plan)
        self.state = state
        self._finish_if_done()

    def _finish_if_done(self) -> None:
        if self.executor.state == ExecutorState.DONE and self.state in _AFTER:
            self.state, kind = _AFTER[self.state]
            self._emit(kind)

    def step(self) -> SessionState:
        """One turn of the loop: advance running motions, then look at the camera (hand
        empty) and the trigger. Never blocks. :raises Exception: any error (hand, camera,
        trigger), after every digit of a running plan was stopped (the session is then FAILED)."""
        try:
            return self._step()
        except Exception as exc:
            self.state = SessionState.FAILED
            # the error may come from the trigger, camera or planner while a plan runs:
            # stop the hand here too (a no-op when the executor already failed and stopped it)
            try:
                self.executor.cancel()
            except Exception as stop_exc:
                log.error("could not stop the hand after %s: %s", exc, stop_exc)
            self._emit("failed", f"{type(exc).__name__}: {exc}")
            raise

    def _step(self) -> SessionState:
        if self.state == SessionState.FAILED:
            return self.state
        moving = self.state in _AFTER
        if moving:
            self.executor.poll()
            self._finish_if_done()
        else:
            self.hand.heartbeat()
        commands = self.trigger.poll()
        if self.state in (SessionState.VISION, SessionState.READY):
            sel = self.selector.poll(timeout=0.0)
            if sel is not None and sel.grip in self.grips and (self.grip is None or sel.grip != self.grip.name):
                self.grip = self.grips[sel.grip]
                self._emit("recognised", f"payload {sel.payload!r}")
                self._acknowledge_stalls()
                self._start(self.strategy.plan(self.grip, self.hand.read()), SessionState.PRESHAPING)
                ignored, commands = commands, []
                for c in ignored:
                    self._emit("ignored", f"{c.command.value} during pre-shaping")
        for cmd in commands:
            self._command(cmd.command)
        return self.state

    def _command(self, cmd: GripCommand) -> None:
        g = self.grip
        if cmd == GripCommand.TOGGLE:
            cmd = GripCommand.OPEN if self.state == SessionState.HOLDING else GripCommand.CLOSE
        if self.state in _AFTER or g is None:
            self._emit("ignored", f"{cmd.value} while {self.state.value}")
            return
        if g.category == GripCategory.PASSIVE:
            self._emit("ignored", f"{cmd.value}: a passive grip does not move")
            return
        if cmd == GripCommand.CLOSE and self.state == SessionState.READY:
            self._start(MotionPlan.from_step(g.close), SessionState.CLOSING)
        elif cmd == GripCommand.CLOSE and self.state == SessionState.HOLDING and g.click is not None:
            self._start(MotionPlan.from_step(g.click), SessionState.CLICKING)
        elif cmd == GripCommand.OPEN and self.state == SessionState.HOLDING:
            self._start(MotionPlan.from_step(g.open), SessionState.OPENING)
        else:
            self._emit("ignored", f"{cmd.value} while {self.state.value}")

    def run_for(self, seconds: float, tick_s: float = 0.01) -> None:
        """Step for ``seconds`` on the clock, sleeping ``tick_s`` (or until the next due
        command) between steps."""
        end = self.clock.now() + seconds
        while self.clock.now() < end - 1e-12:
            self.step()
            due = self.executor.next_due_s()
            wake = min(end, self.clock.now() + tick_s, due if due is not None else end)
            self.clock.sleep(max(wake - self.clock.now(), 1e-6))
