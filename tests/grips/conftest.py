from __future__ import annotations

import pytest

import handctl
from handctl.sim import SimWorld


@pytest.fixture
def world():
    return SimWorld(seed=7)


@pytest.fixture
def hand(world):
    with handctl.open_hand("sim://hand", world=world) as h:
        h.enable()
        yield h
