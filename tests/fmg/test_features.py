"""RMS / slope features: the streaming path equals the batch path bit for bit."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.errors import ConfigError
from handctl.fmg.features import FeatureBlock, FeatureStream, WindowSpec, extract


def _stream(data: np.ndarray, cuts: list[int], spec: WindowSpec) -> FeatureBlock:
    s = FeatureStream(data.shape[1], spec)
    edges = [0, *sorted(set(min(c, len(data)) for c in cuts)), len(data)]
    return FeatureBlock.concat([s.push(data[a:b]) for a, b in zip(edges, edges[1:])], data.shape[1])


@settings(max_examples=150, deadline=None)
@given(n=st.integers(0, 900), channels=st.integers(1, 12), cuts=st.lists(st.integers(0, 900), max_size=25),
       seed=st.integers(0, 2**31), geometry=st.sampled_from([(0.150, 0.100), (0.150, 0.150), (0.020, 0.007), (0.010, 0.001)]))
def test_any_chunking_gives_the_batch_features_exactly(n: int, channels: int, cuts: list[int], seed: int,
                                                       geometry: tuple[float, float]) -> None:
    spec = WindowSpec(1000.0, *geometry)
    data = np.random.default_rng(seed).normal(1.0, 0.5, (n, channels))
    batch, streamed = extract(data, spec), _stream(data, cuts, spec)
    assert np.array_equal(batch.index, streamed.index)
    assert np.array_equal(batch.end_sample, streamed.end_sample)
    assert np.array_equal(batch.rms, streamed.rms)
    assert np.array_equal(batch.slope, streamed.slope, equal_nan=True)


def test_sample_by_sample_equals_batch() -> None:
    data = np.random.default_rng(1).random((1000, 12))
    s = FeatureStream(12)
    streamed = FeatureBlock.concat([s.push(row) for row in data], 12)
    batch = extract(data)
    assert len(batch) == 9 and np.array_equal(batch.rms, streamed.rms)
    assert np.array_equal(batch.slope, streamed.slope, equal_nan=True)


def test_window_geometry_and_values_follow_the_paper() -> None:
    # 1 V for 300 samples then 2 V: windows of 150 samples every 100 samples at 1 kHz.
    data = np.concatenate([np.ones(300), 2 * np.ones(300)])[:, None]
    f = extract(data)
    assert list(f.end_sample) == [150, 250, 350, 450, 550]
    assert np.isnan(f.slope[0, 0])
    # Window 2 covers samples 200..349: 100 at 1 V and 50 at 2 V.
    assert f.rms[2, 0] == pytest.approx(np.sqrt((100 * 1 + 50 * 4) / 150))
    assert f.slope[2, 0] == pytest.approx((f.rms[2, 0] - 1.0) / 0.150)  # Eq. 3 with t_ws = 150 ms
    assert f.slope[4, 0] == 0.0


def test_bad_input_is_refused_and_nothing_is_consumed() -> None:
    s = FeatureStream(2)
    with pytest.raises(ConfigError, match="channels"):
        s.push(np.zeros((10, 3)))
    with pytest.raises(ConfigError, match="nan"):
        s.push(np.array([[1.0, np.nan]]))
    assert s.samples_seen == 0
    with pytest.raises(ConfigError, match="whole number"):
        WindowSpec(1000.0, 0.1505, 0.1)
    with pytest.raises(ConfigError, match="must not exceed"):
        WindowSpec(1000.0, 0.1, 0.15)


# -- the faster code against the code it replaced (tests/fmg/reference_features.py) --------------
@pytest.mark.filterwarnings("ignore:overflow encountered")
@settings(max_examples=150, deadline=None)
@given(n=st.integers(0, 2500), channels=st.integers(1, 12), cuts=st.lists(st.integers(0, 2500), max_size=40),
       seed=st.integers(0, 2**31), scale=st.sampled_from([1e-3, 1.0, 1e150]),
       geometry=st.sampled_from([(0.150, 0.100), (0.150, 0.150), (0.020, 0.007), (0.010, 0.001), (0.200, 0.050),
                                 (0.015, 0.010), (0.060, 0.040)]))
def test_batch_and_any_chunking_are_bit_identical_to_the_reference(n: int, channels: int, cuts: list[int], seed: int,
                                                                   scale: float, geometry: tuple[float, float]) -> None:
    from handctl.cli.experiments import fmg_features_reference as ref

    spec = WindowSpec(1000.0, *geometry)
    data = np.random.default_rng(seed).normal(1.0, 0.5, (n, channels)) * scale  # 1e150: squares overflow to inf
    want = ref.extract(data, ref.WindowSpec(1000.0, *geometry))
    s = FeatureStream(channels, spec)
    edges = [0, *sorted(set(min(c, n) for c in cuts)), n]
    pieces = [data[a] if b - a == 1 and a % 2 else data[a:b] for a, b in zip(edges, edges[1:])]  # (C,) and (k, C)
    for got in (extract(data, spec), FeatureBlock.concat([s.push(p) for p in pieces], channels)):
        assert np.array_equal(want.index, got.index) and np.array_equal(want.end_sample, got.end_sample)
        assert np.array_equal(want.rms, got.rms, equal_nan=True)
        assert np.array_equal(want.slope, got.slope, equal_nan=True)


@pytest.mark.filterwarnings("ignore:overflow encountered")
def test_one_sample_pushes_are_bit_identical_to_the_reference_and_refuse_nan() -> None:
    from handctl.cli.experiments import fmg_features_reference as ref

    data = np.random.default_rng(7).random((1234, 12))
    want = ref.extract(data)
    s = FeatureStream(12)
    got = FeatureBlock.concat([s.push(data[i:i + 1]) for i in range(len(data))], 12)
    assert np.array_equal(want.rms, got.rms) and np.array_equal(want.slope, got.slope, equal_nan=True)
    seen = s.samples_seen
    for bad in (np.array([np.nan] + [1.0] * 11), np.array([[np.inf] + [1.0] * 11]), np.full((3, 12), -np.inf)):
        with pytest.raises(ConfigError, match="nan"):
            s.push(bad)
    assert s.samples_seen == seen
    huge = np.full(12, 1e200)  # finite: its square overflows, which must not read as nan
    s.push(huge)
    assert s.samples_seen == seen + 1


def test_what_a_caller_does_with_pushed_and_returned_arrays_changes_nothing_after() -> None:
    """The stream copies what it keeps: a driver reusing its buffer, or a caller scaling the
    features it got, leaves the next windows as the reference computes them."""
    from handctl.cli.experiments import fmg_features_reference as ref

    data = np.random.default_rng(11).integers(0, 4096, (1000, 3)).astype(np.float64)
    want = ref.extract(data)
    s = FeatureStream(3)
    got = []
    reused = np.empty((1, 3))
    for i, row in enumerate(data):
        if i % 3 == 0:
            reused[0] = row
            f = s.push(reused)  # the same buffer every time
        elif i % 3 == 1:
            f = s.push(row.astype(np.int64))  # integer counts, converted exactly
        else:
            f = s.push(row.tolist())  # a plain list
        if len(f):
            got.append((f.rms.copy(), f.slope.copy()))
            f.rms[:] = -1.0  # the caller's to change
            f.slope[:] = -1.0
        reused[0] = np.nan  # and the buffer is overwritten after the push
    assert np.array_equal(np.vstack([r for r, _ in got]), want.rms)
    assert np.array_equal(np.vstack([sl for _, sl in got]), want.slope, equal_nan=True)


@pytest.mark.filterwarnings("ignore:overflow encountered")
@settings(max_examples=80, deadline=None)
@given(blocks=st.integers(0, 14), kinds=st.lists(st.sampled_from(["view", "reused", "fortran", "strided", "big_endian",
                                                                  "float32", "nan", "split"]), min_size=14, max_size=14),
       seed=st.integers(0, 2**31), scale=st.sampled_from([1.0, 1e150]))
def test_whole_block_pushes_of_every_layout_are_bit_identical_to_the_reference(blocks: int, kinds: list[str], seed: int,
                                                                              scale: float) -> None:
    """The live session pushes exactly one block (50 samples) at a time: the fast path for
    that takes C-contiguous native float64 blocks; any other layout or dtype goes the general
    way, a block with a nan is refused whole, and a reused buffer changes nothing after."""
    from handctl.cli.experiments import fmg_features_reference as ref

    g, c = 50, 12
    rng = np.random.default_rng(seed)
    data = rng.normal(1.0, 0.5, (blocks * g, c)) * scale
    s = FeatureStream(c)
    reused = np.empty((g, c))
    wide = np.empty((g, 2 * c))
    got = []
    for b in range(blocks):
        block, kind = data[b * g:(b + 1) * g], kinds[b]
        if kind == "nan":
            bad = block.copy()
            bad[rng.integers(0, g), rng.integers(0, c)] = np.nan
            seen = s.samples_seen
            with pytest.raises(ConfigError, match="nan"):
                s.push(bad)
            assert s.samples_seen == seen
        if kind == "reused":
            reused[...] = block
            push = reused
        elif kind == "fortran":
            push = np.asfortranarray(block)
        elif kind == "strided":
            wide[:, ::2] = block
            push = wide[:, ::2]
        elif kind == "big_endian":
            push = block.astype(">f8")
        elif kind == "float32" and scale < 1e30:  # rounded to float32 and back: the reference gets the same values
            data[b * g:(b + 1) * g] = block.astype(np.float32).astype(np.float64)
            push = data[b * g:(b + 1) * g].astype(np.float32)
        else:
            push = block
        if kind == "split":
            got += [s.push(push[:17]), s.push(push[17:])]
        else:
            got.append(s.push(push))
        reused[...] = np.nan
    want = ref.extract(data)
    streamed = FeatureBlock.concat(got, c)
    assert np.array_equal(want.index, streamed.index)
    assert np.array_equal(want.rms, streamed.rms, equal_nan=True)
    assert np.array_equal(want.slope, streamed.slope, equal_nan=True)


def test_a_ring_grown_by_one_huge_push_keeps_giving_the_reference_bits() -> None:
    """Past a few thousand block sums the ring gets no per-row views and is sliced instead."""
    from handctl.cli.experiments import fmg_features_reference as ref

    spec = WindowSpec(1000.0, 0.010, 0.001)  # one-sample blocks: 6,000 block sums in the first push
    data = np.random.default_rng(5).normal(1.0, 0.5, (6500, 4))
    s = FeatureStream(4, spec)
    got = [s.push(data[:6000])] + [s.push(data[i:i + 1]) for i in range(6000, 6500)]
    assert s._sums.shape[0] > FeatureStream._RING_VIEWS  # the sliced path was taken
    want = ref.extract(data, ref.WindowSpec(1000.0, 0.010, 0.001))
    streamed = FeatureBlock.concat(got, 4)
    assert np.array_equal(want.rms, streamed.rms) and np.array_equal(want.slope, streamed.slope, equal_nan=True)
