"""``sim://fsr`` delivers blocks: the same samples main's one-sample-per-read fake gave.

The reference, ``data/sim_fsr_main_per_sample.npz``, was recorded from the fake of commit
90cc152 (before blocks) read one sample at a time: world seed 3, ``seed=1``, 300 samples,
``set_excitation("SBe", 0.2)``, 300 samples, ``set_excitation("SBw", 0.3)``, 400 samples.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from handctl.errors import DeviceTimeoutError
from handctl.sim import SimWorld
from handctl.sim.fakes.fsr import SimFSRBand

REF = np.load(Path(__file__).parent / "data" / "sim_fsr_main_per_sample.npz")
LSB_V = 5.0 / 4095


def _blocks(block_samples: int) -> list:
    fsr = SimFSRBand(world=SimWorld(seed=3), seed=1, block_samples=block_samples)
    out: list = []
    with fsr:
        for n, cmd in ((300, ("SBe", 0.2)), (300, ("SBw", 0.3)), (400, None)):
            got = 0
            while got < n:
                out.append(fsr.read(timeout=1.0))
                got += out[-1].n_samples
            assert got == n
            if cmd:
                fsr.set_excitation(*cmd)
    return out


@pytest.mark.parametrize("block_samples", [1, 5, 10, 50, 100])
def test_concatenated_blocks_are_mains_per_sample_frames(block_samples: int) -> None:
    blocks = _blocks(block_samples)
    assert all(b.n_samples == block_samples for b in blocks)
    volts = np.vstack([b.voltage_v for b in blocks])
    np.testing.assert_array_equal(volts, REF["counts"] * LSB_V)
    # t + i / rate against t0 + k * period: equal up to rounding
    np.testing.assert_allclose(np.concatenate([b.sample_times() for b in blocks]), REF["timestamp"], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(np.vstack([np.broadcast_to(b.excitation_v, b.voltage_v.shape) for b in blocks]),
                                  REF["excitation_v"])


def test_a_late_reader_gets_every_sample_and_a_block_stops_at_a_vin_change() -> None:
    world = SimWorld(seed=3)
    fsr = SimFSRBand(world=world, seed=1, block_samples=10)
    with fsr:
        world.clock.advance(0.1005)  # 100 samples taken, unread
        fsr.set_excitation("SBe", 0.2)  # from sample 101 on
        world.clock.advance(0.0205)
        first, second = fsr.read(), fsr.read(timeout=0.0)
        assert (first.n_samples, first.timestamp) == (100, pytest.approx(0.001))
        assert np.all(first.excitation_v[:8] == 0.05)
        assert second.n_samples == 20 and second.timestamp == pytest.approx(0.101)
        assert np.all(second.excitation_v[:8] == 0.2) and np.all(second.excitation_v[8:] == 0.05)
        with pytest.raises(DeviceTimeoutError):
            fsr.read(timeout=0.005)  # the next block completes at 0.130 s


def test_block_size_is_reported() -> None:
    with SimFSRBand(block_samples=25) as fsr:
        assert fsr.info.extra["block_samples"] == 25
        assert fsr.read().voltage_v.shape == (25, 12)
