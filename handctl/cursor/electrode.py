"""Electrode-off guard: a lifted or saturated electrode must never move the cursor.

A lifted electrode on a biased front end reads as a *flat line* (no EMG, no amplifier
noise); an electrode whose offset exceeds the front end's range reads as *saturation*
(samples stuck at a rail). Both look, to the band-power chain, like a change of power:
the filters' step response would sweep the cursor across the screen. The guard inspects
each chunk before the chain sees it.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["ElectrodeState", "ElectrodeGuard"]


class ElectrodeState(str, enum.Enum):
    OK = "ok"
    FLAT = "flat_line"  # electrode off: no signal at all
    SATURATED = "saturated"  # front end at a rail


@dataclass
class ElectrodeGuard:
    """Classifies chunks of one channel.

    :ivar flat_ptp_v: a window whose peak-to-peak is at most this is a flat line, V
        (real sEMG with amplifier noise is never below ~1 uV peak to peak).
    :ivar rail_fraction: a chunk with at least this fraction of its samples equal to its
        extreme value (to ``rail_tol_v``) is saturated (clipping piles samples on the rail).
    :ivar rail_tol_v: how close to the extreme counts as "on the rail", V.
    :ivar rail_v: the front end's range (+-), V, when known (a flat line at a rail is
        saturation, not a lifted electrode); from ``info.limits["voltage_v"]``.
    :ivar window_s: the flat-line test looks at the last ``window_s`` of samples.
    :ivar recover_s: after a fault, the signal must look fine this long before the guard
        reports OK again (a flapping electrode does not flick the cursor on and off).
    """

    flat_ptp_v: float = 0.2e-6
    rail_fraction: float = 0.25
    rail_tol_v: float = 1e-9
    rail_v: float | None = None
    window_s: float = 0.05
    recover_s: float = 0.5

    def __post_init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.state = ElectrodeState.OK
        self._history = np.zeros(0)
        self._good_s = 0.0

    def check(self, samples_v: ArrayLike, sample_rate_hz: float) -> ElectrodeState:
        """Classify the next chunk (1-D, V) and return the guard's state after it."""
        x = np.asarray(samples_v, dtype=np.float64).ravel()
        keep = max(1, int(self.window_s * sample_rate_hz))
        self._history = np.concatenate([self._history, x])[-keep:]
        now = self._classify(x)
        if now is not ElectrodeState.OK:
            self.state, self._good_s = now, 0.0
        elif self.state is not ElectrodeState.OK:
            self._good_s += x.size / sample_rate_hz
            if self._good_s >= self.recover_s:
                self.state = ElectrodeState.OK
        return self.state

    def _classify(self, x: np.ndarray) -> ElectrodeState:
        if not np.all(np.isfinite(x)):
            return ElectrodeState.SATURATED
        h = self._history
        if self.rail_v is not None and x.size and float(np.max(np.abs(x))) >= self.rail_v * (1 - 1e-6):
            return ElectrodeState.SATURATED
        if (h.size and float(np.ptp(h)) <= self.flat_ptp_v) or (x.size >= 8 and float(np.ptp(x)) <= self.flat_ptp_v):
            return ElectrodeState.FLAT
        if x.size >= 8:
            # clipping piles samples onto one extreme value (quantised EMG ties rarely)
            hi, lo = float(x.max()), float(x.min())
            at_rail = max(np.count_nonzero(x >= hi - self.rail_tol_v), np.count_nonzero(x <= lo + self.rail_tol_v))
            if at_rail >= max(3, self.rail_fraction * x.size):
                return ElectrodeState.SATURATED
        return ElectrodeState.OK
