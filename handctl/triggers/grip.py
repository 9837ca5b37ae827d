"""Grip triggers: the discrete close / open commands a user gives once the hand is pre-shaped.

Two sources, one shape (``poll() -> list[GripTriggerEvent]``):

* :class:`KeyboardEMGSimulator`, the thesis's stand-in for myoelectric control (section
  3.2.4): key ``s`` closes, key ``a`` opens. Key presses are pushed in (``press``,
  ``feed``) or read from a text stream by :meth:`KeyboardEMGSimulator.from_stream`, so it
  is testable without a terminal.
* :class:`EMGGripTrigger`: the linear envelope of any :class:`~handctl.interfaces.EMGChannel`
  through a hysteresis trigger. One site toggles (each contraction alternately closes and
  opens: it emits ``TOGGLE`` and the session decides); two sites give close (site 0) and
  open (site 1), the usual antagonist pair.
"""

from __future__ import annotations

import enum
import logging
import threading
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import IO, Protocol

import numpy as np

from ..clock import Clock
from ..errors import ConfigError, DeviceStateError, DeviceTimeoutError
from ..interfaces import EMGChannel
from .envelope import EnvelopeDetector, HysteresisTrigger

__all__ = ["GripCommand", "GripTriggerEvent", "GripTrigger", "KeyboardEMGSimulator", "EMGGripTrigger"]

log = logging.getLogger(__name__)


class GripCommand(str, enum.Enum):
    CLOSE = "close"
    OPEN = "open"
    #: one-site control: close when open, open when closed (the receiver knows which)
    TOGGLE = "toggle"


@dataclass(frozen=True)
class GripTriggerEvent:
    """A user command. :ivar timestamp: s (trigger's clock). :ivar source: ``"key:s"``, ``"emg0"``..."""

    timestamp: float
    command: GripCommand
    source: str


class GripTrigger(Protocol):
    def poll(self) -> list[GripTriggerEvent]:
        """Commands given since the last call, oldest first (never blocks)."""
        ...


class KeyboardEMGSimulator:
    """Keys ``s`` (close) and ``a`` (open), as the thesis's EMG simulator node.

    :param clock: stamps presses that come without a time.
    :param presses: ``(time_s, key)`` presses scheduled in advance (a scripted subject).
    """

    KEYS = {"s": GripCommand.CLOSE, "a": GripCommand.OPEN}

    def __init__(self, clock: Clock, presses: Iterable[tuple[float, str]] = ()) -> None:
        self.clock = clock
        self._pending: list[tuple[float, str]] = []
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        for at_s, key in presses:
            self.press(key, at_s)

    def press(self, key: str, at_s: float | None = None) -> None:
        """Press ``key`` now, or at ``at_s`` on the clock. Other keys are ignored."""
        k = key.lower()
        if k not in self.KEYS:
            if k.strip():
                log.debug("ignoring key %r (a opens, s closes)", key[:8])
            return
        t = self.clock.now() if at_s is None else float(at_s)
        with self._lock:
            self._pending.append((t, k))
            self._pending.sort(key=lambda p: p[0])

    def feed(self, text: str) -> None:
        """Press every character of ``text`` now (e.g. a line typed by the user)."""
        for ch in text:
            self.press(ch)

    def poll(self) -> list[GripTriggerEvent]:
        now = self.clock.now()
        with self._lock:
            due = [p for p in self._pending if p[0] <= now + 1e-12]
            self._pending = self._pending[len(due):]
        return [GripTriggerEvent(t, self.KEYS[k], f"key:{k}") for t, k in due]

    @classmethod
    def from_stream(cls, stream: IO[str], clock: Clock) -> KeyboardEMGSimulator:
        """Read key presses from ``stream`` (e.g. ``sys.stdin``) on a daemon thread."""
        sim = cls(clock)

        def reader() -> None:
            while not sim._stop.is_set():
                ch = stream.read(1)
                if not ch:
                    return
                sim.press(ch)

        sim._thread = threading.Thread(target=reader, name="keyboard-emg", daemon=True)
        sim._thread.start()
        return sim

    def close(self) -> None:
        self._stop.set()


