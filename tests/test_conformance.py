"""Every built-in backend passes the conformance kit.

Backends that need an emulator or a bus build it inside their factory; each factory
returns a fresh, unopened device for a seed.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

import handctl
from handctl.sim import SimWorld
from handctl.testing import check_backend


def _sim(url: str) -> Callable[[int], Any]:
    return lambda seed: handctl.open(url, world=SimWorld(seed=seed), do_not_open=True)


FACTORIES: dict[str, Callable[[int], Any]] = {
    "sim://hand": _sim("sim://hand"),
    "sim://emg": _sim("sim://emg?channels=2"),
    "sim://fsr": _sim("sim://fsr"),
    "sim://proximity": _sim("sim://proximity"),
    "sim://pose": _sim("sim://pose"),
    "sim://pose?model=t265": _sim("sim://pose?model=t265"),
    "sim://allegro": _sim("sim://allegro"),
    "sim://proximity?model=scene": _sim("sim://proximity?model=scene"),
    "sim://camera": _sim("sim://camera?width=64&height=48"),
}
#: backends that run on threads (real bus drivers on emulators) and cannot be bit-identical
NOT_DETERMINISTIC: set[str] = set()


@pytest.mark.parametrize("name", sorted(FACTORIES))
def test_backend_conforms(name: str) -> None:
    report = check_backend(FACTORIES[name], deterministic=name not in NOT_DETERMINISTIC)
    assert not report.skipped or name in NOT_DETERMINISTIC


def test_every_builtin_interface_has_a_fake() -> None:
    interfaces = {spec.interface for spec in handctl.backends() if spec.key.startswith("sim://")}
    assert interfaces >= {"Hand", "ProximityArray", "PoseTracker", "EMGChannel", "FSRBand", "Camera"}


def test_every_builtin_sim_backend_is_checked() -> None:
    sim_keys = {spec.key for spec in handctl.backends() if spec.key.startswith("sim://")}
    assert sim_keys <= set(FACTORIES), f"add these to FACTORIES: {sorted(sim_keys - set(FACTORIES))}"
