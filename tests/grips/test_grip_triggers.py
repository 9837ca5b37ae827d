"""Grip triggers: the keyboard EMG simulator and the EMG envelope trigger."""

from __future__ import annotations

import io

import numpy as np
import pytest

import handctl
from handctl.clock import SimClock
from handctl.errors import ConfigError, DeviceTimeoutError
from handctl.sim import SimWorld
from handctl.triggers import EMGGripTrigger, GripCommand, KeyboardEMGSimulator
from handctl.types import DeviceInfo, EMGChunk


def test_keyboard_simulator_maps_s_to_close_and_a_to_open_in_time_order():
    clock = SimClock()
    keys = KeyboardEMGSimulator(clock, presses=[(2.0, "a"), (1.0, "s"), (1.5, "x")])
    assert keys.poll() == []
    clock.advance(1.2)
    (ev,) = keys.poll()
    assert (ev.timestamp, ev.command, ev.source) == (1.0, GripCommand.CLOSE, "key:s")
    keys.feed("S q")
    clock.advance(1.0)
    assert [e.command for e in keys.poll()] == [GripCommand.CLOSE, GripCommand.OPEN]
    assert keys.poll() == []


def test_keyboard_simulator_reads_a_stream_without_a_terminal():
    clock = SimClock()
    keys = KeyboardEMGSimulator.from_stream(io.StringIO("sas\n"), clock)
    keys._thread.join(timeout=5)
    assert [e.command.value for e in keys.poll()] == ["close", "open", "close"]
    keys.close()


class ScriptedEMG:
    """An EMGChannel delivering a prepared recording (input for the trigger under test)."""

    def __init__(self, samples: np.ndarray, rate: float = 1000.0, block: int = 50):
        self.samples, self.rate, self.block, self.k = samples, rate, block, 0
        self.info = DeviceInfo(interface="EMGChannel", backend="test://emg", model="scripted",
                               channels=tuple(f"emg{i}" for i in range(samples.shape[1])), sample_rate_hz=rate)

    def read(self, timeout=None):
        if self.k >= len(self.samples):
            raise DeviceTimeoutError("recording over")
        chunk = EMGChunk(self.k / self.rate, self.samples[self.k:self.k + self.block], self.rate)
        self.k += self.block
        return chunk


def _recording(bursts_per_site, seconds=8.0, rate=1000.0, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * rate)) / rate
    out = []
    for bursts in bursts_per_site:
        amp = np.full_like(t, 5e-6)
        for on, off in bursts:
            amp[(t >= on) & (t < off)] = 4e-4
        out.append(amp * rng.standard_normal(t.size))
    return np.stack(out, axis=1)


def test_two_sites_give_close_and_open():
    emg = ScriptedEMG(_recording([[(2.0, 2.6)], [(4.0, 4.6), (6.0, 6.5)]]))
    trig = EMGGripTrigger(emg, sites=(0, 1))
    rest = trig.calibrate(1.0)
    assert len(rest) == 2 and all(r < 2e-5 for r in rest)
    events = []
    while emg.k < len(emg.samples):
        events += trig.poll()
    assert trig.mode == "two_site"
    assert [(e.command.value, e.source) for e in events] == [("close", "emg0"), ("open", "emg1"), ("open", "emg1")]
    assert events[0].timestamp == pytest.approx(2.0, abs=0.1) and events[1].timestamp == pytest.approx(4.0, abs=0.1)


def test_one_site_toggles_on_the_simulated_subject():
    world = SimWorld(seed=1)
    with handctl.open_emg("sim://emg", world=world) as emg:
        trig = EMGGripTrigger(emg)
        trig.calibrate(0.8)
        events = []
        while world.now() < 12.0:
            events += trig.poll(timeout=0.1)
    onsets = [c.onset_s for c in world.subject.contractions_until(11.5)]
    assert [e.command for e in events] == [GripCommand.TOGGLE] * len(onsets) and len(onsets) == 3
    for e, onset in zip(events, onsets, strict=False):
        assert 0 <= e.timestamp - onset < 0.3


def test_bad_configuration_is_rejected():
    emg = ScriptedEMG(_recording([[]]))
    with pytest.raises(ConfigError):
        EMGGripTrigger(emg, sites=(0, 3))
    with pytest.raises(ConfigError):
        EMGGripTrigger(emg, on_factor=2, off_factor=3)
    with pytest.raises(RuntimeError, match="calibrate"):
        EMGGripTrigger(emg).poll()
