"""The straightforward EMG-controller chain, the baseline of ``bench core``.

These are the versions the fast paths replaced, kept verbatim in behaviour: the EMG fake
building a Philox generator per block and weighing every contraction of the subject for
every block, the envelope calling the public ``scipy.signal.sosfilt`` on each chunk, the
trigger stepping through the envelope sample by sample in Python, and the fake hand
integrating all six digits on every call. ``bench core`` runs the 20 s controller demo
with them and with the library's own classes in the same process and reports both, their
ratio and whether the two sessions' outputs are identical; the tests
(``tests/test_triggers.py``, ``tests/emg/test_sim_emg.py``, ``tests/test_sim_hand.py``)
compare the fast paths with these bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from ...control import EMGGraspController
from ...sim.fakes.base import counter_rng
from ...sim.fakes.emg import SimEMG
from ...sim.fakes.hand import SimHand
from ...sim.world import SimSubject
from ...triggers import EnvelopeDetector, HysteresisTrigger, TriggerEvent
from ...triggers.envelope import TriggerState
from ...types import EMGChunk

__all__ = ["ReferenceEnvelopeDetector", "ReferenceHysteresisTrigger", "ReferenceSimEMG", "ReferenceSimHand",
           "ReferenceEMGGraspController", "reference_activation"]


def reference_activation(subject: SimSubject, t: ArrayLike) -> NDArray[np.float64]:
    """:meth:`SimSubject.activation`, weighing every contraction with onset before max(t)."""
    times = np.atleast_1d(np.asarray(t, dtype=np.float64))
    out = np.zeros_like(times)
    if times.size == 0:
        return out
    edge = subject.edge_s
    for c in subject.contractions_until(float(times.max())):
        rise = np.clip((times - c.onset_s) / edge, 0.0, 1.0)
        fall = np.clip((c.offset_s - times) / edge, 0.0, 1.0)
        shape = np.minimum(rise, fall)
        out = np.maximum(out, c.level * 0.5 * (1.0 - np.cos(math.pi * shape)))
    return out


class ReferenceEnvelopeDetector(EnvelopeDetector):
    """:class:`EnvelopeDetector` through the public ``sosfilt`` with (sections, 2, channels) state."""

    def __init__(self, sample_rate_hz: float, cutoff_hz: float = 4.0, order: int = 2) -> None:
        super().__init__(sample_rate_hz, cutoff_hz, order)
        self._zi_ref: NDArray[np.float64] | None = None

    def reset(self) -> None:
        self._zi_ref = None

    def process(self, chunk: EMGChunk | NDArray[np.float64]) -> NDArray[np.float64]:
        x = chunk.samples_v if isinstance(chunk, EMGChunk) else np.asarray(chunk, dtype=np.float64)
        if x.ndim == 1:
            x = x[:, None]
        if self._zi_ref is None:
            self._zi_ref = np.zeros((self._sos.shape[0], 2, x.shape[1]))
        y, self._zi_ref = signal.sosfilt(self._sos, np.abs(x), axis=0, zi=self._zi_ref)
        return np.asarray(y)


class ReferenceHysteresisTrigger(HysteresisTrigger):
    """:class:`HysteresisTrigger` stepping through the samples one at a time."""

    def update(self, envelope_v: NDArray[np.float64], times_s: NDArray[np.float64]) -> list[TriggerEvent]:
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


class ReferenceEMGGraspController(EMGGraspController):
    """:class:`EMGGraspController` on the reference envelope and trigger."""

    detector_type = ReferenceEnvelopeDetector
    trigger_type = ReferenceHysteresisTrigger


class ReferenceSimEMG(SimEMG):
    """``sim://emg`` (activation mode) with a fresh ``counter_rng`` generator per block."""

    def _block(self, k: int) -> np.ndarray:
        c = self.config
        n = c.block_samples
        if self.subject is not None:
            return self.subject.generate(n)
        t = self._t0 + (k * n + np.arange(n)) / c.sample_rate_hz
        amplitude = c.noise_floor_v + c.gain_v * reference_activation(self.world.subject, t)
        noise = counter_rng(self._key, k).standard_normal((n, c.channels))
        return noise * amplitude[:, None] * self._weights[None, :]


class ReferenceSimHand(SimHand):
    """``sim://hand`` integrating and stall-checking every digit on every call."""

    def _advance(self, t: float) -> None:
        if t <= self._synced_s:
            return
        for d, kin in self._digits.items():
            kin.advance(self._synced_s, t)
            self._stalled(d, t)
        self._synced_s = t
