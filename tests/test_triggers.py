import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

from handctl.cli.experiments.core_reference import ReferenceHysteresisTrigger
from handctl.errors import ConfigError
from handctl.triggers import EnvelopeDetector, HysteresisTrigger, SOSStream
from handctl.types import EMGChunk


@settings(max_examples=40, deadline=None)
@given(cuts=st.lists(st.integers(min_value=1, max_value=399), max_size=8), seed=st.integers(0, 2**16))
def test_streaming_envelope_equals_batch(cuts: list[int], seed: int) -> None:
    x = np.random.default_rng(seed).standard_normal((400, 2))
    batch = EnvelopeDetector(1000.0).process(x)
    stream = EnvelopeDetector(1000.0)
    bounds = [0, *sorted(set(cuts)), 400]
    pieces = [stream.process(x[a:b]) for a, b in zip(bounds, bounds[1:]) if b > a]
    np.testing.assert_allclose(np.concatenate(pieces), batch, rtol=0, atol=1e-15)


def test_envelope_tracks_amplitude() -> None:
    rng = np.random.default_rng(0)
    x = np.concatenate([0.01 * rng.standard_normal(2000), 1.0 * rng.standard_normal(2000)])
    env = EnvelopeDetector(1000.0, cutoff_hz=4.0).process(EMGChunk(0.0, x[:, None], 1000.0))[:, 0]
    # rectified Gaussian noise has mean sqrt(2/pi) times its RMS
    assert env[3500:].mean() == pytest.approx(np.sqrt(2 / np.pi), rel=0.1)
    assert env[1500:2000].mean() < 0.02


def test_envelope_rejects_wrong_rate() -> None:
    with pytest.raises(ValueError, match="Hz"):
        EnvelopeDetector(1000.0).process(EMGChunk(0.0, np.zeros((4, 1)), 500.0))
    with pytest.raises(ValueError):
        EnvelopeDetector(100.0, cutoff_hz=60.0)


def test_hysteresis_does_not_chatter() -> None:
    trig = HysteresisTrigger(on_v=1.0, off_v=0.5)
    signal = np.array([0.0, 1.1, 0.9, 1.05, 0.7, 0.4, 0.6, 0.45, 1.2])
    events = trig.update(signal, np.arange(signal.size) * 0.1)
    assert [(e.rising, round(e.timestamp, 6)) for e in events] == [(True, 0.1), (False, 0.5), (True, 0.8)]


def test_refractory_time_ignores_quick_flips() -> None:
    trig = HysteresisTrigger(on_v=1.0, off_v=0.5, min_hold_s=0.25)
    events = trig.update(np.array([2.0, 0.0, 0.0, 0.0, 0.0]), np.arange(5) * 0.1)
    assert [round(e.timestamp, 6) for e in events] == [0.0, 0.3]


def test_thresholds_must_be_ordered() -> None:
    with pytest.raises(ValueError, match="below"):
        HysteresisTrigger(on_v=0.5, off_v=0.5)


# -- the fast paths against the straightforward versions, bit for bit --------------------

def _pieces(n: int, cuts: list[int]) -> list[tuple[int, int]]:
    bounds = [0, *sorted({c for c in cuts if 0 < c < n}), n]
    return [(a, b) for a, b in zip(bounds, bounds[1:]) if b > a]


@settings(max_examples=60, deadline=None)
@given(cuts=st.lists(st.integers(1, 299), max_size=12), seed=st.integers(0, 2**16),
       channels=st.integers(1, 4), order=st.integers(1, 6), band=st.booleans())
def test_sos_stream_is_scipy_sosfilt_bit_for_bit(cuts: list[int], seed: int, channels: int, order: int,
                                                 band: bool) -> None:
    # the reference: SciPy's public sosfilt over the whole recording, and over the same
    # chunks with its zi carried (both must give the same bits as the stream)
    sos = signal.butter(order, [20.0, 150.0] if band else 4.0, "bandpass" if band else "low", fs=1000.0, output="sos")
    x = np.random.default_rng(seed).standard_normal((300, channels)) * 1e-4
    whole = signal.sosfilt(sos, x, axis=0)
    stream = SOSStream(sos, channels)
    zi = np.zeros((sos.shape[0], 2, channels))
    ours, theirs = [], []
    for a, b in _pieces(300, cuts):
        ours.append(stream.process(x[a:b]))
        y, zi = signal.sosfilt(sos, x[a:b], axis=0, zi=zi)
        theirs.append(y)
    assert np.array_equal(np.concatenate(ours), whole)
    assert np.array_equal(np.concatenate(theirs), whole)


