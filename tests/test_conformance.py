"""Every built-in backend passes the conformance kit.

Backends that need an emulator or a bus build it inside their factory; each factory
returns a fresh, unopened device for a seed.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable
from typing import Any

import pytest

import handctl
from handctl.clock import SimClock
from handctl.sim import SimWorld
from handctl.testing import check_backend


def _sim(url: str) -> Callable[[int], Any]:
    return lambda seed: handctl.open(url, world=SimWorld(seed=seed), do_not_open=True)


def _robolimb_can(seed: int) -> Any:
    from handctl.clock import SimClock
    from handctl.sim.robolimb.bus import RoboLimbEmulator

    clock = SimClock()
    emulator = RoboLimbEmulator(clock, seed=seed).start()
    device = handctl.open(f"robolimb+can://virtual/{emulator.channel}", clock=clock, do_not_open=True)
    weakref.finalize(device, emulator.stop)  # the emulator lives as long as the device under test
    return device


FACTORIES: dict[str, Callable[[int], Any]] = {
    "sim://hand": _sim("sim://hand"),
    "sim://robolimb": _sim("sim://robolimb"),
    "robolimb+can": _robolimb_can,
    "sim://emg": _sim("sim://emg?channels=2"),
    "sim://fsr": _sim("sim://fsr"),
    "sim://proximity": _sim("sim://proximity"),
    "sim://pose": _sim("sim://pose"),
    "sim://camera": _sim("sim://camera?width=64&height=48"),
}
#: backends that run on threads (real bus drivers on emulators) and cannot be bit-identical
NOT_DETERMINISTIC: set[str] = set()
#: backends whose factory needs per-test setup (a fake library in sys.modules): name -> setup returning the factory
SETUP: dict[str, Callable[[pytest.MonkeyPatch], Callable[[int], Any]]] = {}


def _lsl(monkeypatch: pytest.MonkeyPatch) -> Callable[[int], Any]:
    from lsl.fake_pylsl import FakeNetwork, install  # tests/lsl: a fake pylsl, no network traffic

    net = install(monkeypatch, FakeNetwork(SimClock()))
    net.add_sender("MyoEMG", source_id="myo-1234")
    return lambda seed: handctl.open("lsl://MyoEMG?source_id=myo-1234&channels=2", clock=net.clock, do_not_open=True)


SETUP["lsl"] = _lsl
NOT_DETERMINISTIC.add("lsl")  # stands for a real network driver


@pytest.mark.parametrize("name", sorted([*FACTORIES, *SETUP]))
def test_backend_conforms(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    make = SETUP[name](monkeypatch) if name in SETUP else FACTORIES[name]
    report = check_backend(make, deterministic=name not in NOT_DETERMINISTIC)
    assert not report.skipped or name in NOT_DETERMINISTIC


def test_every_builtin_interface_has_a_fake() -> None:
    interfaces = {spec.interface for spec in handctl.backends() if spec.key.startswith("sim://")}
    assert interfaces >= {"Hand", "ProximityArray", "PoseTracker", "EMGChannel", "FSRBand", "Camera"}


def test_every_builtin_sim_backend_is_checked() -> None:
    sim_keys = {spec.key for spec in handctl.backends() if spec.key.startswith("sim://")}
    assert sim_keys <= set(FACTORIES), f"add these to FACTORIES: {sorted(sim_keys - set(FACTORIES))}"
