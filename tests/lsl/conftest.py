"""Every LSL test runs on the fake pylsl: no packets leave the machine."""

from __future__ import annotations

import pytest

from handctl.clock import SimClock

from .fake_pylsl import FakeNetwork, install


@pytest.fixture
def net(monkeypatch: pytest.MonkeyPatch) -> FakeNetwork:
    return install(monkeypatch, FakeNetwork(SimClock(start=100.0)))