def test_sos_stream_fallback_without_the_private_kernel_gives_the_same_bits(monkeypatch: pytest.MonkeyPatch) -> None:
    # the path taken if a SciPy release moves its private sosfilt kernel
    import handctl.triggers.sosstream as mod

    sos = signal.butter(4, [20.0, 150.0], "bandpass", fs=1000.0, output="sos")
    x = np.random.default_rng(9).standard_normal((200, 3)) * 1e-4
    whole = signal.sosfilt(sos, x, axis=0)
    monkeypatch.setattr(mod, "_kernel", None)
    stream = SOSStream(sos, 3)
    got = np.concatenate([stream.process(x[a:b]) for a, b in _pieces(200, [7, 20, 21, 150])])
    assert np.array_equal(got, whole)


def test_sos_stream_one_d_and_reset() -> None:
    sos = signal.butter(2, 4.0, fs=1000.0, output="sos")
    x = np.random.default_rng(3).standard_normal(100)
    s = SOSStream(sos)
    first = s.process(x)
    assert first.shape == (100,) and np.array_equal(first, signal.sosfilt(sos, x))
    s.reset()
    assert np.array_equal(s.process(x), first)


def test_sos_stream_rejects_bad_input() -> None:
    sos = signal.butter(2, 4.0, fs=1000.0, output="sos")
    with pytest.raises(ConfigError):
        SOSStream(sos[:, :5])
    bad = sos.copy()
    bad[0, 3] = 2.0  # a0 != 1: the kernel assumes normalised sections
    with pytest.raises(ConfigError):
        SOSStream(bad)
    with pytest.raises(ConfigError):
        SOSStream(sos, 0)
    with pytest.raises(ConfigError):
        SOSStream(sos, 2).filter_rows(np.zeros((2, 10)).T)  # not C-contiguous
    with pytest.raises(ConfigError):
        SOSStream(sos, 2).filter_rows(np.zeros((3, 10)))


@settings(max_examples=40, deadline=None)
@given(cuts=st.lists(st.integers(1, 399), max_size=10), seed=st.integers(0, 2**16))
def test_streaming_envelope_is_sosfilt_of_the_rectified_signal_bit_for_bit(cuts: list[int], seed: int) -> None:
    x = np.random.default_rng(seed).standard_normal((400, 3))
    det = EnvelopeDetector(1000.0, cutoff_hz=4.0)
    reference = signal.sosfilt(signal.butter(2, 4.0, fs=1000.0, output="sos"), np.abs(x), axis=0)
    got = np.concatenate([det.process(EMGChunk(a / 1000.0, x[a:b], 1000.0)) for a, b in _pieces(400, cuts)])
    assert np.array_equal(got, reference)


def test_envelope_refuses_a_change_of_channel_count_until_reset() -> None:
    det = EnvelopeDetector(1000.0)
    det.process(np.zeros((10, 2)))
    with pytest.raises(ConfigError):
        det.process(np.zeros((10, 3)))
    det.reset()
    assert det.process(np.zeros((10, 3))).shape == (10, 3)


@settings(max_examples=80, deadline=None)
@given(levels=st.lists(st.sampled_from([0.0, 0.5, 0.9, 1.1, 2.0, 3.5, float("nan")]), min_size=1, max_size=120),
       cuts=st.lists(st.integers(1, 119), max_size=8), hold=st.sampled_from([0.0, 0.003, 0.01, 0.05]))
def test_trigger_matches_the_sample_by_sample_loop(levels: list[float], cuts: list[int], hold: float) -> None:
    env = np.asarray(levels)
    times = np.arange(env.size) / 1000.0
    fast, slow = HysteresisTrigger(2.5, 1.0, hold), ReferenceHysteresisTrigger(2.5, 1.0, hold)
    got, want = [], []
    for a, b in _pieces(env.size, cuts):
        got += fast.update(env[a:b], times[a:b])
        want += slow.update(env[a:b], times[a:b])
    assert got == want
    assert fast.state is slow.state
