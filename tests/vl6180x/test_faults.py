"""Fault injection: a flaky bus and a device answering garbage never stop the frame loop."""

from __future__ import annotations

import errno

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from handctl.cli.experiments.vl6180x_wire import build_sim_array
from handctl.clock import SimClock
from handctl.drivers.vl6180x import VL6180XArray, VL6180XLayout
from handctl.drivers.vl6180x.layout import SensorSlot
from handctl.sim.i2c import SimI2CBus
from handctl.sim.vl6180x.model import SimVL6180X


class FlakyBus:
    """Wraps a bus; every transaction fails with EIO with probability ``p`` (seeded)."""

    def __init__(self, bus, p, seed):
        self.bus, self.p = bus, p
        self.rng = np.random.default_rng(seed)
        self.failures = 0

    def _maybe_fail(self):
        if self.rng.random() < self.p:
            self.failures += 1
            raise OSError(errno.EIO, "I/O error")

    def write(self, address, data):
        self._maybe_fail()
        self.bus.write(address, data)

    def write_read(self, address, data, n):
        self._maybe_fail()
        return self.bus.write_read(address, data, n)


def test_flaky_bus_sensors_recover_and_frames_keep_coming():
    array, bus, models, clock = build_sim_array(8, seed=2)
    array.open()
    flaky = FlakyBus(bus, 0.02, seed=1)
    for slot in array._slots:  # from now on every access may fail
        slot.driver.bus = flaky
    array.selector.bus = flaky
    valid = [int(array.read().valid.sum()) for _ in range(150)]
    flaky.p = 0.0
    for _ in range(80):
        last = array.read()
    array.close()
    assert flaky.failures > 10
    assert np.mean(valid) > 6.0  # most sensors valid in most frames despite the errors
    assert last.valid.all()
    assert np.abs(last.distance_mm - [m.distance_mm for m in models]).max() < 5


class Garbage:
    """A device at a sensor's address that answers reads with arbitrary bytes."""

    def __init__(self, data):
        self.data = data or b"\x00"
        self.i = 0

    def read(self, register, n):
        out = bytes(self.data[(self.i + k) % len(self.data)] for k in range(n))
        self.i += n
        return out

    def write(self, register, data):
        pass


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(min_size=1, max_size=64))
def test_a_device_answering_garbage_never_crashes_the_loop(data):
    clock = SimClock()
    bus = SimI2CBus(clock=clock)
    good = bus.attach(SimVL6180X(clock, distance_mm=70.0), 0x29)
    bus.attach(Garbage(data), 0x2A)
    layout = VL6180XLayout(sensors=[SensorSlot(name="good", address=0x29), SensorSlot(name="odd", address=0x2A)])
    with VL6180XArray(bus=bus, clock=clock, layout=layout) as arr:
        for _ in range(4):
            f = arr.read()
    assert f.valid[0] and abs(f.distance_mm[0] - good.distance_mm) < 5
    assert len(f) == 2  # whatever the odd one said, it is a status, not an exception
