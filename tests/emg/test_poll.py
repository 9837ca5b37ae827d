"""``poll()``: exactly ``read(timeout=0)`` with ``None`` for its timeout, on a damaged,
unplugged and rebooting EMG bridge.

Two identical worlds (same seed, same wire faults, same host schedule) run side by side:
one reader calls ``read(timeout=0)`` and catches :class:`DeviceTimeoutError`, the other
calls ``poll()``. Every answer, every counter, every fault and every byte the host wrote
must be the same.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.drivers.emg.driver import EMGSerial
from handctl.errors import DeviceTimeoutError
from handctl.sim import SimWorld
from handctl.sim.bridge.serial_port import WireFaults
from handctl.sim.emgbridge.emulator import make_emg_port

_EVENTS = st.sampled_from(["tick", "tick", "tick", "tick", "idle", "unplug", "replug", "reboot", "stall", "resume"])


def _rig(seed: int, faults: WireFaults) -> tuple[EMGSerial, object, SimWorld]:
    world = SimWorld(seed=seed)
    port = make_emg_port(world, channels=2, faults=faults, seed=seed)
    return EMGSerial(port=port, clock=world.clock, channels=2, sample_rate_hz=1000.0), port, world


def _reading(emg: EMGSerial) -> object:
    try:
        return emg.read(timeout=0.0)
    except DeviceTimeoutError:
        return None


def _same(a: object, b: object) -> bool:
    if a is None or b is None:
        return a is b
    return (a.timestamp == b.timestamp and a.sample_rate_hz == b.sample_rate_hz  # type: ignore[attr-defined]
            and np.array_equal(a.samples_v, b.samples_v))  # type: ignore[attr-defined]


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 2**16), corrupt=st.floats(0, 0.3), drop=st.floats(0, 0.2), dup=st.floats(0, 0.2),
       steps=st.lists(st.tuples(_EVENTS, st.sampled_from([0.0, 0.0005, 0.003, 0.005, 0.016, 0.05])), min_size=20,
                      max_size=120))
def test_poll_is_read_with_a_zero_timeout(seed: int, corrupt: float, drop: float, dup: float,
                                          steps: list[tuple[str, float]]) -> None:
    rigs = [_rig(seed, WireFaults(corrupt, drop, dup)) for _ in range(2)]
    answers: list[list[object]] = [[], []]
    for emg, _, _ in rigs:
        emg.open()
    try:
        for event, dt in steps:
            for k, (emg, port, world) in enumerate(rigs):
                if event == "unplug":
                    port.unplug()  # type: ignore[attr-defined]
                elif event == "replug":
                    port.replug()  # type: ignore[attr-defined]
                elif event == "reboot":
                    port.firmware.boot(world.clock.now())  # type: ignore[attr-defined]
                elif event in ("stall", "resume"):
                    port.firmware.stall(event == "stall", world.clock.now())  # type: ignore[attr-defined]
                elif event == "tick":
                    answers[k].append(_reading(emg) if k == 0 else emg.poll())
                world.advance(dt)
        for a, b in zip(*answers):
            assert _same(a, b)
        assert rigs[0][0].link_stats() == rigs[1][0].link_stats()
        assert rigs[0][0].take_faults() == rigs[1][0].take_faults()
        assert rigs[0][1].host_written == rigs[1][1].host_written  # type: ignore[attr-defined]
    finally:
        for emg, _, _ in rigs:
            emg.close()


def test_poll_returns_none_when_nothing_has_arrived_and_the_chunk_once_it_has() -> None:
    emg, _, world = _rig(5, WireFaults())
    with emg:
        while emg.poll() is not None:  # drain what queued while opening
            pass
        assert emg.poll() is None
        world.advance(0.016)  # one packet: 16 samples at 1 kHz
        chunk = emg.poll()
        assert chunk is not None and chunk.n_samples == 16
