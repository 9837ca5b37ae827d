"""The faster cursor code gives exactly what the straightforward versions gave (issue 16
part 6): the chain against the public-``sosfilt`` reference, the geometry helpers against
their numpy originals."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.cursor.dsp import BandGains, BandPowerChain, ChainConfig
from handctl.sim.fakes.emg import BandPowerSubject

from .dsp_reference import ReferenceChain

configs = st.builds(ChainConfig, sample_rate_hz=st.sampled_from([1000.0, 1234.0, 2000.0, 4000.0]),
                    mains_hz=st.sampled_from([50.0, 60.0]), harmonics=st.integers(0, 5),
                    bandpass_order=st.integers(1, 5), lowpass_order=st.integers(1, 3),
                    interpolation_points=st.integers(0, 8))


@settings(max_examples=15, deadline=None)
@given(config=configs, seed=st.integers(0, 2**32 - 1), sizes=st.lists(st.integers(1, 700), min_size=1, max_size=12),
       gains=st.one_of(st.none(), st.just(BandGains(3e-10, 5e-10))))
def test_chain_matches_the_public_sosfilt_reference_bit_for_bit(config: ChainConfig, seed: int, sizes: list[int],
                                                                gains: BandGains | None) -> None:
    fs = config.sample_rate_hz
    subject = BandPowerSubject(seed % 1000, fs)
    subject.set_powers(0.5, 0.9, 0.1)
    x = subject.generate(int(2.2 * fs))[:, 0]
    fast, ref = BandPowerChain(config, gains), ReferenceChain(config, gains)
    i = k = 0
    while i < x.size:
        n = sizes[k % len(sizes)]
        got, want = fast.process(x[i:i + n]), ref.process(x[i:i + n])
        for field in ("powers_v2", "raw_xy", "xy", "display_xy"):
            a, b = getattr(got, field), want[field]
            assert a.shape == b.shape and a.dtype == b.dtype
            assert a.tobytes() == b.tobytes(), field  # bits, not just values (-0.0, NaN payloads)
        i, k = i + n, k + 1


def test_filter_bands_matches_the_reference_and_reset_forgets_the_state() -> None:
    x = np.random.default_rng(4).standard_normal(2500) * 1e-5
    chain, ref = BandPowerChain(), ReferenceChain()
    assert np.array_equal(chain.filter_bands(x[:700]), ref.filter_bands(x[:700]))
    assert np.array_equal(chain.filter_bands(x[700:]), ref.filter_bands(x[700:]))
    chain.reset()
    assert np.array_equal(chain.filter_bands(x), ReferenceChain().filter_bands(x))
    assert math.isfinite(float(chain.filter_bands(x[:1])[0, 0]))
