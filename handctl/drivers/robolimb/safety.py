"""The Robo-Limb driver's safety service: stall stops, feedback loss, the watchdog and stop retries.

Kept apart from command handling (:mod:`~handctl.drivers.robolimb.driver`) so that what
makes the hand safe can be read on one page. The service runs on every feedback frame
(:meth:`SafetyService.on_feedback`) and every service tick (:meth:`SafetyService.tick`,
``service_period_s``); it decides, the driver sends. Faults go through the Hand latch rule
(``HandBase._report``): a stall latches per digit and direction, a feedback loss per digit,
a watchdog trip for the whole hand (which disables it). Latched safety state lives in the
latch table, apart from the bounded queue of diagnostic events, so a flood of corrupt
frames can never push a stall or a feedback loss out before the application sees it.
"""

from __future__ import annotations

import dataclasses
import math
import threading
from typing import TYPE_CHECKING

from ...types import DigitMotion, DigitStatus, FaultKind
from . import codec
from .timing import Timer

if TYPE_CHECKING:
    from .driver import RoboLimbHand

__all__ = ["DigitState", "SafetyService", "STOP_RETRY_S", "STALL_OF"]

#: how often a stop that failed to send is tried again (one feedback period: a dead adapter
#: is not hammered, and its BUS_ERROR faults do not flood the log at the service rate), s
STOP_RETRY_S = 0.02
#: firmware stall status -> the motion that ran into it
STALL_OF = {DigitStatus.STALLED_CLOSED: DigitMotion.CLOSE, DigitStatus.STALLED_OPEN: DigitMotion.OPEN}


@dataclasses.dataclass
class DigitState:
    """What the driver knows about one digit (guarded by the driver lock)."""

    feedback: codec.DigitFeedback | None = None
    feedback_t: float = math.nan
    #: no feedback for longer than ``feedback_timeout_s`` (the condition; the fault latches apart)
    lost: bool = False
    commanded: DigitMotion = DigitMotion.STOP
    #: a stop (timed, stall, watchdog, stop()...) failed to send: retried every STOP_RETRY_S
    stop_pending: bool = False
    #: feedback frames decoded with bits outside the documented fields (logged once per digit)
    unexpected_frames: int = 0
    timers: list[Timer] = dataclasses.field(default_factory=list)
    #: held while deciding and sending one command to this digit, so a timer that is already
    #: running cannot send its motion after a stop from another thread (taken before the driver lock)
    command_lock: threading.RLock = dataclasses.field(default_factory=threading.RLock)


class SafetyService:
    """Watches one :class:`~handctl.drivers.robolimb.driver.RoboLimbHand`; see the module docstring."""

    def __init__(self, hand: RoboLimbHand) -> None:
        self._hand = hand
        self._next_stop_retry = -math.inf

    def reset(self) -> None:
        self._next_stop_retry = -math.inf

    def on_feedback(self, st: DigitState, fb: codec.DigitFeedback, now: float) -> bool:
        """Account for one feedback frame (driver lock held); True when the digit must be stopped."""
        st.feedback, st.feedback_t, st.lost = fb, now, False
        stalled_dir = STALL_OF.get(fb.status)
        if stalled_dir is None or st.commanded != stalled_dir:
            return False
        # The firmware stops pushing by itself on contact; the driver also sends a stop (the
        # digit must not start again on a later frame) and latches the stall per direction.
        st.commanded = DigitMotion.STOP
        self._hand._cancel_timers(st)
        way = "closing" if stalled_dir == DigitMotion.CLOSE else "opening"
        self._hand._fault(FaultKind.STALL, fb.name, f"{fb.name} stalled {way} at {fb.current_a * 1000:.1f} mA: stopped",
                          direction=stalled_dir)
        return True

    def tick(self, now: float) -> None:
        """One service tick: retry failed stops, detect feedback loss, run the watchdog."""
        hand, config = self._hand, self._hand.config
        lost: list[str] = []
        with hand._lock:
            # a stop that could not be sent leaves the digit running while the driver thinks
            # it stopped (commanded STOP, no timers): keep trying until the bus takes it
            retry = [n for n, st in hand._digits.items() if st.stop_pending] if now >= self._next_stop_retry else []
            if retry:
                self._next_stop_retry = now + STOP_RETRY_S
            for name, st in hand._digits.items():
                if hand._supervising and not st.lost and now - st.feedback_t > config.feedback_timeout_s:
                    st.lost = True
                    if config.stop_on_feedback_loss and st.commanded != DigitMotion.STOP:
                        lost.append(name)
                    hand._fault(FaultKind.FEEDBACK_LOST, name, f"no feedback from {name} for {now - st.feedback_t:.3f} s"
                                + (": stopped" if name in lost else ""))
            moving = now < hand._grip_until or any(st.commanded != DigitMotion.STOP or st.timers
                                                   for st in hand._digits.values())
            expired = hand.is_enabled and moving and now - hand._last_command_s > config.watchdog_s
        if retry:
            hand._send_stops(tuple(retry), raise_errors=False)
        if lost:
            hand._send_stops(tuple(lost), raise_errors=False)
        if expired:
            hand._send_stops(hand.info.digits, raise_errors=False)
            # a fault of the whole hand: the latch rule disables it (enable() to resume)
            hand._fault(FaultKind.WATCHDOG, None, f"no command or heartbeat for {now - hand._last_command_s:.3f} s:"
                        " stopped every digit and disabled the hand; enable() to resume")
