"""The FSR band driver's sample decoding equals the one before (``ingest_reference``) bit for
bit: blocks, stamps, Vin per sample, samples dropped for a slow reader and bad payloads, on
damaged wires (lost samples cut blocks), through Vin changes, read in blocks of any size."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.drivers.fsrband.driver import FSRBandSerial
from handctl.errors import DeviceTimeoutError
from handctl.sim import SimWorld
from handctl.sim.bridge.serial_port import WireFaults
from handctl.sim.fsrband.emulator import make_fsrband_port

from .ingest_reference import ReferenceFSRBandSerial


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 2**16), corrupt=st.floats(0, 0.1), drop=st.floats(0, 0.1), dup=st.floats(0, 0.1),
       block=st.sampled_from([1, 7, 50]), queue_s=st.sampled_from([0.03, 10.0]),
       steps=st.lists(st.tuples(st.sampled_from(["read", "read", "read", "vin", "wait"]),
                                st.sampled_from([0.0, 0.001, 0.01, 0.05, 0.12])), min_size=5, max_size=40))
def test_decoding_is_the_reference(seed, corrupt, drop, dup, block, queue_s, steps) -> None:
    rigs = []
    for cls in (ReferenceFSRBandSerial, FSRBandSerial):
        world = SimWorld(seed=seed)
        port = make_fsrband_port(world, faults=WireFaults(corrupt, drop, dup), seed=seed)
        rigs.append((cls(port=port, clock=world.clock, sample_rate_hz=1000.0, block_samples=block, queue_s=queue_s,
                         connect_timeout_s=5.0), world))
    got: list[list] = [[], []]
    for bands, _ in rigs:
        bands.open()
    try:
        # a Vin change inside what one read collects, then whatever was drawn
        for k, (event, dt) in enumerate([("read", 0.01), ("vin", 0.0), ("read", 0.05), ("read", 0.05), *steps]):
            for r, (bands, world) in enumerate(rigs):
                if event == "read":
                    try:
                        got[r].append(bands.read(timeout=dt))
                    except DeviceTimeoutError:
                        got[r].append(None)
                elif event == "vin":  # with samples waiting on both sides of the change
                    world.advance(0.02)
                    try:
                        bands.set_excitation("SBe" if k % 2 else "SBw", 0.1 + 0.05 * (k % 5))
                        got[r].append("vin")
                    except DeviceTimeoutError:
                        got[r].append("vin lost")
                    world.advance(0.02)
                else:
                    world.advance(dt)
        assert len(got[0]) == len(got[1])
        for a, b in zip(*got):
            if a is None or isinstance(a, str):
                assert a == b
                continue
            assert a.timestamp == b.timestamp and a.sample_rate_hz == b.sample_rate_hz
            assert np.array_equal(a.voltage_v, b.voltage_v) and np.array_equal(a.excitation_v, b.excitation_v)
        assert rigs[0][0].link_stats() == rigs[1][0].link_stats()
    finally:
        for bands, _ in rigs:
            bands.close()
