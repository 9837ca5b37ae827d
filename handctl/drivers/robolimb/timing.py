"""Timers for the Robo-Limb driver: timed stops, sequenced commands and its safety service.

On a clock that can schedule callbacks itself (:class:`~handctl.clock.SimClock`) timers
run at exact simulated instants, so a driver on an emulator is deterministic. On any other
clock (:class:`~handctl.clock.WallClock`, real hardware) one daemon thread runs them.
"""

from __future__ import annotations

import heapq
import itertools
import logging
import threading
from collections.abc import Callable
from typing import Protocol

from ...clock import Clock, SchedulingClock

__all__ = ["Scheduler", "Timer", "ClockScheduler", "ThreadScheduler", "scheduler_for"]

log = logging.getLogger(__name__)


class Timer(Protocol):
    def cancel(self) -> None: ...


class Scheduler(Protocol):
    def call_at(self, when: float, callback: Callable[[], None]) -> Timer: ...

    def close(self) -> None: ...


class ClockScheduler:
    """Timers on a :class:`~handctl.clock.SchedulingClock` (a SimClock)."""

    def __init__(self, clock: SchedulingClock) -> None:
        self._clock = clock
        self._handles: list[Timer] = []

    def call_at(self, when: float, callback: Callable[[], None]) -> Timer:
        handle: Timer = self._clock.call_at(when, callback)
        self._handles = [h for h in self._handles if not getattr(h, "cancelled", False)][-256:]
        self._handles.append(handle)
        return handle

    def close(self) -> None:
        for h in self._handles:
            h.cancel()
        self._handles.clear()


class _ThreadTimer:
    __slots__ = ("cancelled",)

    def __init__(self) -> None:
        self.cancelled = False

    def cancel(self) -> None:
        self.cancelled = True


class ThreadScheduler:
    """Timers run by one daemon thread that waits on a condition variable (real time)."""

    def __init__(self, clock: Clock, name: str = "robolimb-timers") -> None:
        self._clock = clock
        self._heap: list[tuple[float, int, _ThreadTimer, Callable[[], None]]] = []
        self._seq = itertools.count()
        self._cond = threading.Condition()
        self._closed = False
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def call_at(self, when: float, callback: Callable[[], None]) -> Timer:
        timer = _ThreadTimer()
        with self._cond:
            heapq.heappush(self._heap, (when, next(self._seq), timer, callback))
            self._cond.notify()
        return timer

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._heap.clear()
            self._cond.notify()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=1.0)

    def _run(self) -> None:
        while True:
            with self._cond:
                if self._closed:
                    return
                if not self._heap:
                    self._cond.wait()
                    continue
                when, _, timer, callback = self._heap[0]
                delay = when - self._clock.now()
                if delay > 0:
                    self._cond.wait(timeout=delay)
                    continue
                heapq.heappop(self._heap)
            if timer.cancelled:
                continue
            try:
                callback()
            except Exception:  # a failing timer must not stop the safety service
                log.exception("robolimb timer callback failed")


def scheduler_for(clock: Clock) -> Scheduler:
    """A :class:`ClockScheduler` on a :class:`~handctl.clock.SchedulingClock`, else a :class:`ThreadScheduler`."""
    if isinstance(clock, SchedulingClock):
        return ClockScheduler(clock)
    return ThreadScheduler(clock)
