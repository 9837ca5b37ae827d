"""``VL6180XArray.poll()``: exactly ``read(timeout=0)`` with ``None`` for its timeout.

Two identical simulated buses run side by side under the same irregular host schedule,
with sensors losing power and coming back: one reader calls ``read(timeout=0)`` and
catches :class:`DeviceTimeoutError`, the other ``poll()``. The frames and every bus
transaction (the wire) must be the same.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.clock import SimClock
from handctl.drivers.vl6180x import VL6180XArray, VL6180XLayout
from handctl.errors import DeviceTimeoutError
from handctl.sim.i2c.bus import SimI2CBus
from handctl.sim.i2c.tca9548a import SimTCA9548A
from handctl.sim.vl6180x.model import SimVL6180X


def _rig(seed: int) -> tuple[VL6180XArray, SimI2CBus, SimClock, list[SimVL6180X]]:
    clock = SimClock()
    bus = SimI2CBus(400_000.0, clock=clock)
    mux = bus.attach_device(SimTCA9548A(0x70))
    chips = [SimVL6180X(clock, seed=seed * 10 + i, distance_mm=40.0 + 25 * i) for i in range(4)]
    for i, chip in enumerate(chips):
        mux.attach(i, chip)  # type: ignore[attr-defined]
    array = VL6180XArray(bus=bus, clock=clock, layout=VL6180XLayout.behind_muxes(4, (0x70,)), period_ms=20)
    return array, bus, clock, chips


def _reading(array: VL6180XArray) -> object:
    try:
        return array.read(timeout=0.0)
    except DeviceTimeoutError:
        return None


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 1000),
       steps=st.lists(st.tuples(st.sampled_from(["tick"] * 6 + ["off", "on"]), st.integers(0, 3),
                                st.sampled_from([0.0, 1e-10, 0.001, 0.005, 0.0199, 0.02, 0.045])),
                      min_size=10, max_size=80))
def test_poll_is_read_with_a_zero_timeout(seed: int, steps: list[tuple[str, int, float]]) -> None:
    rigs = [_rig(seed) for _ in range(2)]
    answers: list[list[object]] = [[], []]
    for array, *_ in rigs:
        array.open()
    for event, which, dt in steps:
        for k, (array, _, clock, chips) in enumerate(rigs):
            if event == "tick":
                answers[k].append(_reading(array) if k == 0 else array.poll())
            else:
                chips[which].set_power(event == "on")
            clock.advance(dt)
    for a, b in zip(*answers):
        assert (a is None) == (b is None)
        if a is not None:
            assert a.timestamp == b.timestamp  # type: ignore[attr-defined]
            np.testing.assert_array_equal(a.distance_mm, b.distance_mm)  # type: ignore[attr-defined]
            np.testing.assert_array_equal(a.status, b.status)  # type: ignore[attr-defined]
    assert rigs[0][1].log == rigs[1][1].log


def test_poll_is_none_before_the_next_frame_is_due_and_the_frame_after() -> None:
    array, bus, clock, _ = _rig(2)
    with array:
        clock.advance(0.005)
        before = len(bus.log)
        assert array.poll() is None and len(bus.log) == before  # not due: no transaction
        clock.advance(0.020)
        frame = array.poll()
        assert frame is not None and len(bus.log) > before
        np.testing.assert_allclose(frame.distance_mm, [40.0, 65.0, 90.0, 115.0], atol=12.0)
