"""Clocks: the only source of time in handctl.

Library code never reads the wall clock directly; every device and algorithm takes a
:class:`Clock`. :class:`WallClock` is ``time.monotonic`` for real hardware;
:class:`SimClock` stands still until told to advance, which makes simulations repeatable
bit for bit and lets them run faster than real time.
"""

from __future__ import annotations

import heapq
import itertools
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

from .errors import ConfigError

__all__ = ["Clock", "SchedulingClock", "Cancellable", "WallClock", "SimClock", "TimerHandle"]


@runtime_checkable
class Clock(Protocol):
    """A monotonic time source in seconds."""

    def now(self) -> float:
        """Current time in seconds (monotonic, arbitrary origin)."""
        ...

    def sleep(self, seconds: float) -> None:
        """Let ``seconds`` pass (really, or in simulation)."""
        ...


@runtime_checkable
class Cancellable(Protocol):
    """A scheduled callback that can be withdrawn."""

    def cancel(self) -> None: ...


@runtime_checkable
class SchedulingClock(Clock, Protocol):
    """A clock that runs callbacks at given instants itself (a :class:`SimClock`).

    Code that can use one (the Robo-Limb driver's timers, emulators emitting periodic
    frames) checks ``isinstance(clock, SchedulingClock)`` and otherwise runs its own thread.
    """

    def call_at(self, when: float, callback: Callable[[], None]) -> Cancellable:
        """Run ``callback()`` when the clock reaches ``when`` (s)."""
        ...


class WallClock:
    """Real monotonic time (``time.monotonic``); the default for hardware backends."""

    def now(self) -> float:
        return time.monotonic()

    def sleep(self, seconds: float) -> None:
        if seconds > 0:
            time.sleep(seconds)

    def __repr__(self) -> str:
        return "WallClock()"


@dataclass(order=True)
class TimerHandle:
    """A callback scheduled on a :class:`SimClock`; ``cancel()`` withdraws it."""

    when: float
    seq: int
    callback: Callable[[], None] = field(compare=False)
    cancelled: bool = field(default=False, compare=False)

    def cancel(self) -> None:
        self.cancelled = True


class SimClock:
    """Simulated time that advances only when told to.

    ``advance(dt)`` (or ``sleep(dt)``, so code written for a real clock runs unchanged)
    moves time forward and runs the callbacks scheduled with :meth:`call_at` in time
    order, with :meth:`now` reporting each callback's own time while it runs. Emulators
    use this to emit periodic frames (e.g. Robo-Limb feedback every 20 ms) at exact
    simulated instants.

    :param start: initial time in seconds.
    :raises ConfigError: for a non-finite start.
    """

    def __init__(self, start: float = 0.0) -> None:
        if not math.isfinite(start):
            raise ConfigError(f"start must be a finite number of seconds, got {start!r}")
        self._now = float(start)
        # heap of (when, seq, handle): tuples compare in C, the dataclass's __lt__ in Python
        self._timers: list[tuple[float, int, TimerHandle]] = []
        self._seq = itertools.count()
        # Emulator threads (e.g. a python-can Notifier) may schedule while another thread
        # advances; the lock keeps the heap consistent.
        self._lock = threading.RLock()

    def now(self) -> float:
        return self._now

    def call_at(self, when: float, callback: Callable[[], None]) -> TimerHandle:
        """Run ``callback()`` when simulated time reaches ``when`` (s).

        :raises ConfigError: for a non-finite ``when``.
        """
        if not math.isfinite(when):
            raise ConfigError(f"when must be a finite time in seconds, got {when!r}")
        with self._lock:
            handle = TimerHandle(max(float(when), self._now), next(self._seq), callback)
            heapq.heappush(self._timers, (handle.when, handle.seq, handle))
            return handle

    def call_later(self, delay: float, callback: Callable[[], None]) -> TimerHandle:
        """Run ``callback()`` ``delay`` seconds from now."""
        return self.call_at(self._now + max(0.0, delay), callback)

    def advance(self, seconds: float) -> None:
        """Move time forward by ``seconds`` (>= 0), running due callbacks in order.

        :raises ConfigError: for a negative or non-finite step.
        """
        if not (math.isfinite(seconds) and seconds >= 0):
            raise ConfigError(f"can only advance by a finite, non-negative number of seconds, got {seconds!r}")
        self.advance_to(self._now + seconds)

    def advance_to(self, when: float) -> None:
        """Move time forward to ``when`` (s); a time in the past is a no-op.

        :raises ConfigError: for ``nan`` or an infinite time (with a periodic callback
            scheduled, advancing to infinity would never return).
        """
        if not math.isfinite(when):
            raise ConfigError(f"can only advance to a finite time in seconds, got {when!r}")
        with self._lock:
            timers = self._timers
            while timers and timers[0][0] <= when:
                handle = heapq.heappop(timers)[2]
                if handle.cancelled:
                    continue
                self._now = max(self._now, handle.when)
                handle.callback()
            self._now = max(self._now, float(when))

    def next_timer(self) -> float | None:
        """Time of the earliest pending callback, or ``None``."""
        with self._lock:
            while self._timers and self._timers[0][2].cancelled:
                heapq.heappop(self._timers)
            return self._timers[0][0] if self._timers else None

    def sleep(self, seconds: float) -> None:
        if seconds > 0:
            self.advance(seconds)

    def __repr__(self) -> str:
        return f"SimClock(now={self._now!r})"
