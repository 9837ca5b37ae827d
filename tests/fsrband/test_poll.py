"""``poll()`` on the FSR band (the base class's path: ``read(timeout=0)``, timeout caught),
compared with ``read(timeout=0)`` on an identical damaged wire under one host schedule."""

from __future__ import annotations

import numpy as np

from handctl.drivers.fsrband.driver import FSRBandSerial
from handctl.errors import DeviceTimeoutError
from handctl.sim import SimWorld
from handctl.sim.bridge.serial_port import WireFaults
from handctl.sim.fsrband.emulator import make_fsrband_port


def test_poll_is_read_with_a_zero_timeout_on_a_damaged_wire() -> None:
    rigs = []
    for _ in range(2):
        world = SimWorld(seed=11)
        port = make_fsrband_port(world, faults=WireFaults(0.05, 0.05, 0.05), seed=11)
        rigs.append((FSRBandSerial(port=port, clock=world.clock, sample_rate_hz=1000.0), world))
    steps = np.random.default_rng(4).choice([0.0, 0.0004, 0.002, 0.01], size=300)
    got: list[list[object]] = [[], []]
    for bands, _ in rigs:
        bands.open()
    try:
        for dt in steps:
            for k, (bands, world) in enumerate(rigs):
                if k == 0:
                    try:
                        got[k].append(bands.read(timeout=0.0))
                    except DeviceTimeoutError:
                        got[k].append(None)
                else:
                    got[k].append(bands.poll())
                world.advance(float(dt))
        assert [f is None for f in got[0]] == [f is None for f in got[1]]
        assert any(f is None for f in got[1]) and any(f is not None for f in got[1])
        for a, b in zip(*got):
            if a is not None:
                assert a.timestamp == b.timestamp and np.array_equal(a.voltage_v, b.voltage_v)  # type: ignore[attr-defined]
        assert rigs[0][0].link_stats() == rigs[1][0].link_stats()
    finally:
        for bands, _ in rigs:
            bands.close()
