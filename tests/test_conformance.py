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
    from handctl.sim.robolimb.bus import RoboLimbEmulator

    clock = SimClock()
    emulator = RoboLimbEmulator(clock, seed=seed).start()
    device = handctl.open(f"robolimb+can://virtual/{emulator.channel}", clock=clock, do_not_open=True)
    weakref.finalize(device, emulator.stop)  # the emulator lives as long as the device under test
    return device


def _fsrband_on_emulator(seed: int) -> Any:
    from handctl.drivers.fsrband.driver import FSRBandSerial
    from handctl.sim.fsrband.emulator import make_fsrband_port

    world = SimWorld(seed=seed)
    return FSRBandSerial(port=make_fsrband_port(world, seed=seed), clock=world.clock)


def _semglove_on_emulator(seed: int) -> Any:
    from handctl.drivers.semglove.driver import SEMGloveSerial
    from handctl.sim.semglove.emulator import make_semglove_port

    world = SimWorld(seed=seed)
    return SEMGloveSerial(port=make_semglove_port(world, seed=seed), clock=world.clock)


def _emg_on_emulator(seed: int) -> Any:
    from handctl.drivers.emg.driver import EMGSerial
    from handctl.sim.emgbridge.emulator import make_emg_port

    world = SimWorld(seed=seed)
    return EMGSerial(port=make_emg_port(world, seed=seed), clock=world.clock)


def _vl6180x_array(mux: bool) -> Callable[[int], Any]:
    """The real VL6180X driver on SimI2CBus + register models (CE pins, or TCA9548As)."""
    from handctl.cli.experiments.vl6180x_wire import build_sim_array

    return lambda seed: build_sim_array(16, seed=seed, mux=mux)[0]


FACTORIES: dict[str, Callable[[int], Any]] = {
    "sim://hand": _sim("sim://hand"),
    "sim://robolimb": _sim("sim://robolimb"),
    "robolimb+can": _robolimb_can,
    "sim://emg": _sim("sim://emg?channels=2"),
    "sim://fsr": _sim("sim://fsr"),
    "sim://hand/glove": _sim("sim://hand/glove"),
    "sim://proximity": _sim("sim://proximity"),
    "sim://pose": _sim("sim://pose"),
    "sim://pose?model=t265": _sim("sim://pose?model=t265"),
    "sim://hand/allegro": _sim("sim://hand/allegro?max_velocity_rad_s=1"),  # slow enough that the watchdog trips mid-motion
    "sim://proximity?model=scene": _sim("sim://proximity?model=scene"),
    "sim://camera": _sim("sim://camera?width=64&height=48"),
    "sim://fsrband": _sim("sim://fsrband"),
    "sim://semglove": _sim("sim://semglove"),
    "fsrband+serial": lambda seed: _fsrband_on_emulator(seed),
    "semglove+serial": lambda seed: _semglove_on_emulator(seed),
    "sim://emgbridge": _sim("sim://emgbridge"),
    "emg+serial": lambda seed: _emg_on_emulator(seed),
    "sim://emg?mode=bandpower": _sim("sim://emg?mode=bandpower&sample_rate_hz=2000"),
    "vl6180x+i2c (CE pins)": _vl6180x_array(mux=False),
    "vl6180x+i2c (mux)": _vl6180x_array(mux=True),
    "sim://vl6180x": _sim("sim://vl6180x"),
    "sim://vl6180x?wiring=mux&irq=true": _sim("sim://vl6180x?wiring=mux&irq=true"),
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


def _opencv(monkeypatch: pytest.MonkeyPatch) -> Callable[[int], Any]:
    """opencv:// on a real (tiny) video file written with OpenCV itself."""
    import tempfile

    cv2 = pytest.importorskip("cv2")
    import numpy as np

    path = tempfile.mkdtemp(prefix="handctl-opencv-") + "/clip.avi"
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), 10, (32, 24))
    for i in range(40):
        writer.write(np.full((24, 32, 3), 4 * i, np.uint8))
    writer.release()
    return lambda seed: handctl.open(f"opencv://{path}", clock=SimClock(), do_not_open=True)


SETUP["opencv"] = _opencv
NOT_DETERMINISTIC.add("lsl")  # stands for a real network driver


def _lsl_mirror(device_url: str, scheme: str) -> Callable[[pytest.MonkeyPatch], Callable[[int], Any]]:
    """A mirror inlet on the real liblsl (confined to this machine), fed by an Outlet that a
    background thread publishes a simulated device through for up to 30 s."""

    def setup(monkeypatch: pytest.MonkeyPatch) -> Callable[[int], Any]:
        import importlib.util
        import os
        import sys
        import threading
        import uuid

        if importlib.util.find_spec("pylsl") is None:
            pytest.skip("pylsl is not installed (pip install 'handctl[lsl]')")
        if "LSLAPICFG" not in os.environ:  # tests/lsl/conftest.py sets it when that directory is collected
            if "pylsl" in sys.modules:
                pytest.skip("pylsl loaded without a machine-only LSL configuration; not risking LAN traffic")
            from handctl.drivers.lsl.config import confine_to_machine

            confine_to_machine(session=f"handctl-conformance-{os.getpid()}")
        from handctl.drivers.lsl import Outlet
        from handctl.drivers.lsl.publish import publish

        name = f"conformance-{uuid.uuid4().hex[:8]}"
        device = handctl.open(device_url, world=SimWorld(seed=0))
        outlet = Outlet(device, name=name)
        outlet.open()
        thread = threading.Thread(target=publish, args=(device, outlet), kwargs={"seconds": 30.0}, daemon=True)
        thread.start()
        return lambda seed: handctl.open(f"{scheme}://{name}?source_id={outlet.source_id}", do_not_open=True)

    return setup


# (lsl+fsr and lsl+hand learn their channels, limits and digits from the stream at open(), which
# the kit's checks of the unopened device's info cannot see; tests/lsl covers them)
for _key, _url in (("lsl+proximity", "sim://proximity"), ("lsl+pose", "sim://pose")):
    SETUP[_key] = _lsl_mirror(_url, _key)
    NOT_DETERMINISTIC.add(_key)  # a network stream: frames depend on when the inlet subscribed


FACTORIES["sim://arm"] = _sim("sim://arm")


def _lsl_arm(monkeypatch: pytest.MonkeyPatch) -> Callable[[int], Any]:
    """lsl-arm:// on a recording stand-in for pylsl's outlet; the real liblsl run is in tests/teleop."""
    from teleop.fake_outlet import install

    install(monkeypatch)
    return lambda seed: handctl.open("lsl-arm://ArmTargets?source_id=arm-1", clock=SimClock(), do_not_open=True)


SETUP["lsl-arm"] = _lsl_arm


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
