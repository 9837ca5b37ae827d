"""sim://emg's band-power mode: the seed's two bands, mains hum, faults, determinism.

Spectral facts are measured with scipy's Welch estimator, independently of the chain."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

import handctl
from handctl.sim import SimWorld
from handctl.sim.fakes.emg import BandPowerSubject


def _band_rms(x: np.ndarray, fs: float, lo: float, hi: float) -> float:
    f, p = signal.welch(x, fs, nperseg=int(fs))
    m = (f >= lo) & (f <= hi)
    return float(np.sqrt(np.trapezoid(p[m], f[m])))


def _record(p1: float, p2: float, seconds: float = 8.0, seed: int = 2, **kw) -> np.ndarray:
    s = BandPowerSubject(seed, 2000.0, **kw)
    s.set_powers(0.0, p1, p2)
    s.generate(2000)  # the muscle's lag settles
    return s.generate(int(seconds * 2000))[:, 0]


def test_intent_sets_the_power_of_each_band() -> None:
    b1 = _record(1.0, 0.05)
    b2 = _record(0.05, 1.0)
    # raising band 1's intent from 0.05 to 1 raises its power ~20x and leaves band 2 low
    assert _band_rms(b1, 2000, 80, 100) ** 2 > 8 * _band_rms(b2, 2000, 80, 100) ** 2
    assert _band_rms(b2, 2000, 130, 150) ** 2 > 8 * _band_rms(b1, 2000, 130, 150) ** 2


def test_bands_are_noise_not_sinusoids() -> None:
    f, p = signal.welch(_record(1.0, 1.0, hum_v=()), 2000, nperseg=2000)
    band = p[(f >= 82) & (f <= 98)]
    assert band.max() < 5 * np.median(band)  # a spread spectrum, no line


@pytest.mark.parametrize("mains", [60.0, 50.0])
def test_mains_hum_and_harmonics(mains: float) -> None:
    x = _record(0.05, 0.05, mains_hz=mains)
    f, p = signal.welch(x, 2000, nperseg=4000)
    for h in (1, 2, 3):
        at = p[np.argmin(np.abs(f - h * mains))]
        beside = np.median(p[(f > h * mains + 5) & (f < h * mains + 15)])
        assert at > 30 * beside, f"no line at {h * mains} Hz"


def test_fatigue_lowers_the_power_for_the_same_intent() -> None:
    s = BandPowerSubject(4, 2000.0, fatigue_tau_s=10.0, fatigue_depth=0.4, hum_v=())
    s.set_powers(0.0, 1.0, 1.0)
    early = s.generate(20000)[:, 0]
    s.generate(2000 * 40)
    late = s.generate(20000)[:, 0]
    assert _band_rms(late, 2000, 80, 100) < 0.8 * _band_rms(early, 2000, 80, 100)


def test_electrode_off_is_flat_and_saturation_is_clipped() -> None:
    s = BandPowerSubject(1, 2000.0, range_v=8e-3)
    s.set_fault(0.0, "electrode_off")
    assert np.ptp(s.generate(500)[:, 0]) == 0.0
    s.set_fault(0.0, "saturation")
    assert np.all(s.generate(500)[:, 0] == 8e-3)
    s.set_fault(0.0, None)
    assert np.ptp(s.generate(500)[:, 0]) > 1e-5


def test_the_fake_is_deterministic_per_seed_and_reads_any_way() -> None:
    def run(seed: int, reads: int) -> np.ndarray:
        world = SimWorld(seed=seed)
        with handctl.open_emg("sim://emg?mode=bandpower&sample_rate_hz=2000&block_samples=50", world=world) as emg:
            emg.command_powers(0.8, 0.3)
            out = []
            for _ in range(reads):
                world.advance(0.1)
                out.append(emg.read().samples_v)
        return np.concatenate(out)[:8000]

    a, b = run(5, 40), run(5, 40)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, run(6, 40))


def test_url_faults_schedule_an_electrode_off_window() -> None:
    world = SimWorld(seed=0)
    url = "sim://emg?mode=bandpower&sample_rate_hz=2000&block_samples=100&electrode_off_at_s=1&electrode_off_for_s=0.5"
    with handctl.open_emg(url, world=world) as emg:
        x = np.concatenate([emg.read().samples_v[:, 0] for _ in range(40)])
    assert np.ptp(x[2100:2900]) == 0.0 and np.ptp(x[:1900]) > 0 and np.ptp(x[3100:]) > 0
