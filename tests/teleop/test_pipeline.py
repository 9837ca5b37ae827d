"""The 25 Hz / 400 ms input chain: causal, chunk-invariant, and equal to an independent
reference (every 4th sample of a 100 Hz stream, then a 10-tap boxcar by np.convolve)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.errors import ConfigError
from handctl.teleop import ResampledAverage, process_recording
from handctl.types import EMGChunk


def _stream(n: int = 400, channels: int = 9, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return np.arange(n) / 100.0, np.abs(rng.normal(0, 1, (n, channels)))


def test_equals_subsampling_then_a_boxcar() -> None:
    t, x = _stream()
    tt, y = process_recording(t, x)
    held = x[::4]  # 100 Hz -> 25 Hz: the sample at each tick
    ref = np.column_stack([np.convolve(held[:, c], np.ones(10) / 10, mode="valid") for c in range(x.shape[1])])
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(tt, t[::4][9:], atol=1e-12)  # first output once 10 ticks (400 ms) exist


def test_zero_order_hold_between_irregular_samples() -> None:
    # samples at 0, 0.1, 0.25 s: ticks 0, 0.04, 0.08 hold sample 0; 0.12..0.24 hold sample 1
    pipe = ResampledAverage(1, window=1)
    tt, y = pipe.push([0.0, 0.1, 0.25], [[1.0], [2.0], [3.0]])
    np.testing.assert_allclose(tt, [0.0, 0.04, 0.08, 0.12, 0.16, 0.20, 0.24])
    np.testing.assert_allclose(y[:, 0], [1, 1, 1, 2, 2, 2, 2])


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(1, 37), min_size=1, max_size=30))
def test_chunking_never_changes_the_output(sizes: list[int]) -> None:
    t, x = _stream(300, 4)
    whole_t, whole = process_recording(t, x)
    pipe = ResampledAverage(4)
    parts_t, parts = [], []
    i = 0
    for n in sizes * 20:
        if i >= len(t):
            break
        a, b = pipe.push(t[i:i + n], x[i:i + n])
        parts_t.append(a)
        parts.append(b)
        i += n
    if i < len(t):
        a, b = pipe.push(t[i:], x[i:])
        parts_t.append(a)
        parts.append(b)
    assert np.array_equal(np.concatenate(parts_t), whole_t)
    assert np.array_equal(np.vstack(parts), whole)


def test_causal_future_samples_do_not_change_past_outputs() -> None:
    t, x = _stream(200, 2)
    _, first = process_recording(t[:120], x[:120])
    x2 = x.copy()
    x2[120:] += 100.0
    _, again = process_recording(t, x2)
    assert np.array_equal(again[: len(first)], first)


def test_emg_chunks_and_bad_input() -> None:
    t, x = _stream(100, 9)
    pipe = ResampledAverage(9)
    a, b = pipe.push_chunk(EMGChunk(0.0, x[:50], 100.0))
    c, d = pipe.push_chunk(EMGChunk(0.5, x[50:], 100.0))
    ref_t, ref = process_recording(t, x)
    assert np.array_equal(np.vstack([b, d]), ref)
    with pytest.raises(ConfigError):
        pipe.push([0.1], x[:1])  # time went backwards
    with pytest.raises(ConfigError):
        pipe.push([5.0], x[:1, :3])  # wrong channel count
