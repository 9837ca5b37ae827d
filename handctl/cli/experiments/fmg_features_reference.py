"""FMG features as handctl had them before the speed-ups (commit 90cc152), kept unchanged as
the straightforward reference: ``handctl bench fmg`` times its batch path as the baseline and
the tests hold :mod:`handctl.fmg.features` to it bit for bit. Not used by the library.


The RMS of each sensor's signal is taken over windows of ``window_s`` (150 ms) that
advance by ``step_s`` (100 ms, so consecutive windows overlap by 50 ms); the slope of
window ``i`` is ``kappa_i = (R_i - R_{i-1}) / t_ws`` with ``t_ws`` the window time
(``window_s``). The first window has no predecessor, so its slope is ``nan``.

Two paths give **bit-identical** results: :func:`extract` (a whole recording at once) and
:class:`FeatureStream` (samples pushed one at a time or in chunks of any size). Both split
the signal into blocks of ``g = gcd(window, step)`` samples, reduce the squares of each
block on its own, and add ``window / g`` consecutive block sums in a fixed order; every
operation is vectorised over blocks and channels, and the arithmetic of a window never
depends on how the samples arrived.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import ConfigError

__all__ = ["WindowSpec", "FeatureBlock", "FeatureStream", "extract"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class WindowSpec:
    """Window geometry in samples.

    :ivar sample_rate_hz: sampling rate, Hz.
    :ivar window_s: RMS window length, s (paper: 0.150).
    :ivar step_s: window advance, s (paper: 0.100).
    """

    sample_rate_hz: float = 1000.0
    window_s: float = 0.150
    step_s: float = 0.100

    def __post_init__(self) -> None:
        if not (self.sample_rate_hz > 0 and math.isfinite(self.sample_rate_hz)):
            raise ConfigError(f"sample_rate_hz must be a positive number, got {self.sample_rate_hz!r}")
        w, s = self.window_s * self.sample_rate_hz, self.step_s * self.sample_rate_hz
        for name, value in (("window_s", w), ("step_s", s)):
            if not (value >= 1 and abs(value - round(value)) < 1e-6):
                raise ConfigError(f"{name} must be a whole number (>= 1) of samples at {self.sample_rate_hz:g} Hz, "
                                  f"got {value:g} samples")
        if round(s) > round(w):
            raise ConfigError(f"step_s ({self.step_s}) must not exceed window_s ({self.window_s}): samples would be skipped")

    @property
    def window(self) -> int:
        """Window length, samples."""
        return int(round(self.window_s * self.sample_rate_hz))

    @property
    def step(self) -> int:
        """Window advance, samples."""
        return int(round(self.step_s * self.sample_rate_hz))

    @property
    def block(self) -> int:
        """Block size g = gcd(window, step), samples."""
        return math.gcd(self.window, self.step)

    def window_end(self, i: int | NDArray[np.int64]) -> int | NDArray[np.int64]:
        """Index one past the last sample of window ``i`` (window 0 ends at ``window``)."""
        return self.window + i * self.step


@dataclass(frozen=True, eq=False)
class FeatureBlock:
    """Features of consecutive windows.

    :ivar index: (m,) window numbers (0 = first window of the stream).
    :ivar end_sample: (m,) index one past each window's last sample.
    :ivar rms: (m, C) RMS per window and channel, in the signal's unit (V).
    :ivar slope: (m, C) Eq. 3 slope, signal unit per s; ``nan`` for window 0.
    """

    index: NDArray[np.int64]
    end_sample: NDArray[np.int64]
    rms: FloatArray
    slope: FloatArray

    def __len__(self) -> int:
        return int(self.index.shape[0])

    @staticmethod
    def concat(blocks: list[FeatureBlock], n_channels: int) -> FeatureBlock:
        """Join blocks in order (an empty list gives an empty block of ``n_channels``)."""
        if not blocks:
            idx, end = np.zeros(0, np.int64), np.zeros(0, np.int64)
            rms, slope = np.zeros((0, n_channels)), np.zeros((0, n_channels))
            for a in (idx, end, rms, slope):
                a.flags.writeable = False  # empty blocks are shared by FeatureStream
            return FeatureBlock(idx, end, rms, slope)
        return FeatureBlock(np.concatenate([b.index for b in blocks]), np.concatenate([b.end_sample for b in blocks]),
                            np.concatenate([b.rms for b in blocks]), np.concatenate([b.slope for b in blocks]))


def _block_sums(squares: FloatArray, g: int) -> FloatArray:
    """(n // g, C) sums of ``g`` consecutive rows.

    Each block is reduced on its own along the same C-contiguous (g, C) layout, so numpy
    adds its values in the same order whether the block sits in a long recording or
    arrived alone: the result is bit-identical across chunkings (property-tested).
    """
    nb = squares.shape[0] // g
    view = np.ascontiguousarray(squares[: nb * g]).reshape(nb, g, squares.shape[1])
    return np.add.reduce(view, axis=1)


def _window_rms(block_sums: FloatArray, per_window: int, per_step: int, window: int) -> FloatArray:
    """RMS of every complete window over ``block_sums`` whose first window starts at block 0."""
    n = block_sums.shape[0]
    if n < per_window:
        return np.zeros((0, block_sums.shape[1]))
    m = (n - per_window) // per_step + 1
    starts = np.arange(m) * per_step
    acc = block_sums[starts].copy()
    for j in range(1, per_window):
        acc += block_sums[starts + j]
    return np.sqrt(acc / window)


def _as_samples(samples: ArrayLike, n_channels: int | None) -> FloatArray:
    x = np.asarray(samples, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None] if n_channels in (None, 1) else x[None, :]
    if x.ndim != 2:
        raise ConfigError(f"samples must be (n_samples, n_channels), got shape {x.shape}")
    if n_channels is not None and x.shape[1] != n_channels:
        raise ConfigError(f"expected {n_channels} channels, got {x.shape[1]}")
    if not np.all(np.isfinite(x)):
        raise ConfigError("samples contain nan or inf; drop or repair them before feature extraction")
    return x


def extract(samples: ArrayLike, spec: WindowSpec | None = None) -> FeatureBlock:
    """Features of every complete window of a whole recording (the batch path).

    :param samples: (n_samples, n_channels) signal, e.g. FSR volts.
    :raises ConfigError: for a wrong shape or non-finite samples.
    """
    spec = spec or WindowSpec()
    x = _as_samples(samples, None)
    g = spec.block
    rms = _window_rms(_block_sums(x * x, g), spec.window // g, spec.step // g, spec.window)
    slope = np.full_like(rms, np.nan)
    if rms.shape[0] > 1:
        slope[1:] = (rms[1:] - rms[:-1]) / spec.window_s
    idx = np.arange(rms.shape[0], dtype=np.int64)
    return FeatureBlock(idx, np.asarray(spec.window_end(idx), dtype=np.int64), rms, slope)


class FeatureStream:
    """The streaming path: push samples as they arrive, get the windows they complete.

    :param n_channels: channels per sample.
    :param spec: window geometry (paper defaults).
    """

    def __init__(self, n_channels: int, spec: WindowSpec | None = None) -> None:
        if n_channels < 1:
            raise ConfigError(f"n_channels must be >= 1, got {n_channels}")
        self.n_channels = int(n_channels)
        self.spec = spec or WindowSpec()
        sp = self.spec
        self._g, self._window = sp.block, sp.window
        self._per_window, self._per_step = sp.window // sp.block, sp.step // sp.block
        self._empty = FeatureBlock.concat([], self.n_channels)
        self.reset()

    def reset(self) -> None:
        """Forget every sample (the next one starts window 0)."""
        g, c = self._g, self.n_channels
        self._pending = np.zeros((g, c))  # samples not yet forming a whole block
        self._n_pending = 0
        # Block sums still needed by future windows, in a buffer that is compacted (not
        # reallocated) as windows complete: at most one window plus one push of blocks.
        self._sums = np.zeros((2 * self._per_window, c))
        self._n_sums = 0
        self._first_block = 0  # stream block number of self._sums[0]
        self._next_window = 0
        self._last_rms: FloatArray | None = None
        self.samples_seen = 0

    def push(self, samples: ArrayLike) -> FeatureBlock:
        """Add ``samples`` ((n, C), or (C,) for one sample) and return the windows now complete.

        The work is done once per completed block of ``g`` samples and once per completed
        window, not per sample, and nothing is reallocated in the steady state; the
        arithmetic is the batch path's, so the output is bit-identical to :func:`extract`.

        :raises ConfigError: wrong channel count or non-finite values (nothing is consumed).
        """
        x = np.asarray(samples, dtype=np.float64)
        g, c = self._g, self.n_channels
        if x.shape == (c,):  # one sample: the hot path of a sample-by-sample driver
            if not np.isfinite(x).all():
                raise ConfigError("samples contain nan or inf; drop or repair them before feature extraction")
            self._pending[self._n_pending] = x
            self._n_pending += 1
            self.samples_seen += 1
            if self._n_pending < g:
                return self._empty
            whole = self._pending
            self._n_pending = 0
        else:
            x = _as_samples(x[None, :] if x.ndim == 1 else x, c)  # a 1-D push is always one sample
            n = x.shape[0]
            self.samples_seen += n
            if self._n_pending + n < g:  # the block is still incomplete
                self._pending[self._n_pending:self._n_pending + n] = x
                self._n_pending += n
                return self._empty
            buf = np.concatenate([self._pending[: self._n_pending], x]) if self._n_pending else x
            nb = buf.shape[0] // g
            rest = buf.shape[0] - nb * g
            whole = buf[: nb * g]
            self._pending[:rest] = buf[nb * g:]
            self._n_pending = rest
        self._append_sums(_block_sums(whole * whole, g))
        per_window, per_step = self._per_window, self._per_step
        # Window w covers stream blocks [w * per_step, w * per_step + per_window).
        offset = self._next_window * per_step - self._first_block
        available = self._n_sums - offset
        if available < per_window:
            return self._empty
        if available < per_window + per_step:  # exactly one window: the live steady state
            acc = self._sums[offset].copy()  # the same additions, in the same order, as _window_rms
            for j in range(1, per_window):
                acc += self._sums[offset + j]
            rms = np.sqrt(acc / self._window)[None, :]
            prev = np.full((1, c), np.nan) if self._last_rms is None else self._last_rms[None, :]
            slope = (rms - prev) / self.spec.window_s
            m = 1
        else:
            rms = _window_rms(self._sums[offset:self._n_sums], per_window, per_step, self._window)
            m = rms.shape[0]
            prev = np.full((1, c), np.nan) if self._last_rms is None else self._last_rms[None, :]
            slope = (rms - np.concatenate([prev, rms[:-1]])) / self.spec.window_s
        idx = np.arange(self._next_window, self._next_window + m, dtype=np.int64)
        self._next_window += m
        self._last_rms = rms[-1].copy()
        drop = self._next_window * per_step - self._first_block
        keep = self._n_sums - drop
        self._sums[:keep] = self._sums[drop:self._n_sums]
        self._n_sums = keep
        self._first_block += drop
        return FeatureBlock(idx, self._window + idx * self.spec.step, rms, slope)

    def _append_sums(self, sums: FloatArray) -> None:
        need = self._n_sums + sums.shape[0]
        if need > self._sums.shape[0]:  # a push of many samples at once: grow, then keep the size
            grown = np.zeros((max(need, 2 * self._sums.shape[0]), self.n_channels))
            grown[: self._n_sums] = self._sums[: self._n_sums]
            self._sums = grown
        self._sums[self._n_sums:need] = sums
        self._n_sums = need
