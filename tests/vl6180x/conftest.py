from __future__ import annotations

import pytest

from handctl.clock import SimClock
from handctl.sim.i2c import SimI2CBus
from handctl.sim.vl6180x.model import SimVL6180X


@pytest.fixture
def clock() -> SimClock:
    return SimClock()


@pytest.fixture
def bus(clock: SimClock) -> SimI2CBus:
    return SimI2CBus(400_000, clock=clock)


@pytest.fixture
def model(clock: SimClock, bus: SimI2CBus) -> SimVL6180X:
    return bus.attach(SimVL6180X(clock, seed=1, distance_mm=100.0))  # type: ignore[return-value]
