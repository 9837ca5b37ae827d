"""The band-power chain against scipy reference designs, sinusoid facts and Equation 1."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

from handctl.cursor.dsp import BandGains, BandPowerChain, ChainConfig, equation_1
from handctl.errors import ConfigError

FS = 2000.0


def _sine(f: float, amp: float, seconds: float = 6.0, fs: float = FS) -> np.ndarray:
    t = np.arange(int(seconds * fs)) / fs
    return amp * np.sin(2 * np.pi * f * t + 0.4)


def _settled_power(x: np.ndarray, config: ChainConfig | None = None) -> np.ndarray:
    out = BandPowerChain(config or ChainConfig()).process(x)
    return out.powers_v2[-8:].mean(axis=0)  # the last 2 s, after every transient


@pytest.mark.parametrize(("f", "band"), [(90.0, 0), (140.0, 1)])
def test_a_sine_at_a_band_centre_keeps_its_mean_square(f: float, band: int) -> None:
    # a sinusoid of amplitude A has mean square A^2 / 2; a Butterworth band-pass passes its
    # centre at unity gain and the notches are far away
    a = 10e-6
    p = _settled_power(_sine(f, a))
    assert p[band] == pytest.approx(a * a / 2, rel=0.02)
    assert p[1 - band] < 1e-3 * a * a / 2  # the other band rejects it (> 30 dB)


@pytest.mark.parametrize("f", [60.0, 120.0, 180.0, 240.0])
def test_mains_and_harmonics_are_rejected(f: float) -> None:
    a = 100e-6  # hum far stronger than the EMG bands
    p = _settled_power(_sine(f, a))
    assert p.max() < 1e-6 * a * a / 2  # better than 60 dB


def test_fifty_hz_option_notches_fifty_and_its_harmonics() -> None:
    c = ChainConfig(mains_hz=50.0)
    for f in (50.0, 100.0, 150.0, 200.0):
        assert _settled_power(_sine(f, 100e-6), c).max() < 1e-6 * (100e-6) ** 2 / 2


def test_band_response_matches_an_independent_scipy_design() -> None:
    """Steady-state gain of the chain's band 1 at several frequencies equals |H| of
    scipy's own butter(4, [80, 100]) times the notches' |H| (designed here, in ba form)."""
    freqs = [70.0, 80.0, 85.0, 95.0, 100.0, 110.0]
    b, a = signal.butter(4, [80.0, 100.0], "bandpass", fs=FS)
    h_band = np.abs(signal.freqz(b, a, worN=freqs, fs=FS)[1])
    h_notch = np.ones(len(freqs))
    for f0 in (60.0, 120.0, 180.0, 240.0):
        nb, na = signal.iirnotch(f0, 30.0, fs=FS)
        h_notch *= np.abs(signal.freqz(nb, na, worN=freqs, fs=FS)[1])
    for f, h in zip(freqs, h_band * h_notch):
        p = _settled_power(_sine(f, 1.0, seconds=8.0))[0]
        assert np.sqrt(2 * p) == pytest.approx(h, rel=0.01, abs=1e-4)


def test_equation_1_by_hand() -> None:
    # seed 002 Eq. 1: x = 1.75 P1/g1 - 0.75 P2/g2, y = 1.75 P2/g2 - 0.75 P1/g1
    assert equation_1(1.0, 0.0).tolist() == [1.75, -0.75]
    assert equation_1(0.0, 1.0).tolist() == [-0.75, 1.75]
    assert equation_1(0.4, 0.4).tolist() == pytest.approx([0.4, 0.4])


def test_chain_applies_gains_before_equation_1() -> None:
    a1, a2 = 8e-6, 4e-6
    x = _sine(90.0, a1) + _sine(140.0, a2)
    gains = BandGains(a1 * a1 / 2, a2 * a2 / 2)  # each band's power -> 1
    out = BandPowerChain(ChainConfig(), gains).process(x)
    assert out.raw_xy[-4:].mean(axis=0) == pytest.approx([1.0, 1.0], rel=0.03)  # 1.75 - 0.75 on both axes


def test_lowpass_and_update_rate_follow_the_seed() -> None:
    """4 Hz updates; the position low-pass is a 0.5 Hz Butterworth at 4 Hz: its step
    response equals scipy's lfilter of butter(2, 0.5, fs=4) (ba form) on the raw positions."""
    x = np.concatenate([np.zeros(int(2 * FS)), _sine(90.0, 1e-5, 10.0)])
    chain = BandPowerChain(ChainConfig(), BandGains(1e-10, 1e-10))
    out = chain.process(x)
    assert out.n_updates == 48  # 12 s at 4 Hz
    assert np.diff(out.end_sample).tolist() == [500] * 47
    b, a = signal.butter(2, 0.5, "lowpass", fs=4.0)
    np.testing.assert_allclose(out.xy, signal.lfilter(b, a, out.raw_xy, axis=0), rtol=1e-9, atol=1e-12)


def test_display_interpolates_seven_points_between_updates() -> None:
    c = ChainConfig()
    assert (c.display_hz, c.display_delay_s) == (32.0, 0.25)
    out = BandPowerChain(c, BandGains(1e-10, 1e-10)).process(_sine(90.0, 1e-5, 3.0))
    d = out.display_xy.reshape(-1, 8, 2)
    np.testing.assert_array_equal(d[:, -1], out.xy)
    prev = np.vstack([[0.0, 0.0], out.xy[:-1]])
    for i in range(8):
        np.testing.assert_allclose(d[:, i], prev + (out.xy - prev) * (i + 1) / 8, rtol=1e-12, atol=1e-15)


def test_a_rate_not_a_multiple_of_four_still_updates_at_four_hz() -> None:
    c = ChainConfig(sample_rate_hz=3125.0)
    out = BandPowerChain(c).process(np.zeros(3125 * 5))
    assert out.n_updates == 20
    assert set(np.diff(out.end_sample).tolist()) <= {781, 782}


def test_bad_configs_raise() -> None:
    with pytest.raises(ConfigError):
        ChainConfig(sample_rate_hz=250.0)
    with pytest.raises(ConfigError):
        ChainConfig(lowpass_hz=3.0)
    with pytest.raises(ConfigError):
        BandGains(0.0, 1.0)
    with pytest.raises(ValueError):
        BandPowerChain().process(np.array([0.0, np.nan]))


_SIGNAL = np.random.default_rng(7).standard_normal(3000) * 1e-5 + _sine(60.0, 3e-5, 1.5)
_REF = BandPowerChain(ChainConfig(), BandGains(1e-10, 2e-10)).process(_SIGNAL)


@settings(max_examples=15, deadline=None)
@given(st.lists(st.integers(1, 1500), min_size=1, max_size=40))
def test_any_chunking_equals_one_batch_call_bit_for_bit(sizes: list[int]) -> None:
    chain = BandPowerChain(ChainConfig(), BandGains(1e-10, 2e-10))
    outs, i, k = [], 0, 0
    while i < _SIGNAL.size:
        n = sizes[k % len(sizes)]
        outs.append(chain.process(_SIGNAL[i:i + n]))
        i, k = i + n, k + 1
    for field in ("powers_v2", "raw_xy", "xy", "display_xy", "end_sample"):
        np.testing.assert_array_equal(np.concatenate([getattr(o, field) for o in outs]), getattr(_REF, field))
