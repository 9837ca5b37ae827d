"""The FSR band and EMG drivers decode a read's worth of sample frames as one run
(``FrameDecoder(run_types=...)``); with runs switched off they decode frame by frame, the
path of the reference framing. On the same emulated wire, damaged (corrupt, dropped and
duplicated bytes) and read at the same times, both must deliver the same blocks, bit for
bit, with the same link counters and faults."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.drivers.emg.driver import EMGSerial
from handctl.drivers.fsrband.driver import FSRBandSerial
from handctl.errors import DeviceTimeoutError
from handctl.sim import SimWorld
from handctl.sim.bridge.serial_port import WireFaults
from handctl.sim.emgbridge.emulator import make_emg_port
from handctl.sim.fsrband.emulator import make_fsrband_port


def _session(kind: str, seed: int, faults: WireFaults, pauses: list[float], runs: bool) -> tuple[list[object], dict]:
    world = SimWorld(seed=seed)
    if kind == "fsr":
        dev: FSRBandSerial | EMGSerial = FSRBandSerial(port=make_fsrband_port(world, faults=faults, seed=seed),
                                                      clock=world.clock, sample_rate_hz=1000)
    else:
        dev = EMGSerial(port=make_emg_port(world, faults=faults, seed=seed), clock=world.clock)
    if not runs:
        dev.link.decoder.run_types = frozenset()
    out: list[object] = []
    with dev:
        for pause in pauses:
            world.clock.sleep(pause)  # a slow reader: frames pile up in the port
            try:
                f = dev.read(timeout=0.0)
            except DeviceTimeoutError:
                continue
            out.append((f.timestamp, (f.voltage_v if kind == "fsr" else f.samples_v).tobytes(), f.sample_rate_hz,
                        getattr(f, "excitation_v", np.zeros(0)).tobytes()))
        stats = {**dev.link_stats(), "faults": [(x.kind, x.timestamp, x.detail) for x in dev.take_faults()]}
    return out, stats


@settings(max_examples=8, deadline=None)
@given(kind=st.sampled_from(["fsr", "emg"]), seed=st.integers(0, 2**16),
       corrupt=st.sampled_from([0.0, 0.01, 0.1]), drop=st.sampled_from([0.0, 0.01, 0.1]),
       dup=st.sampled_from([0.0, 0.05]),
       pauses=st.lists(st.sampled_from([0.001, 0.004, 0.02, 0.05, 0.2]), min_size=5, max_size=25))
def test_runs_deliver_what_frame_by_frame_decoding_delivers(kind: str, seed: int, corrupt: float, drop: float,
                                                             dup: float, pauses: list[float]) -> None:
    faults = WireFaults(corrupt, drop, dup)
    with_runs = _session(kind, seed, faults, pauses, runs=True)
    without = _session(kind, seed, faults, pauses, runs=False)
    assert with_runs == without


def test_a_slow_reader_gets_runs() -> None:
    """The run path is taken: 50 ms of a 1 kHz band arrive as one run, not 50 frames."""
    world = SimWorld(seed=0)
    bands = FSRBandSerial(port=make_fsrband_port(world, seed=0), clock=world.clock, sample_rate_hz=1000)
    with bands:
        world.clock.sleep(0.05)
        items = bands.link.receive(0.0)
    assert any(len(getattr(f, "seq", ())) >= 40 for f, _ in items)