class EMGGripTrigger:
    """Grip commands from EMG envelope threshold crossings.

    :param emg: an open EMG channel.
    :param sites: channel indices: one (toggle) or two (close, open).
    :param on_factor: rising threshold as a multiple of the resting envelope.
    :param off_factor: falling threshold as a multiple of the resting envelope (< on_factor).
    :param cutoff_hz: envelope low-pass cut-off, Hz.
    :param min_hold_s: ignore a crossing sooner than this after the previous one, s.
    """

    def __init__(self, emg: EMGChannel, *, sites: Sequence[int] = (0,), on_factor: float = 8.0, off_factor: float = 4.0,
                 cutoff_hz: float = 4.0, min_hold_s: float = 0.3) -> None:
        n = len(emg.info.channels)
        if len(sites) not in (1, 2) or any(not 0 <= s < n for s in sites) or len(set(sites)) != len(sites):
            raise ConfigError(f"sites must be one or two distinct channel indices of {n} channels, got {list(sites)}")
        if not 1.0 < off_factor < on_factor:
            raise ConfigError(f"need 1 < off_factor < on_factor, got off={off_factor}, on={on_factor}")
        self.emg, self.sites = emg, tuple(sites)
        self.on_factor, self.off_factor, self.min_hold_s = on_factor, off_factor, min_hold_s
        self._detector = EnvelopeDetector(emg.info.sample_rate_hz or 1000.0, cutoff_hz)
        self._triggers: list[HysteresisTrigger] = []
        self.rest_envelope_v_: list[float] | None = None
        self._queue: deque[GripTriggerEvent] = deque()

    @property
    def mode(self) -> str:
        return "toggle" if len(self.sites) == 1 else "two_site"

    def calibrate(self, rest_s: float = 1.0) -> list[float]:
        """Read ``rest_s`` of resting EMG and set the thresholds from its envelope; returns
        the resting envelope per site, V."""
        got, chunks = 0.0, []
        while got < rest_s:
            chunk = self.emg.read(timeout=max(1.0, rest_s))
            chunks.append(self._detector.process(chunk)[:, list(self.sites)])
            got += chunk.duration_s
        env = np.concatenate(chunks, axis=0)
        settled = env[len(env) // 2:]  # skip the filter's start-up transient
        rest = [max(float(np.percentile(settled[:, i], 95)), 1e-12) for i in range(len(self.sites))]
        self.set_thresholds([r * self.on_factor for r in rest], [r * self.off_factor for r in rest])
        self.rest_envelope_v_ = rest
        return rest

    def set_thresholds(self, on_v: Sequence[float], off_v: Sequence[float]) -> None:
        """Thresholds per site, V."""
        self._triggers = [HysteresisTrigger(on, off, self.min_hold_s) for on, off in zip(on_v, off_v, strict=True)]

    def poll(self, timeout: float = 0.0) -> list[GripTriggerEvent]:
        """Process the EMG that arrived (waiting at most ``timeout`` s) and return commands.

        :raises RuntimeError: before :meth:`calibrate` or :meth:`set_thresholds`.
        """
        if not self._triggers:
            raise DeviceStateError("call calibrate() or set_thresholds() first")
        try:
            chunk = self.emg.read(timeout=timeout)
        except DeviceTimeoutError:
            return []
        env = self._detector.process(chunk)
        times = chunk.sample_times()
        crossings = []
        for i, (site, trig) in enumerate(zip(self.sites, self._triggers, strict=True)):
            crossings += [(e.timestamp, i, site) for e in trig.update(env[:, site], times) if e.rising]
        out = []
        for t, i, site in sorted(crossings):
            if self.mode == "toggle":
                # The receiver decides: only it knows whether a command was carried out.
                cmd = GripCommand.TOGGLE
            else:
                cmd = GripCommand.CLOSE if i == 0 else GripCommand.OPEN
            out.append(GripTriggerEvent(t, cmd, f"emg{site}"))
        return out
