"""FMG features: windowed RMS and its slope (SEM Glove paper, section 3.3, Eq. 3).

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

from ..errors import ConfigError

try:  # np.einsum without optimize calls this kernel; its dispatch wrapper costs as much as a block's sum
    from numpy._core.multiarray import c_einsum as _einsum
except ImportError:  # pragma: no cover - numpy 1.x keeps it in numpy.core, a later numpy may move it
    try:
        from numpy.core.multiarray import c_einsum as _einsum  # type: ignore[no-redef]
    except ImportError:
        _einsum = np.einsum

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
        blocks = [b for b in blocks if b.index.size]  # a stream fed sample by sample returns mostly empty ones
        if not blocks:
            idx, end = np.zeros(0, np.int64), np.zeros(0, np.int64)
            rms, slope = np.zeros((0, n_channels)), np.zeros((0, n_channels))
            for a in (idx, end, rms, slope):
                a.flags.writeable = False  # empty blocks are shared by FeatureStream
            return FeatureBlock(idx, end, rms, slope)
        return FeatureBlock(np.concatenate([b.index for b in blocks]), np.concatenate([b.end_sample for b in blocks]),
                            np.concatenate([b.rms for b in blocks]), np.concatenate([b.slope for b in blocks]))


def _block_sums(squares: FloatArray, g: int) -> FloatArray:
    """(n // g, C) sums of ``g`` consecutive rows (used for one channel or one-row blocks).

    Each block is reduced on its own along the same C-contiguous (g, C) layout, so numpy
    adds its values in the same order whether the block sits in a long recording or
    arrived alone (with one channel it sums a block pairwise, also whatever surrounds it).
    """
    nb = squares.shape[0] // g
    view = np.ascontiguousarray(squares[: nb * g]).reshape(nb, g, squares.shape[1])
    return np.add.reduce(view, axis=1)


def _sums_of_squares(x: FloatArray, g: int) -> FloatArray:
    """(n // g, C) sums of the squares of ``g`` consecutive rows of ``x`` (whole blocks only).

    With two channels or more and blocks of two rows or more, ``einsum`` multiplies and adds
    along each block's rows, first to last, with the channels as its inner loop: the same
    products and the same additions, in the same order, as squaring and then reducing the
    block (no fused multiply-add: property-tested against the reference), without a
    squared copy of the signal. Otherwise :func:`_block_sums` of the squares.
    """
    nb, c = x.shape[0] // g, x.shape[1]
    if c > 1 and g > 1:
        blocks = np.ascontiguousarray(x[: nb * g]).reshape(nb, g, c)
        return _einsum("bjc,bjc->bc", blocks, blocks)  # type: ignore[no-any-return]
    whole = x[: nb * g]
    return _block_sums(whole * whole, g)


def _finite_sums(x: FloatArray, sums: FloatArray, tail: FloatArray) -> None:
    """Refuse non-finite samples, checked on the block sums of squares (a nan or inf
    sample makes its block's sum nan or inf) and on the samples of no complete block;
    a non-finite sum from finite samples (squares overflowing) passes the exact check.

    :raises ConfigError: a sample is nan or inf.
    """
    if not (np.isfinite(sums).all() and np.isfinite(tail).all()) and not np.isfinite(x).all():
        raise ConfigError("samples contain nan or inf; drop or repair them before feature extraction")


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
    x = np.asarray(samples, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2:
        raise ConfigError(f"samples must be (n_samples, n_channels), got shape {x.shape}")
    g = spec.block
    sums = _sums_of_squares(x, g)
    _finite_sums(x, sums, x[sums.shape[0] * g:])
    rms = _window_rms(sums, spec.window // g, spec.step // g, spec.window)
    slope = np.full_like(rms, np.nan)
    if rms.shape[0] > 1:
        slope[1:] = (rms[1:] - rms[:-1]) / spec.window_s
    idx = np.arange(rms.shape[0], dtype=np.int64)
    return FeatureBlock(idx, np.asarray(spec.window_end(idx), dtype=np.int64), rms, slope)


_F64 = np.dtype(np.float64)
_NAN_MESSAGE = "samples contain nan or inf; drop or repair them before feature extraction"


def _new_block(index: NDArray[np.int64], end: NDArray[np.int64], rms: FloatArray, slope: FloatArray) -> FeatureBlock:
    """A :class:`FeatureBlock` without the dataclass ``__init__`` (the streaming hot path
    makes one per window; its fields are set exactly as ``__init__`` would set them)."""
    block = object.__new__(FeatureBlock)
    block.__dict__.update(index=index, end_sample=end, rms=rms, slope=slope)
    return block


class FeatureStream:
    """The streaming path: push samples as they arrive, get the windows they complete.

    :param n_channels: channels per sample.
    :param spec: window geometry (paper defaults).
    """

    _RING_WINDOWS = 64  # block sums kept before the ring is compacted, in windows
    _RING_VIEWS = 4096  # the most ring rows that get views of their own

    def __init__(self, n_channels: int, spec: WindowSpec | None = None) -> None:
        if n_channels < 1:
            raise ConfigError(f"n_channels must be >= 1, got {n_channels}")
        self.n_channels = int(n_channels)
        self.spec = spec or WindowSpec()
        sp = self.spec
        self._g, self._window, self._step, self._window_s = sp.block, sp.window, sp.step, sp.window_s
        self._per_window, self._per_step = sp.window // sp.block, sp.step // sp.block
        self._empty = FeatureBlock.concat([], self.n_channels)
        self._shape_1d, self._shape_row = (self.n_channels,), (1, self.n_channels)
        # a push of exactly one block takes the einsum path (as _sums_of_squares, which needs C, g > 1)
        self._shape_block = (self._g, self.n_channels) if self._g > 1 and self.n_channels > 1 else None
        self._strides_block = (8 * self.n_channels, 8)
        self._nan_row = np.full((1, self.n_channels), np.nan)
        self._nan_row.flags.writeable = False
        self.reset()

    def reset(self) -> None:
        """Forget every sample (the next one starts window 0)."""
        g, c = self._g, self.n_channels
        self._pending = np.zeros((g, c))  # samples not yet forming a whole block
        # per row of _pending: a view of it (the one-sample push writes one), the same row as a
        # memoryview (read back as Python floats) and whether a block still needs rows after it
        self._slots = [(r, memoryview(r), i + 1 < g) for i, r in enumerate(self._pending)]  # type: ignore[arg-type]
        self._k = 0  # rows of _pending in use
        self._blocks = 0  # whole blocks taken
        # Block sums still needed by future windows: a ring that is compacted (not
        # reallocated) once every _RING_WINDOWS windows in the steady state.
        self._ring(np.zeros((self._RING_WINDOWS * self._per_step + self._per_window, c)))
        self._n_sums = 0
        self._offset = 0  # row of self._sums where the next window starts
        self._next_window = 0
        self._last_rms: FloatArray | None = None
        self._numbers_from = -1  # window number of self._index_cache[0]
        self._index_cache = self._end_cache = np.zeros(0, np.int64)

    def _ring(self, sums: FloatArray) -> None:
        """Use ``sums`` as the ring of block sums, with a view of each row as (C,) and as (1, C)
        (a window's sum starts from one and adds the others: list look-ups, not slicing)."""
        self._sums = sums
        views = sums.shape[0] <= self._RING_VIEWS  # a ring grown for one huge push is sliced instead
        self._ring_rows: list[FloatArray] | FloatArray = list(sums) if views else sums
        self._ring_heads = [sums[i:i + 1] for i in range(sums.shape[0])] if views else None

    @property
    def samples_seen(self) -> int:
        """Samples taken so far (a refused push adds none)."""
        return self._blocks * self._g + self._k

    def push(self, samples: ArrayLike) -> FeatureBlock:
        """Add ``samples`` ((n, C), or (C,) for one sample) and return the windows now complete.

        The work is done once per completed block of ``g`` samples and once per completed
        window, not per sample, and nothing is reallocated in the steady state; the
        arithmetic is the batch path's, so the output is bit-identical to :func:`extract`.
        The ``rms`` and ``slope`` returned are the caller's (the stream keeps no reference to
        them); ``index`` and ``end_sample`` of a one-window result are read-only views, and a
        push that completes no window returns one shared, read-only empty block.

        :raises ConfigError: wrong channel count or non-finite values (nothing is consumed).
        """
        shape = getattr(samples, "shape", None)
        if shape == self._shape_row or shape == self._shape_1d:  # one sample: a sample-by-sample feed
            k = self._k
            row, view, more = self._slots[k]
            row[...] = samples  # written (as float64), not taken until checked: a refused push consumes nothing
            # a nan or inf value makes the sum nan or inf, so ``total - total`` is not 0 (finite
            # values whose sum overflows pass the exact check); summing the row's buffer as
            # Python floats is the cheapest check there is for a dozen values
            total = sum(view)
            if total - total != 0.0 and not np.isfinite(row).all():
                raise ConfigError(_NAN_MESSAGE)
            if more:
                self._k = k + 1
                return self._empty
            self._k = 0
            self._blocks += 1
            if self._shape_block is None:
                return self._take(_sums_of_squares(self._pending, self._g)[0])
            return self._take(_einsum("jc,jc->c", self._pending, self._pending))  # as a one-block push
        if (shape == self._shape_block and self._k == 0 and type(samples) is np.ndarray and samples.dtype is _F64
                and samples.strides == self._strides_block):
            # exactly one C-contiguous block (the live session's push): the fewest calls. (einsum
            # follows the memory order, so another layout would add the rows in another order.)
            sums = _einsum("jc,jc->c", samples, samples)  # as _sums_of_squares adds a block
            total = sum(sums.tolist())  # nan/inf in, nan/inf out (see the one-sample check)
            if total - total != 0.0 and not np.isfinite(samples).all():
                raise ConfigError(_NAN_MESSAGE)
            self._blocks += 1
            return self._take(sums)
        x = samples if type(samples) is np.ndarray and samples.dtype == _F64 else np.asarray(samples, np.float64)
        shape = x.shape
        g, c = self._g, self.n_channels
        if len(shape) != 2 or shape[1] != c:
            x = _as_samples(x[None, :] if x.ndim == 1 else x, c)  # a 1-D push is always one sample; raises
        n = x.shape[0]
        k = self._k
        if k + n < g:  # the block is still incomplete
            if not np.isfinite(x).all():
                raise ConfigError(_NAN_MESSAGE)
            self._pending[k:k + n] = x
            self._k = k + n
            return self._empty
        buf = np.concatenate([self._pending[:k], x]) if k else x
        nb = buf.shape[0] // g
        block_sums = _sums_of_squares(buf, g)
        tail = buf[nb * g:]
        _finite_sums(x, block_sums, tail)  # before anything changes: a refused push consumes nothing
        self._pending[: tail.shape[0]] = tail
        self._k = tail.shape[0]
        self._blocks += nb
        return self._take_many(block_sums)

    def _numbers(self, w: int, m: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """(index, end_sample) of windows ``w .. w+m-1``: read-only views of cached ranges."""
        lo = w - self._numbers_from
        if lo < 0 or lo + m > self._index_cache.shape[0]:
            self._numbers_from, lo = w, 0
            self._index_cache = np.arange(w, w + max(m, 1024), dtype=np.int64)
            self._end_cache = self._window + self._index_cache * self._step
            self._index_cache.flags.writeable = self._end_cache.flags.writeable = False
        return self._index_cache[lo:lo + m], self._end_cache[lo:lo + m]

    def _room(self, rows: int) -> None:
        """Make room for ``rows`` more block sums: drop those no window needs any more, then grow if need be."""
        drop = self._offset
        keep = self._n_sums - drop
        if drop:
            self._sums[:keep] = self._sums[drop:self._n_sums]
            self._n_sums, self._offset = keep, 0
        if keep + rows > self._sums.shape[0]:  # a push of many samples at once: grow, then keep the size
            grown = np.zeros((keep + rows + self._sums.shape[0], self.n_channels))
            grown[:keep] = self._sums[:keep]
            self._ring(grown)

    def _take(self, sums: FloatArray) -> FeatureBlock:
        """Take the (C,) sums of one newly completed block; the window it completes, if any."""
        buf, n_s = self._sums, self._n_sums
        if n_s == buf.shape[0]:
            self._room(1)
            buf, n_s = self._sums, self._n_sums
        rows = self._ring_rows
        rows[n_s][...] = sums
        n_s += 1
        self._n_sums = n_s
        # Window w covers stream blocks [w * per_step, w * per_step + per_window); one new
        # block completes at most one window.
        o, per_window = self._offset, self._per_window
        if n_s - o < per_window:
            return self._empty
        # the same additions, in the same order, as _window_rms
        heads = self._ring_heads
        head = buf[o:o + 1] if heads is None else heads[o]
        if per_window == 1:
            acc = head.copy()
        else:
            acc = head + rows[o + 1]
            for j in range(2, per_window):
                acc += rows[o + j]
        acc /= self._window
        rms = np.sqrt(acc, out=acc)
        prev = self._last_rms
        if prev is None:
            slope = self._nan_row.copy()
        else:
            slope = rms - prev
            slope /= self._window_s
        self._last_rms = rms.copy()  # the caller may change the returned array
        self._offset = o + self._per_step
        w = self._next_window
        self._next_window = w + 1
        lo = w - self._numbers_from
        if lo < 0 or lo >= self._index_cache.shape[0]:
            self._numbers(w, 1)
            lo = 0
        block = object.__new__(FeatureBlock)  # as _new_block, inlined: one per window
        block.__dict__.update(index=self._index_cache[lo:lo + 1], end_sample=self._end_cache[lo:lo + 1], rms=rms,
                              slope=slope)
        return block

    def _take_many(self, sums: FloatArray) -> FeatureBlock:
        """Take the (nb, C) sums of newly completed blocks; the windows they complete."""
        nb = sums.shape[0]
        if not nb:
            return self._empty
        if self._n_sums + nb > self._sums.shape[0]:
            self._room(nb)
        n_s = self._n_sums + nb
        self._sums[self._n_sums:n_s] = sums
        self._n_sums = n_s
        o = self._offset
        rms = _window_rms(self._sums[o:n_s], self._per_window, self._per_step, self._window)
        m = rms.shape[0]
        if not m:
            return self._empty
        prev_row = self._nan_row if self._last_rms is None else self._last_rms
        slope = (rms - np.concatenate([prev_row, rms[:-1]])) / self._window_s
        w = self._next_window
        self._next_window = w + m
        self._offset = o + m * self._per_step
        self._last_rms = rms[-1:].copy()
        index, end = self._numbers(w, m)
        return _new_block(index.copy(), end.copy(), rms, slope)
