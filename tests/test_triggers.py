import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.triggers import EnvelopeDetector, HysteresisTrigger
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
