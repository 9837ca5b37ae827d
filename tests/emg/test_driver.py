"""The real emg+serial driver end to end against the emulated EMG bridge on a pyserial port."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import handctl
from handctl.drivers.emg.codec import EMGLayout, EMGProtocol
from handctl.drivers.emg.driver import EMGSerial
from handctl.errors import ConfigError, DeviceError, DeviceTimeoutError
from handctl.sim import SimWorld
from handctl.sim.bridge.serial_port import EmulatedSerial, WireFaults
from handctl.sim.emgbridge.emulator import make_emg_port
from handctl.types import FaultKind

LSB_V = 2.5 / 32768 / 300  # docs/backends/emg.md: 16-bit ADC over +-2.5 V behind a x300 pre-amplifier
PROTO = EMGProtocol()


class Sine:
    """A known electrode signal: sample k is amp * sin(2 pi f k / fs) (+ offset)."""

    def __init__(self, f: float = 90.0, amp: float = 50e-6, fs: float = 2000.0, channels: int = 1) -> None:
        self.f, self.amp, self.fs, self.channels, self.k = f, amp, fs, channels, 0
        self.offset = 0.0

    def __call__(self, n: int) -> np.ndarray:
        k = self.k + np.arange(n)
        self.k += n
        v = self.amp * np.sin(2 * np.pi * self.f * k / self.fs) + self.offset
        return np.repeat(v[:, None], self.channels, axis=1) * (1 + np.arange(self.channels))[None, :]


def _emg(source=None, faults=None, channels: int = 1, **driver_kw) -> tuple[EMGSerial, EmulatedSerial, SimWorld]:
    world = SimWorld(seed=3)
    port = make_emg_port(world, channels=channels, source=source, faults=faults, seed=3)
    return EMGSerial(port=port, clock=world.clock, channels=channels, **driver_kw), port, world


def test_volts_are_the_source_quantised_by_the_documented_lsb() -> None:
    src = Sine(channels=2)
    emg, _, _ = _emg(src, channels=2)
    with emg:
        assert emg.info.extra["volts_per_count"] == pytest.approx(LSB_V)
        assert emg.info.extra["gain"] == 300.0 and emg.info.units == "V"
        chunks = [emg.read(timeout=1) for _ in range(20)]
    x = np.concatenate([c.samples_v for c in chunks])
    k = np.arange(x.shape[0])
    want = 50e-6 * np.sin(2 * np.pi * 90.0 * k / 2000.0)
    assert np.all(np.abs(x[:, 0] - want) <= LSB_V / 2 + 1e-15)
    assert np.all(np.abs(x[:, 1] - 2 * want) <= LSB_V / 2 + 1e-15)
    assert all(c.n_samples == 16 and c.sample_rate_hz == 2000.0 for c in chunks)


def test_chunks_are_stamped_with_their_first_sample_on_the_device_timeline() -> None:
    emg, _, world = _emg(Sine())
    with emg:
        world.advance(0.1)  # the reader falls behind: packets queue in the port
        stamps = [emg.read(timeout=1).timestamp for _ in range(40)]
    steps = np.diff(stamps)
    # the tick mapper keeps the smallest host-minus-device offset seen: once the backlog is
    # read, one step may shrink (the offset tightens), never grow; then packets are 8 ms apart
    assert np.all((steps > 0) & (steps <= 16 / 2000.0 + 2e-6))
    assert steps[-20:] == pytest.approx(np.full(20, 16 / 2000.0), abs=2e-6)


def test_pga_gain_and_rate_are_configured_on_the_bridge() -> None:
    emg, port, _ = _emg(Sine(fs=4000.0), sample_rate_hz=4000.0, samples_per_packet=32, pga_gain=4)
    with emg:
        c = emg.read(timeout=1)
        fw = port.firmware
        assert (fw.sample_period_us, fw.samples_per_packet, fw.pga_gain) == (250, 32, 4)
        assert c.n_samples == 32 and emg.info.extra["volts_per_count"] == pytest.approx(LSB_V / 4)
        assert np.abs(c.samples_v[:, 0] - 50e-6 * np.sin(2 * np.pi * 90 * np.arange(32) / 4000)).max() <= LSB_V / 8 + 1e-15


@pytest.mark.parametrize("options", [{"sample_rate_hz": 3000.0}, {"samples_per_packet": 100, "channels": 2},
                                     {"sample_rate_hz": 4000.0, "samples_per_packet": 1, "baud": 115200}])
def test_impossible_configurations_are_refused_before_any_io(options: dict) -> None:
    with pytest.raises(ConfigError):
        EMGSerial(port=make_emg_port(SimWorld(0)), **options)


def test_layout_mismatch_is_refused() -> None:
    world = SimWorld(seed=0)
    port = make_emg_port(world, channels=2)
    with pytest.raises(DeviceError, match="2 channels"):
        EMGSerial(port=port, clock=world.clock, channels=1).open()
    assert not port.is_open  # a refused bridge's port is released, not left open
    port = make_emg_port(world, layout=EMGLayout(pga_gains=(1, 2)))
    with pytest.raises(DeviceError, match="PGA"):
        EMGSerial(port=port, clock=world.clock, pga_gain=8).open()
    assert not port.is_open


def test_corrupt_dropped_and_duplicated_bytes_never_pass_and_every_good_packet_does() -> None:
    emg, port, _ = _emg(Sine(), faults=WireFaults(corrupt_p=0.15, drop_p=0.1, duplicate_p=0.05))
    with emg:
        got = [emg.read(timeout=1) for _ in range(600)]
        stats = emg.link_stats()
    sent = [s for s in port.deliverable(PROTO.EMG_SAMPLES)][:len(got)]
    layout = port.firmware.layout
    for chunk, s in zip(got, sent):
        np.testing.assert_array_equal(np.rint(chunk.samples_v / LSB_V), PROTO.decode_samples(s.payload, layout).counts)
    assert stats["crc_errors"] + stats["malformed"] > 50
    # the sample index says exactly how many samples the damaged packets carried
    packets = {s.payload for s in port.log if s.type == PROTO.EMG_SAMPLES and s.t <= sent[len(got) - 1].t}
    lost_packets = len(packets) - len(got)
    assert stats["samples_lost"] == 16 * lost_packets > 0


def test_stalled_bridge_times_out_and_resumes() -> None:
    emg, port, world = _emg(Sine())
    with emg:
        emg.read(timeout=1)
        port.firmware.stall()
        with pytest.raises(DeviceTimeoutError, match="stalled"):
            emg.read(timeout=0.2)
        port.firmware.stall(False, world.clock.now())
        assert emg.read(timeout=0.1).timestamp > world.clock.now() - 0.02


def test_unplug_and_reboot_are_reported_and_the_bridge_configured_again() -> None:
    emg, port, world = _emg(Sine(), sample_rate_hz=1000.0)
    with emg:
        emg.read(timeout=1)
        port.unplug()
        with pytest.raises(DeviceTimeoutError, match="lost"):
            emg.read(timeout=0.5)
        assert [f.kind for f in emg.take_faults()] == [FaultKind.BUS_ERROR]
        port.replug()
        c = emg.read(timeout=1.0)
        assert port.firmware.sample_period_us == 1000 and c.n_samples == 16
        port.firmware.boot(world.clock.now())  # brown-out: back to defaults, no stream
        emg.read(timeout=1.0)
        assert port.firmware.sample_period_us == 1000
        assert any("rebooted" in f.detail for f in emg.take_faults())


def test_flat_line_and_saturation_are_reported_once_per_episode() -> None:
    src = Sine()
    emg, _, _ = _emg(src)
    with emg:
        for _ in range(10):
            emg.read(timeout=1)
        src.amp = 0.0  # electrode lifted: the input sits at a bias level
        src.offset = 0.3e-3
        for _ in range(20):
            emg.read(timeout=1)
        assert emg.electrode_status() == {"emg0": "flat_line"}
        src.amp, src.offset = 50e-6, 0.0
        for _ in range(5):
            emg.read(timeout=1)
        assert emg.electrode_status() == {"emg0": "ok"}
        src.offset = 20e-3  # beyond the +-8.33 mV input range
        for _ in range(5):
            c = emg.read(timeout=1)
        assert emg.electrode_status() == {"emg0": "saturated"}
        assert c.samples_v.max() == pytest.approx(32767 * LSB_V)  # delivered as measured, at the rail
        details = [f.detail for f in emg.take_faults() if f.kind is FaultKind.SENSOR]
    assert details == ["electrode-off: flat line on emg0", "saturation on emg0"]


def test_sim_url_runs_the_real_driver_on_the_band_power_subject() -> None:
    world = SimWorld(seed=1)
    with handctl.open_emg("sim://emgbridge?sample_rate_hz=2500&samples_per_packet=20", world=world) as emg:
        assert isinstance(emg, EMGSerial) and emg.info.sample_rate_hz == 2500.0
        c = emg.read(timeout=1)
        assert c.n_samples == 20 and 1e-6 < float(np.std(c.samples_v)) < 1e-3
        assert "emg_band_subject" in world.extensions


@settings(max_examples=5, deadline=None)
@given(seed=st.integers(0, 2**16), corrupt=st.floats(0, 0.4), drop=st.floats(0, 0.3), dup=st.floats(0, 0.3))
def test_property_delivered_packets_are_exactly_the_deliverable_ones(seed: int, corrupt: float, drop: float,
                                                                     dup: float) -> None:
    world = SimWorld(seed=seed)
    port = make_emg_port(world, source=Sine(), faults=WireFaults(corrupt, drop, dup), seed=seed)
    with EMGSerial(port=port, clock=world.clock, connect_timeout_s=5.0) as emg:
        got = [emg.read(timeout=2.0) for _ in range(80)]
    sent = port.deliverable(PROTO.EMG_SAMPLES)[:len(got)]
    period = 1 / 2000.0
    # the same packets, in order (their payloads), and once the tick mapper has settled
    # each chunk's first sample sits 15 sample periods before its packet was sent
    layout = port.firmware.layout
    for c, s in zip(got, sent):
        np.testing.assert_array_equal(np.rint(c.samples_v / LSB_V), PROTO.decode_samples(s.payload, layout).counts)
    assert [round(c.timestamp + 15 * period, 6) for c in got[-20:]] == [round(s.t, 6) for s in sent[60:80]]


@pytest.mark.skipif(__import__("sys").platform == "win32", reason="needs POSIX ptys")
def test_driver_through_the_operating_systems_serial_stack_on_a_pty() -> None:
    from handctl.clock import WallClock
    from handctl.sim.bridge.pty import PtyBridge
    from handctl.sim.emgbridge.emulator import EMGBridgeFirmware

    src = Sine(fs=1000.0)
    with PtyBridge(EMGBridgeFirmware(src)) as bridge:
        url = f"emg+serial://{bridge.path}?sample_rate_hz=1000&samples_per_packet=16"
        with handctl.open_emg(url, clock=WallClock()) as emg:
            chunks = [emg.read(timeout=2.0) for _ in range(30)]
    x = np.concatenate([c.samples_v[:, 0] for c in chunks])
    k = np.arange(x.size)
    assert np.all(np.abs(x - 50e-6 * np.sin(2 * np.pi * 90.0 * k / 1000.0)) <= LSB_V / 2 + 1e-15)
    steps = np.diff([c.timestamp for c in chunks[-15:]])
    assert np.all(steps > 0) and np.median(steps) == pytest.approx(0.016, abs=2e-3)
