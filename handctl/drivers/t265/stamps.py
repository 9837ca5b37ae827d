"""Camera time to handctl time, and frames missed from frame numbers (pure, no I/O)."""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["CameraClockMap", "FrameCounter"]


class CameraClockMap:
    """Maps the camera's timestamps (ms) onto the backend clock (s).

    ``stamp = camera_s + offset``, with ``offset`` the smallest ``arrival - camera_s`` seen
    since the last :meth:`reset`: the frame that arrived with the least delay fixes the
    mapping (the usual one-way estimate when the two clocks cannot be read together).
    Intervals between stamps are therefore the camera's own, free of USB and scheduling
    jitter; the absolute stamp still includes the smallest transport delay observed, and a
    stamp is never later than its frame's arrival. Stamps never go backwards.

    Camera times are taken relative to the first one (global-time stamps are host time in
    ms, ~1.7e12: in seconds a double would keep only ~0.2 us of them).
    """

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Forget the mapping (a new stream: its camera clock may have restarted)."""
        self._ref_ms: float | None = None
        self._offset = math.inf
        self._last_rel = -math.inf
        self._last_stamp = -math.inf

    def restart(self) -> None:
        """Map afresh (the stream restarted) but keep stamps monotonic across the restart."""
        last = self._last_stamp
        self.reset()
        self._last_stamp = last

    def stamp(self, camera_ms: float, arrival_s: float) -> float:
        """The backend-clock time (s) of a frame the camera stamped ``camera_ms`` (ms) and the
        backend received at ``arrival_s`` (s)."""
        if not math.isfinite(camera_ms):
            self._last_stamp = max(arrival_s, self._last_stamp)
            return self._last_stamp
        if self._ref_ms is None:
            self._ref_ms = camera_ms
        rel = (camera_ms - self._ref_ms) / 1000.0
        if rel < self._last_rel:  # the camera clock went back: a restarted stream
            self.restart()
            self._ref_ms, rel = camera_ms, 0.0
        self._last_rel = rel
        self._offset = min(self._offset, arrival_s - rel)
        stamp = max(rel + self._offset, self._last_stamp)
        self._last_stamp = stamp
        return stamp


@dataclass
class FrameCounter:
    """Counts frames the reader never saw, from the camera's frame numbers.

    :ivar missed: frames skipped since the last :meth:`reset`.
    :ivar read: frames delivered since the last :meth:`reset`.
    """

    missed: int = 0
    read: int = 0
    _last: int | None = None

    def reset(self) -> None:
        self.missed, self.read, self._last = 0, 0, None

    def update(self, frame_number: int) -> tuple[int, bool]:
        """Record a delivered frame.

        :returns: ``(missed_before_it, restarted)``; ``restarted`` is True when the number
            went backwards (the stream restarted, as after a reconnect) or this is the first frame.
        """
        last, self._last = self._last, frame_number
        self.read += 1
        if last is None or frame_number < last:
            return 0, True
        gap = max(frame_number - last - 1, 0)
        self.missed += gap
        return gap, False
