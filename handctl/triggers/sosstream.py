"""A streaming second-order-sections filter: ``scipy.signal.sosfilt`` with its state carried.

Filtering a recording chunk by chunk with ``sosfilt(sos, x, zi=zi)`` gives the same bits
as filtering it whole, but on the 20-sample chunks a 1 kHz EMG stream arrives in, each
call spends almost all of its ~40-250 us validating ``sos``, moving axes and copying;
the compiled kernel itself takes a few microseconds. :class:`SOSStream` keeps the state
in the kernel's own layout and calls that kernel directly (it is SciPy's private
``scipy.signal._sosfilt._sosfilt``; if a SciPy release moves it, the public function is
used instead, slower and with the same output).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from ..errors import ConfigError

try:
    from scipy.signal._sosfilt import _sosfilt as _kernel
except ImportError:  # pragma: no cover - depends on the SciPy release
    _kernel = None

__all__ = ["SOSStream"]


class SOSStream:
    """Filter ``n_signals`` independent signals chunk by chunk with one SOS filter.

    :param sos: (n_sections, 6) second-order sections with ``a0 == 1`` (as
        ``scipy.signal.butter(..., output="sos")`` returns).
    :param n_signals: number of signals (channels) filtered side by side, >= 1.
    :raises ConfigError: when ``sos`` is not (n_sections, 6) with a0 == 1, or n_signals < 1.
    """

    def __init__(self, sos: ArrayLike, n_signals: int = 1) -> None:
        s = np.array(sos, dtype=np.float64, order="C", copy=True)
        if s.ndim != 2 or s.shape[1] != 6 or s.shape[0] < 1 or not np.all(s[:, 3] == 1.0):
            raise ConfigError(f"sos must be (n_sections, 6) with a0 == 1, got shape {s.shape}")
        if n_signals < 1:
            raise ConfigError(f"n_signals must be >= 1, got {n_signals}")
        self.sos = s
        self.n_signals = int(n_signals)
        #: filter state, (n_signals, n_sections, 2): the kernel's layout, updated in place
        self.zi = np.zeros((self.n_signals, s.shape[0], 2))

    def reset(self) -> None:
        """Zero the state (as a fresh filter at rest)."""
        self.zi[...] = 0.0

    def filter_rows(self, rows: NDArray[np.float64]) -> NDArray[np.float64]:
        """Filter ``rows`` (n_signals, n_samples), C-contiguous float64, **in place**, and
        return it; the state moves on to the end of the chunk. Bit for bit what
        ``scipy.signal.sosfilt(sos, rows, axis=-1, zi=...)`` returns with the carried state.

        :raises ConfigError: when ``rows`` has another shape, dtype or memory layout.
        """
        if rows.ndim != 2 or rows.shape[0] != self.n_signals or rows.dtype != np.float64 \
                or not rows.flags.c_contiguous or not rows.flags.writeable:
            raise ConfigError(f"rows must be a writeable C-contiguous float64 array of shape ({self.n_signals}, n), "
                              f"got {rows.dtype} {rows.shape}")
        if _kernel is not None:
            _kernel(self.sos, rows, self.zi)
        else:  # only when SciPy moved its kernel (tested by patching it away)
            y, zf = signal.sosfilt(self.sos, rows, axis=-1, zi=np.moveaxis(self.zi, 1, 0))
            rows[...] = y
            self.zi[...] = np.moveaxis(zf, 0, 1)
        return rows

    def process(self, x: ArrayLike) -> NDArray[np.float64]:
        """Filter a chunk (n_samples, n_signals) (or (n_samples,) for one signal) along
        axis 0; returns a new array of the same shape, V or whatever unit ``x`` has."""
        a = np.asarray(x, dtype=np.float64)
        one_d = a.ndim == 1
        cols = a[:, None] if one_d else a
        if cols.ndim != 2:
            raise ConfigError(f"chunk must be (n_samples,) or (n_samples, n_signals), got shape {a.shape}")
        rows = np.array(cols.T, dtype=np.float64, order="C")  # a copy, filtered in place
        out = self.filter_rows(rows).T
        return out[:, 0] if one_d else out
