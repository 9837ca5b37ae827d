"""The EMG driver's packet decoding equals the straightforward one (``ingest_reference``)
bit for bit: chunks, stamps, electrode states, faults and every counter, on damaged wires,
through flat-line, saturated and normal episodes, read in ones and in piles."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.drivers.emg.codec import EMGLayout
from handctl.drivers.emg.driver import EMGSerial
from handctl.errors import DeviceTimeoutError
from handctl.sim import SimWorld
from handctl.sim.bridge.serial_port import WireFaults
from handctl.sim.emgbridge.emulator import make_emg_port

from .ingest_reference import ReferenceEMGSerial


class Episodes:
    """Electrode volts by sample index: a sine, a flat bias, a rail-hitting offset, in turns
    whose lengths (samples) are drawn."""

    def __init__(self, turns: list[tuple[str, int]], channels: int) -> None:
        self.turns, self.channels, self.k = turns, channels, 0

    def __call__(self, n: int) -> np.ndarray:
        out = np.empty((n, self.channels))
        period = sum(length for _, length in self.turns)
        for i in range(n):
            t = (self.k + i) % period
            kind = self.turns[-1][0]
            for turn, length in self.turns:
                if t < length:
                    kind = turn
                    break
                t -= length
            base = 40e-6 * np.sin(2 * np.pi * 0.045 * (self.k + i))
            v = {"sine": base, "flat": 0.3e-3, "rail": 20e-3 + base, "low_rail": -20e-3}[kind]
            out[i] = v * (1 + np.arange(self.channels))
        self.k += n
        return out


def _rig(cls: type, seed: int, faults: WireFaults, turns, channels: int, spp: int, adc_bits: int):
    world = SimWorld(seed=seed)
    layout = EMGLayout(channels=channels, adc_bits=adc_bits)
    port = make_emg_port(world, channels=channels, source=Episodes(turns, channels), faults=faults, seed=seed,
                         sample_rate_hz=1000.0, layout=layout)
    return cls(port=port, clock=world.clock, channels=channels, sample_rate_hz=1000.0, samples_per_packet=spp,
               flat_window_s=0.03, connect_timeout_s=5.0), world


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**16), corrupt=st.floats(0, 0.2), drop=st.floats(0, 0.1), dup=st.floats(0, 0.1),
       turns=st.lists(st.tuples(st.sampled_from(["sine", "flat", "rail", "low_rail"]), st.integers(5, 120)),
                      min_size=1, max_size=5),
       channels=st.integers(1, 3), spp=st.sampled_from([4, 16, 20]), adc_bits=st.sampled_from([12, 16]),
       schedule=st.lists(st.tuples(st.booleans(), st.sampled_from([0.0, 0.002, 0.005, 0.02, 0.2])),
                         min_size=5, max_size=60))
def test_decoding_is_the_reference(seed, corrupt, drop, dup, turns, channels, spp, adc_bits, schedule) -> None:
    rigs = [_rig(cls, seed, WireFaults(corrupt, drop, dup), turns, channels, spp, adc_bits)
            for cls in (ReferenceEMGSerial, EMGSerial)]
    got: list[list] = [[], []]
    for emg, _ in rigs:
        emg.open()
    try:
        for use_poll, dt in schedule:
            for k, (emg, world) in enumerate(rigs):
                if use_poll:
                    got[k].append(emg.poll())
                else:
                    try:
                        got[k].append(emg.read(timeout=0.05))
                    except DeviceTimeoutError:
                        got[k].append(None)
                world.advance(dt)
        assert len(got[0]) == len(got[1])
        for a, b in zip(*got):
            assert (a is None) == (b is None)
            if a is not None:
                assert a.timestamp == b.timestamp and a.sample_rate_hz == b.sample_rate_hz
                assert a.samples_v.dtype == b.samples_v.dtype and np.array_equal(a.samples_v, b.samples_v)
        ref, new = rigs[0][0], rigs[1][0]
        assert ref.electrode_status() == new.electrode_status()
        assert ref.take_faults() == new.take_faults()
        assert ref.link_stats() == new.link_stats()
        assert ref._flat_run == new._flat_run
    finally:
        for emg, _ in rigs:
            emg.close()
