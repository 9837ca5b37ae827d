"""The band-power DSP chain of the single-site sEMG cursor (seed 002, Fig. 2 and Eq. 1).

One differential sEMG signal becomes a 2-D cursor:

1. notch filters at the mains frequency and its harmonics (``harmonics`` of them below
   Nyquist; ``scipy.signal.iirnotch``, quality factor ``notch_q``);
2. two Butterworth band-passes, 80-100 Hz (band 1) and 130-150 Hz (band 2), each of
   ``bandpass_order`` (default 4: ``scipy.signal.butter(4, band, "bandpass")`` is four
   second-order sections, an 8-pole filter);
3. band power: the mean square of each band's output over each update period;
4. Equation 1 with the subject's gains: ``x = 1.75 P1/g1 - 0.75 P2/g2``,
   ``y = 1.75 P2/g2 - 0.75 P1/g1``;
5. a 0.5 Hz low-pass (Butterworth, ``lowpass_order``) on the position stream, which
   updates at ``update_hz`` (4 Hz);
6. for display, ``interpolation_points`` (7) points linearly interpolated between
   successive updates: 32 Hz, each update fully shown 0.25 s after it was computed.

Every filter is a ``scipy.signal.sosfilt`` cascade with its state carried between calls
(through :class:`~handctl.triggers.SOSStream`, SciPy's compiled kernel without the public
function's per-call checks: the same bits), and each update's power is summed over one
contiguous buffer of exactly that period, so any chunking of the input gives the same
output, bit for bit, as one batch call. Update
boundaries sit at absolute sample indices ``floor(k * fs / update_hz)``, so a sample rate
that is not a multiple of 4 Hz still updates at 4 Hz on average.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError

if TYPE_CHECKING:
    from ..triggers.sosstream import SOSStream

__all__ = ["ChainConfig", "BandGains", "ChainOutput", "BandPowerChain", "equation_1", "EQUATION_1",
           "notch_sos", "bandpass_sos"]

#: Equation 1 as a matrix acting on (P1/g1, P2/g2)
EQUATION_1 = np.array([[1.75, -0.75], [-0.75, 1.75]])


def equation_1(p1_norm: ArrayLike, p2_norm: ArrayLike) -> NDArray[np.float64]:
    """Cursor position(s) from gain-normalised band powers: (..., 2) of (x, y)."""
    p1, p2 = np.asarray(p1_norm, np.float64), np.asarray(p2_norm, np.float64)
    return np.stack([1.75 * p1 - 0.75 * p2, 1.75 * p2 - 0.75 * p1], axis=-1)


@dataclass(frozen=True)
class ChainConfig:
    """Parameters of the chain.

    :ivar sample_rate_hz: input rate, Hz (> 2 x the highest band edge; 1-4 kHz typical).
    :ivar mains_hz: mains frequency, Hz (60 in the Americas, 50 elsewhere).
    :ivar harmonics: notches at ``mains_hz * 1 .. harmonics`` (those below Nyquist).
    :ivar notch_q: quality factor of each notch (bandwidth = f0 / Q).
    :ivar bands_hz: the two pass bands, Hz.
    :ivar bandpass_order: Butterworth order of each band-pass.
    :ivar update_hz: cursor update rate, Hz. :ivar lowpass_hz: position low-pass cut-off, Hz.
    :ivar lowpass_order: its Butterworth order.
    :ivar interpolation_points: display points between two updates.
    :ivar channel: which input column is the site.
    """

    sample_rate_hz: float = 2000.0
    mains_hz: float = 60.0
    harmonics: int = 4
    notch_q: float = 30.0
    bands_hz: tuple[tuple[float, float], tuple[float, float]] = ((80.0, 100.0), (130.0, 150.0))
    bandpass_order: int = 4
    update_hz: float = 4.0
    lowpass_hz: float = 0.5
    lowpass_order: int = 2
    interpolation_points: int = 7
    channel: int = 0

    def __post_init__(self) -> None:
        top = max(hi for _, hi in self.bands_hz)
        if not self.sample_rate_hz > 2 * top:
            raise ConfigError(f"sample_rate_hz={self.sample_rate_hz} must exceed twice the top band edge ({top} Hz)")
        if not (0 < self.lowpass_hz < self.update_hz / 2):
            raise ConfigError(f"lowpass_hz={self.lowpass_hz} must lie below half the update rate ({self.update_hz} Hz)")
        if self.update_hz >= self.sample_rate_hz or self.update_hz <= 0:
            raise ConfigError(f"update_hz={self.update_hz} must be positive and below the sample rate")
        if self.harmonics < 0 or self.interpolation_points < 0 or self.bandpass_order < 1:
            raise ConfigError("harmonics and interpolation_points must be >= 0, bandpass_order >= 1")
        if not all(0 < lo < hi for lo, hi in self.bands_hz):
            raise ConfigError(f"bands_hz must be (low, high) pairs with 0 < low < high, got {self.bands_hz}")

    @property
    def display_hz(self) -> float:
        """Display rate: ``update_hz * (interpolation_points + 1)`` (32 Hz)."""
        return self.update_hz * (self.interpolation_points + 1)

    @property
    def display_delay_s(self) -> float:
        """Delay between a computed update and its full display (0.25 s)."""
        return 1.0 / self.update_hz


@dataclass(frozen=True)
class BandGains:
    """Per-subject gains: the band powers (V^2) that Equation 1 divides by.

    :ivar g1_v2: band 1 (80-100 Hz) power at the subject's comfortable maximum, V^2.
    :ivar g2_v2: band 2 (130-150 Hz), V^2.
    """

    g1_v2: float
    g2_v2: float

    def __post_init__(self) -> None:
        if not (self.g1_v2 > 0 and self.g2_v2 > 0 and math.isfinite(self.g1_v2) and math.isfinite(self.g2_v2)):
            raise ConfigError(f"band gains must be positive and finite, got {self.g1_v2}, {self.g2_v2}; "
                              "calibrate with handctl.cursor.calibrate_gains")


@dataclass(frozen=True, eq=False)
class ChainOutput:
    """What one :meth:`BandPowerChain.process` call completed.

    :ivar update_index: (k,) index of each completed update since the last reset (0-based).
    :ivar end_sample: (k,) absolute sample index just after each update's last sample.
    :ivar powers_v2: (k, 2) mean band powers over each update period, V^2.
    :ivar raw_xy: (k, 2) Equation 1 of those powers (before the low-pass).
    :ivar xy: (k, 2) low-passed positions (the 4 Hz cursor).
    :ivar display_xy: (k * (interpolation_points + 1), 2) 32 Hz display points; those of
        update j are ``display_xy[j*8:(j+1)*8]``, the last of them equal to ``xy[j]``.
    """

    update_index: NDArray[np.int64]
    end_sample: NDArray[np.int64]
    powers_v2: NDArray[np.float64]
    raw_xy: NDArray[np.float64]
    xy: NDArray[np.float64]
    display_xy: NDArray[np.float64]

    @property
    def n_updates(self) -> int:
        return int(self.update_index.size)


def notch_sos(config: ChainConfig) -> NDArray[np.float64]:
    """The notch cascade as second-order sections (one per mains harmonic below Nyquist)."""
    from scipy import signal

    rows = []
    for h in range(1, config.harmonics + 1):
        f0 = h * config.mains_hz
        if f0 >= 0.95 * config.sample_rate_hz / 2:
            break
        b, a = signal.iirnotch(f0, config.notch_q, fs=config.sample_rate_hz)
        rows.append(np.concatenate([b, a]))
    return np.array(rows, dtype=np.float64).reshape(-1, 6)


def bandpass_sos(config: ChainConfig, band: int) -> NDArray[np.float64]:
    """Band ``band`` (0 or 1)'s Butterworth band-pass as second-order sections."""
    from scipy import signal

    return np.asarray(signal.butter(config.bandpass_order, config.bands_hz[band], "bandpass",
                                    fs=config.sample_rate_hz, output="sos"), dtype=np.float64)


