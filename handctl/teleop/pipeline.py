"""The input side: synchronous resampling to 25 Hz and a 400 ms moving average.

The paper's electrodes deliver an already amplified, band-passed and rectified EMG
envelope, sampled at 100 Hz; the PC subsamples the joint EMG + tracker + FSR stream
synchronously at 25 Hz and takes the moving average over 400 ms (10 samples). The
same chain runs on the training targets (pose, force), so inputs and targets stay aligned.

:class:`ResampledAverage` does both, causally and chunk-invariantly: the output depends
only on the samples, never on how they were split into chunks (the tests push the same
stream in random chunkings and compare bit for bit). Tick ``k`` is at
``t_first + k / rate_hz``; its value is the newest input sample at or before the tick
(zero-order hold, "synchronous subsampling"), and the output at tick ``k`` is the mean of
ticks ``k - 9 .. k``. The first nine ticks have no full window and produce no output.

Normalisation (per-channel mean / std from the training set) belongs to the trained model
(:class:`~handctl.teleop.model.TeleopModel`), which stores its statistics with it.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError
from ..types import EMGChunk

__all__ = ["ResampledAverage", "process_recording", "RESAMPLE_HZ", "WINDOW_TICKS"]

F = NDArray[np.float64]
#: the paper's synchronous subsampling rate, Hz
RESAMPLE_HZ = 25.0
#: the paper's moving average: 400 ms at 25 Hz
WINDOW_TICKS = 10
_EPS = 1e-9


class ResampledAverage:
    """Resample a multi-channel stream to ``rate_hz`` and average the last ``window`` ticks.

    :param n_channels: values per sample (any N >= 1: EMG electrodes, or pose + force).
    :param rate_hz: output tick rate, Hz (> 0; the paper's 25).
    :param window: ticks averaged (>= 1; the paper's 10 = 400 ms).
    :raises ConfigError: for a bad parameter.
    """

    def __init__(self, n_channels: int, rate_hz: float = RESAMPLE_HZ, window: int = WINDOW_TICKS) -> None:
        if n_channels < 1 or not (rate_hz > 0 and math.isfinite(rate_hz)) or window < 1:
            raise ConfigError(f"need n_channels >= 1, rate_hz > 0 and window >= 1, got {n_channels}, {rate_hz}, {window}")
        self.n_channels = int(n_channels)
        self.rate_hz = float(rate_hz)
        self.window = int(window)
        self.reset()

    def reset(self) -> None:
        """Forget every sample (the next one starts tick 0)."""
        self._t_first: float | None = None
        self._next_tick = 0
        self._last_t = -math.inf
        self._last: F | None = None
        self._ring: deque[F] = deque(maxlen=self.window)

    def tick_time(self, k: int) -> float:
        """Time of tick ``k``, s (after the first sample arrived)."""
        assert self._t_first is not None
        return self._t_first + k / self.rate_hz

    def push(self, times_s: ArrayLike, values: ArrayLike) -> tuple[F, F]:
        """Add samples; return the ``(tick_times_s (m,), averages (m, n_channels))`` completed.

        A tick is completed once a sample at or after it has arrived (the zero-order hold
        cannot know the value at a tick before then).

        :param times_s: (n,) strictly increasing sample times, s.
        :param values: (n, n_channels) samples.
        :raises ConfigError: wrong shape, or times not after the previous chunk's.
        """
        t = np.asarray(times_s, dtype=np.float64).reshape(-1)
        x = np.asarray(values, dtype=np.float64)
        if x.ndim != 2 or x.shape != (t.shape[0], self.n_channels):
            raise ConfigError(f"expected values of shape ({t.shape[0]}, {self.n_channels}), got {x.shape}")
        if t.size and (t[0] <= self._last_t or np.any(np.diff(t) <= 0)):
            raise ConfigError("sample times must increase strictly, also across chunks")
        out_t: list[float] = []
        out_x: list[F] = []
        if t.size == 0:
            return np.zeros(0), np.zeros((0, self.n_channels))
        if self._t_first is None:
            self._t_first = float(t[0])
        for i in range(t.shape[0]):
            ti = float(t[i])
            # every tick strictly before this sample is held at the previous sample
            while self.tick_time(self._next_tick) < ti - _EPS:
                self._emit(self._last, out_t, out_x)
            if abs(self.tick_time(self._next_tick) - ti) <= _EPS:
                self._emit(x[i], out_t, out_x)
            self._last = x[i].copy()
            self._last_t = ti
        if out_t:
            return np.array(out_t), np.vstack(out_x)
        return np.zeros(0), np.zeros((0, self.n_channels))

    def push_chunk(self, chunk: EMGChunk) -> tuple[F, F]:
        """:meth:`push` for an :class:`~handctl.types.EMGChunk` (its sample times)."""
        return self.push(chunk.sample_times(), chunk.samples_v)

    def _emit(self, value: F | None, out_t: list[float], out_x: list[F]) -> None:
        k = self._next_tick
        self._next_tick += 1
        if value is None:
            return
        self._ring.append(value)
        if len(self._ring) == self.window:
            out_t.append(self.tick_time(k))
            out_x.append(np.mean(np.stack(self._ring), axis=0))


def process_recording(times_s: ArrayLike, values: ArrayLike, rate_hz: float = RESAMPLE_HZ,
                      window: int = WINDOW_TICKS) -> tuple[F, F]:
    """Run a whole recording through a fresh :class:`ResampledAverage`."""
    x = np.asarray(values, dtype=np.float64)
    return ResampledAverage(x.shape[1], rate_hz, window).push(times_s, x)
