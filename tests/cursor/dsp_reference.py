"""The band-power chain's filtering as it was before it ran through ``SOSStream`` (issue 16
part 6): the public ``scipy.signal.sosfilt`` per chunk with its ``zi`` carried. The fast
chain must match it bit for bit."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from handctl.cursor.dsp import BandGains, ChainConfig, bandpass_sos, equation_1, notch_sos


class ReferenceChain:
    """The straightforward chain: powers, raw and low-passed positions, display points."""

    def __init__(self, config: ChainConfig | None = None, gains: BandGains | None = None) -> None:
        self.config = c = config or ChainConfig()
        self.gains = gains
        self.sos_notch = notch_sos(c)
        self.sos_bands = [bandpass_sos(c, 0), bandpass_sos(c, 1)]
        self.sos_lowpass = signal.butter(c.lowpass_order, c.lowpass_hz, "lowpass", fs=c.update_hz, output="sos")
        self.notch = np.zeros((self.sos_notch.shape[0], 2))
        self.bands = [np.zeros((s.shape[0], 2)) for s in self.sos_bands]
        self.lowpass = np.zeros((self.sos_lowpass.shape[0], 2, 2))
        self.partial: list[NDArray[np.float64]] = []
        self.sample_index = self.updates = 0
        self.last_xy = np.zeros(2)

    def _boundary(self, k: int) -> int:
        return math.floor((k + 1) * self.config.sample_rate_hz / self.config.update_hz + 1e-9)

    def filter_bands(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        if self.sos_notch.shape[0]:
            x, self.notch = signal.sosfilt(self.sos_notch, x, zi=self.notch)
        out = np.empty((x.size, 2))
        for i, sos in enumerate(self.sos_bands):
            out[:, i], self.bands[i] = signal.sosfilt(sos, x, zi=self.bands[i])
        return out

    def process(self, samples: ArrayLike) -> dict[str, NDArray[np.float64]]:
        x = np.asarray(samples, dtype=np.float64)
        if x.ndim == 2:
            x = x[:, self.config.channel]
        squared = np.ascontiguousarray((self.filter_bands(x) ** 2).T)
        start, end = self.sample_index, self.sample_index + x.size
        self.sample_index = end
        powers, pos = [], 0
        while self._boundary(self.updates) <= end:
            take = self._boundary(self.updates) - start - pos
            block = np.concatenate([*self.partial, squared[:, pos:pos + take]], axis=1)
            powers.append(block.sum(axis=1) / block.shape[1])
            self.partial, self.updates, pos = [], self.updates + 1, pos + take
        if pos < x.size:
            self.partial.append(squared[:, pos:])
        p = np.array(powers, dtype=np.float64).reshape(-1, 2)
        g = self.gains
        norm = p / np.array([g.g1_v2, g.g2_v2]) if g is not None else p
        raw = equation_1(norm[:, 0], norm[:, 1]).reshape(-1, 2)
        if raw.shape[0]:
            xy, self.lowpass = signal.sosfilt(self.sos_lowpass, raw, axis=0, zi=self.lowpass)
        else:
            xy = raw.copy()
        steps = self.config.interpolation_points + 1
        display = np.zeros((0, 2))
        if xy.shape[0]:
            prev = np.vstack([self.last_xy[None, :], xy[:-1]])
            frac = np.arange(1, steps + 1) / steps
            display = (prev[:, None, :] + (xy - prev)[:, None, :] * frac[None, :, None]).reshape(-1, 2)
            self.last_xy = xy[-1].copy()
        return {"powers_v2": p, "raw_xy": raw, "xy": xy, "display_xy": display}