@dataclass
class _State:
    notch: SOSStream | None
    bands: list[SOSStream]
    lowpass: SOSStream
    partial: list[NDArray[np.float64]] = field(default_factory=list)  # squared band outputs of the open update
    sample_index: int = 0
    updates: int = 0
    last_xy: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))


class BandPowerChain:
    """Causal, stateful band-power cursor chain.

    :param config: filter and timing parameters.
    :param gains: the subject's band gains (:func:`~handctl.cursor.calibration.calibrate_gains`);
        ``None`` gives unit gains (positions are then raw powers in V^2, as calibration needs).
    """

    def __init__(self, config: ChainConfig | None = None, gains: BandGains | None = None) -> None:
        from scipy import signal

        self.config = c = config or ChainConfig()
        self.gains = gains
        self._sos_notch = notch_sos(c)
        self._sos_bands = [bandpass_sos(c, 0), bandpass_sos(c, 1)]
        self._sos_lowpass = np.asarray(signal.butter(c.lowpass_order, c.lowpass_hz, "lowpass", fs=c.update_hz,
                                                     output="sos"), dtype=np.float64)
        self.reset()

    def reset(self) -> None:
        """Forget all filter state (as at power-up: zero state, cursor at the origin)."""
        from ..triggers.sosstream import SOSStream  # imports SciPy's signal package: on first use

        # SOSStream: SciPy's compiled sosfilt kernel with the state carried in its own layout,
        # bit for bit the public ``sosfilt(sos, x, zi=...)`` (which spends most of a short
        # chunk's call on checks and axis moves)
        self._s = _State(notch=SOSStream(self._sos_notch) if self._sos_notch.shape[0] else None,
                         bands=[SOSStream(s) for s in self._sos_bands],
                         lowpass=SOSStream(self._sos_lowpass, n_signals=2))

    @property
    def sample_index(self) -> int:
        """Samples consumed since the last reset."""
        return self._s.sample_index

    @property
    def samples_to_update(self) -> int:
        """Samples still needed to complete the next update (feeding fewer yields nothing
        but filter state, so a caller may batch that many without delaying any output)."""
        return self._boundary(self._s.updates) - self._s.sample_index

    def _boundary(self, k: int) -> int:
        """Absolute sample index where update ``k`` (0-based) ends."""
        return math.floor((k + 1) * self.config.sample_rate_hz / self.config.update_hz + 1e-9)

    def filter_bands(self, samples: ArrayLike) -> NDArray[np.float64]:
        """Advance the notch and band-pass filters over ``samples`` and return the two band
        signals, (n, 2) V. Used by :meth:`process`; exposed for inspection and plots."""
        x = np.asarray(samples, dtype=np.float64)
        if x.ndim == 2:
            x = x[:, self.config.channel]
        s = self._s
        notched = np.array(x, dtype=np.float64, order="C", ndmin=2)  # (1, n), a copy filtered in place
        if s.notch is not None:
            s.notch.filter_rows(notched)
        rows = np.empty((2, x.size))
        for i, band in enumerate(s.bands):
            rows[i] = notched[0]
            band.filter_rows(rows[i:i + 1])
        return rows.T

    def process(self, samples: ArrayLike) -> ChainOutput:
        """Feed consecutive samples, (n,) or (n, channels) V; return the updates completed.

        :raises ValueError: for a non-finite sample (an electrode fault must be caught
            before the chain, see :class:`~handctl.cursor.electrode.ElectrodeGuard`).
        """
        x = np.asarray(samples, dtype=np.float64)
        if x.ndim == 2:
            x = x[:, self.config.channel]
        if not np.all(np.isfinite(x)):
            raise ConfigError("non-finite EMG sample given to the band-power chain")
        s = self._s
        # (2, n) C-contiguous: each update's power is then a sum over one contiguous row of
        # exactly that update's samples, whatever the chunking (numpy's pairwise sum
        # depends only on the row's length and values)
        squared = self.filter_bands(x).T  # (2, n) C-contiguous: filter_bands' rows
        squared **= 2
        start = s.sample_index
        end = start + x.size
        s.sample_index = end
        powers, ends, indices = [], [], []
        pos = 0
        while True:
            boundary = self._boundary(s.updates)
            if boundary > end:
                break
            take = boundary - start - pos
            block = np.concatenate([*s.partial, squared[:, pos:pos + take]], axis=1)
            powers.append(block.sum(axis=1) / block.shape[1])
            ends.append(boundary)
            indices.append(s.updates)
            s.partial = []
            s.updates += 1
            pos += take
        if pos < x.size:
            s.partial.append(squared[:, pos:])
        if not powers:  # the common case for small chunks: nothing completed
            empty = np.zeros((0, 2))
            return ChainOutput(np.zeros(0, np.int64), np.zeros(0, np.int64), empty, empty, empty, empty)
        p = np.array(powers, dtype=np.float64).reshape(-1, 2)
        g = self.gains
        norm = p / np.array([g.g1_v2, g.g2_v2]) if g is not None else p
        raw = equation_1(norm[:, 0], norm[:, 1]).reshape(-1, 2)
        # x and y as two signals, filtered in place in a copy (raw is returned as it is)
        xy = np.ascontiguousarray(s.lowpass.filter_rows(np.array(raw.T, order="C")).T)
        display = self._interpolate(xy)
        return ChainOutput(np.array(indices, np.int64), np.array(ends, np.int64), p, raw, xy, display)

    def _interpolate(self, xy: NDArray[np.float64]) -> NDArray[np.float64]:
        steps = self.config.interpolation_points + 1
        if not xy.shape[0]:
            return np.zeros((0, 2))
        prev = np.vstack([self._s.last_xy[None, :], xy[:-1]])
        frac = np.arange(1, steps + 1) / steps
        out = prev[:, None, :] + (xy - prev)[:, None, :] * frac[None, :, None]
        self._s.last_xy = xy[-1].copy()
        return out.reshape(-1, 2)
