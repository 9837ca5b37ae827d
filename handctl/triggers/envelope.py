"""EMG envelope and a two-threshold (hysteresis) trigger.

The envelope is the classic linear envelope of surface EMG: full-wave rectification
followed by a low-pass filter (2nd-order Butterworth, ``cutoff_hz``), run sample by sample
with filter state kept between chunks, so streaming chunk by chunk gives exactly the same
output as filtering the whole recording at once.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from ..errors import ConfigError
from ..types import EMGChunk

__all__ = ["EnvelopeDetector", "HysteresisTrigger", "TriggerEvent", "TriggerState"]


class EnvelopeDetector:
    """Streaming linear envelope (rectify + Butterworth low-pass) per channel.

    :param sample_rate_hz: sampling rate of the chunks that will be fed, Hz.
    :param cutoff_hz: low-pass cut-off, Hz (2..10 Hz is usual for a control envelope).
    :param order: filter order.
    """

    def __init__(self, sample_rate_hz: float, cutoff_hz: float = 4.0, order: int = 2) -> None:
        if not 0 < cutoff_hz < sample_rate_hz / 2:
            raise ConfigError(f"cutoff_hz must be in (0, {sample_rate_hz / 2}) Hz, got {cutoff_hz}")
        self.sample_rate_hz = float(sample_rate_hz)
        self.cutoff_hz = float(cutoff_hz)
        self.order = int(order)
        self._sos = signal.butter(self.order, self.cutoff_hz, btype="low", fs=self.sample_rate_hz, output="sos")
        self._zi: NDArray[np.float64] | None = None

    def reset(self) -> None:
        self._zi = None

    def process(self, chunk: EMGChunk | NDArray[np.float64]) -> NDArray[np.float64]:
        """Envelope of ``chunk`` (n_samples, n_channels), V; same shape as the input.

        :raises ValueError: when the chunk's rate differs from ``sample_rate_hz``.
        """
        if isinstance(chunk, EMGChunk):
            if abs(chunk.sample_rate_hz - self.sample_rate_hz) > 1e-9:
                raise ConfigError(f"chunk is at {chunk.sample_rate_hz} Hz, detector expects {self.sample_rate_hz} Hz")
            x = chunk.samples_v
        else:
            x = np.asarray(chunk, dtype=np.float64)
            if x.ndim == 1:
                x = x[:, None]
        if self._zi is None:
            self._zi = np.zeros((self._sos.shape[0], 2, x.shape[1]))
        y, self._zi = signal.sosfilt(self._sos, np.abs(x), axis=0, zi=self._zi)
        return np.asarray(y)


class TriggerState(enum.Enum):
    LOW = "low"
    HIGH = "high"


@dataclass(frozen=True)
class TriggerEvent:
    """A threshold crossing: ``rising`` True for on (above ``on_v``), False for off."""

    timestamp: float
    rising: bool
    level_v: float


class HysteresisTrigger:
    """Two-threshold trigger: goes high above ``on_v``, low again below ``off_v`` < ``on_v``.

    The gap between the thresholds keeps noise on the envelope from chattering the hand;
    ``min_hold_s`` additionally ignores a new crossing sooner than that after the last one.

    :param on_v: rising threshold, V.
    :param off_v: falling threshold, V (must be below ``on_v``).
    :param min_hold_s: refractory time after an event, s.
    """

    def __init__(self, on_v: float, off_v: float, min_hold_s: float = 0.0) -> None:
        if not off_v < on_v:
            raise ConfigError(f"off_v ({off_v}) must be below on_v ({on_v})")
        if min_hold_s < 0:
            raise ConfigError(f"min_hold_s must be >= 0, got {min_hold_s}")
        self.on_v, self.off_v, self.min_hold_s = float(on_v), float(off_v), float(min_hold_s)
        self.state = TriggerState.LOW
        self._last_event_s = -np.inf

    def update(self, envelope_v: NDArray[np.float64], times_s: NDArray[np.float64]) -> list[TriggerEvent]:
        """Feed envelope samples (1-D) with their times; return the crossings, in order."""
        env = np.asarray(envelope_v, dtype=np.float64).ravel()
        times = np.asarray(times_s, dtype=np.float64).ravel()
        events: list[TriggerEvent] = []
        for value, t in zip(env, times):
            if t - self._last_event_s < self.min_hold_s:
                continue
            if self.state is TriggerState.LOW and value > self.on_v:
                self.state = TriggerState.HIGH
            elif self.state is TriggerState.HIGH and value < self.off_v:
                self.state = TriggerState.LOW
            else:
                continue
            self._last_event_s = float(t)
            events.append(TriggerEvent(float(t), self.state is TriggerState.HIGH, float(value)))
        return events
