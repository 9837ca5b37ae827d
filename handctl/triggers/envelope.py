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
from .sosstream import SOSStream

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
        self._filter: SOSStream | None = None  # made on the first chunk, for its channel count

    def reset(self) -> None:
        """Forget the filter state (the next chunk starts from rest, any channel count)."""
        self._filter = None

    def process(self, chunk: EMGChunk | NDArray[np.float64]) -> NDArray[np.float64]:
        """Envelope of ``chunk`` (n_samples, n_channels), V; same shape as the input.

        :raises ConfigError: when the chunk's rate differs from ``sample_rate_hz``, or its
            channel count from the chunks before (call :meth:`reset` to change it).
        """
        if isinstance(chunk, EMGChunk):
            if abs(chunk.sample_rate_hz - self.sample_rate_hz) > 1e-9:
                raise ConfigError(f"chunk is at {chunk.sample_rate_hz} Hz, detector expects {self.sample_rate_hz} Hz")
            x = chunk.samples_v
        else:
            x = np.asarray(chunk, dtype=np.float64)
            if x.ndim == 1:
                x = x[:, None]
        if x.ndim != 2:
            raise ConfigError(f"chunk must be (n_samples, n_channels), got shape {x.shape}")
        if self._filter is None:
            self._filter = SOSStream(self._sos, x.shape[1])
        elif self._filter.n_signals != x.shape[1]:
            raise ConfigError(f"chunk has {x.shape[1]} channels, the detector was fed {self._filter.n_signals}; "
                              "call reset() first")
        rows = np.abs(x.T, order="C")  # (n_channels, n_samples), C-contiguous: filtered in place
        return self._filter.filter_rows(rows).T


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
        n = min(env.size, times.size)  # as zip() pairs them
        env, times = env[:n], times[:n]
        events: list[TriggerEvent] = []
        # Most chunks cross nothing: one reduction proves it (a NaN fails the comparison
        # and takes the full search), and the refractory time only ever removes crossings.
        if n == 0 or (env.max() <= self.on_v if self.state is TriggerState.LOW else env.min() >= self.off_v):
            return events
        i = 0
        # Sample by sample in meaning, but each search for the next crossing is one array
        # operation: the state only changes at a crossing, so between crossings every sample
        # is tested against the same threshold and the same hold-off.
        while i < n:
            seg_t, seg_v = times[i:], env[i:]
            rising = self.state is TriggerState.LOW
            crosses = seg_v > self.on_v if rising else seg_v < self.off_v
            crosses &= ~(seg_t - self._last_event_s < self.min_hold_s)  # the refractory time
            hits = np.flatnonzero(crosses)
            if hits.size == 0:
                break
            j = i + int(hits[0])
            self.state = TriggerState.HIGH if rising else TriggerState.LOW
            self._last_event_s = float(times[j])
            events.append(TriggerEvent(float(times[j]), rising, float(env[j])))
            i = j + 1
        return events
