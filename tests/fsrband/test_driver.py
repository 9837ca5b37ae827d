"""The real fsrband+serial driver end to end against the emulated bridge on a pyserial port."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import handctl
from handctl.drivers.fsrband.codec import FSRBandProtocol
from handctl.drivers.fsrband.driver import FSRBandConfig, FSRBandSerial
from handctl.errors import CommandRangeError, ConfigError, DeviceError, DeviceNotFoundError, DeviceTimeoutError
from handctl.registry import parse_url
from handctl.sim import SimWorld
from handctl.sim.bridge.serial_port import EmulatedSerial, WireFaults
from handctl.sim.fsrband.emulator import make_fsrband_port
from handctl.types import FaultKind

LSB_V = 5.0 / 4095  # 12-bit ADC over 5 V
DAC_LSB_V = 5.0 / 4095  # 12-bit Vin DAC over 5 V: Vin itself is quantised
PROTO = FSRBandProtocol()


def _bands(forces=None, faults=None, rate=1000.0, **port_kw) -> tuple[FSRBandSerial, EmulatedSerial, SimWorld]:
    world = SimWorld(seed=3)
    source = None if forces is None else (lambda t: np.asarray(forces(t), float))
    port = make_fsrband_port(world, force_source=source, faults=faults, seed=3, **port_kw)
    return FSRBandSerial(port=port, clock=world.clock, sample_rate_hz=rate), port, world


def _samples(blocks: list) -> tuple[np.ndarray, np.ndarray]:
    """Every sample of ``blocks``: times (n,) and volts (n, C)."""
    return np.concatenate([b.sample_times() for b in blocks]), np.vstack([b.voltage_v for b in blocks])


def test_voltages_follow_the_amplifier_equation_and_saturate_at_the_rail() -> None:
    # 1 N -> 10 kOhm (FSR-402 typical), 0.1 N is below actuation (open), 10 N -> 1 kOhm
    forces = np.array([1.0] * 4 + [0.1] * 4 + [10.0] * 4)
    bands, _, _ = _bands(lambda t: forces)
    with bands:
        f = bands.read(timeout=1)
    assert f.voltage_v.shape == (1, 12)  # read as the first sample lands: a block of one
    v = f.voltage_v[0]
    vin = 0.1
    assert v[:4] == pytest.approx(np.full(4, 11 * vin), abs=LSB_V + 11 * DAC_LSB_V / 2)  # 1.1 V
    assert v[4:8] == pytest.approx(np.full(4, 1.01 * vin), abs=LSB_V + DAC_LSB_V)  # open sensor: ~Vin
    # 101 * 0.1 V = 10.1 V is beyond the 5 V rail: full scale
    assert np.all(v[8:] == 4095 * LSB_V)


def test_raising_vin_saturates_where_the_equation_says() -> None:
    forces = np.full(12, 2.0)  # 5 kOhm: Vout = 21 * Vin, saturating from Vin = 5 / 21 = 0.238 V
    bands, _, _ = _bands(lambda t: forces)
    with bands:
        bands.set_excitation("SBe", 0.2)
        bands.set_excitation("SBw", 0.3)
        f = bands.read(timeout=1)
        assert f.excitation_v[:8] == pytest.approx(0.2, abs=1e-3) and f.excitation_v[8:] == pytest.approx(0.3, abs=1e-3)
        assert f.voltage_v[:, :8] == pytest.approx(np.full((f.n_samples, 8), 21 * 0.2), abs=LSB_V + 21 * DAC_LSB_V / 2)
        assert np.all(f.voltage_v[:, 8:] == 4095 * LSB_V)


def test_frames_are_stamped_by_device_ticks_not_arrival() -> None:
    bands, _, world = _bands()
    with bands:
        t_open = world.clock.now()
        world.advance(0.05)  # reader falls behind: 50 frames wait in the port
        first = bands.read(timeout=1)
        assert first.n_samples == 50  # everything waiting, as one block
        blocks = [first] + [bands.read(timeout=1) for _ in range(10)]
    stamps = np.concatenate([b.sample_times() for b in blocks])
    steps = np.diff(stamps)
    assert steps == pytest.approx(np.full(59, 1e-3), abs=2e-6)
    assert stamps[0] == pytest.approx(np.ceil(t_open * 1000 + 1e-9) / 1000, abs=2e-6)


def test_set_excitation_is_range_checked_before_anything_is_sent() -> None:
    bands, port, _ = _bands()
    with bands:
        sent = len(port.host_written)
        for band, volts in (("SBe", 5.5), ("SBe", -0.1), ("SBe", float("nan")), ("SBx", 1.0)):
            with pytest.raises(CommandRangeError):
                bands.set_excitation(band, volts)
        assert len(port.host_written) == sent
        bands.set_excitation("SBw", 1.25)
        set_cmds = [f for f in port.firmware.commands if f.type == PROTO.SET_EXCITATION]
        assert PROTO.decode_set_excitation(set_cmds[-1].payload) == (1, 1250)
        assert port.firmware.vin_v[1] == pytest.approx(1.25, abs=5.0 / 4095)


def test_dac_range_comes_from_the_bridge() -> None:
    bands, _, _ = _bands(dac_full_scale_v=3.3)
    with bands:
        assert bands.info.limits["excitation_v"] == (0.0, 3.3)
        with pytest.raises(CommandRangeError):
            bands.set_excitation("SBe", 3.4)


def test_corrupt_dropped_and_duplicated_bytes_never_pass_and_every_good_frame_does() -> None:
    faults = WireFaults(corrupt_p=0.15, drop_p=0.1, duplicate_p=0.05)
    bands, port, _ = _bands(faults=faults)
    with bands:
        blocks = []
        while sum(b.n_samples for b in blocks) < 1500:
            blocks.append(bands.read(timeout=1))
        stats = bands.link_stats()
        times, volts = _samples(blocks)
        sent = [s for s in port.deliverable(PROTO.SAMPLES) if s.t <= times[-1] + 1e-9]
    layout = port.firmware.layout
    expected = [PROTO.decode_samples(s.payload, layout) for s in sent]
    assert len(times) == len(expected)  # every deliverable frame, no more
    for t, v, want, s in zip(times, volts, expected, sent):
        assert t == pytest.approx(s.t, abs=2e-6)  # blocks break at every lost sample
        assert np.array_equal(np.rint(v / LSB_V), want.counts)
    damaged = sum(1 for s in port.log if s.damaged)
    assert damaged > 100 and stats["crc_errors"] + stats["malformed"] > 100
    assert stats["duplicates"] > 10 and stats["sequence_gaps"] > 100


def test_unplug_reports_a_fault_and_replug_recovers_with_the_same_excitation() -> None:
    bands, port, world = _bands()
    with bands:
        bands.set_excitation("SBe", 0.7)
        bands.read(timeout=1)
        port.unplug()
        with pytest.raises(DeviceTimeoutError, match="lost"):
            bands.read(timeout=0.5)
        assert [f.kind for f in bands.take_faults()] == [FaultKind.BUS_ERROR]
        with pytest.raises(DeviceError):
            bands.set_excitation("SBe", 0.8)
        t_replug = world.clock.now()
        port.replug()
        f = bands.read(timeout=1.0)
        assert f.timestamp > t_replug
        assert f.excitation_v[0] == pytest.approx(0.7, abs=1e-3)  # re-applied after the reboot
        assert port.firmware.boots == 2
        stats = bands.link_stats()
        assert stats["disconnects"] == 1 and stats["reconnects"] == 1
        later = [bands.read(timeout=1).timestamp for _ in range(5)]
        assert np.all(np.diff([f.timestamp, *later]) > 0)


def test_stalled_bridge_times_out_and_resumes() -> None:
    bands, port, world = _bands()
    with bands:
        bands.read(timeout=1)
        port.firmware.stall()
        with pytest.raises(DeviceTimeoutError, match="stalled"):
            bands.read(timeout=0.2)
        with pytest.raises(DeviceTimeoutError, match="ACK"):
            bands.set_excitation("SBe", 0.3)
        port.firmware.stall(False, world.clock.now())
        assert bands.read(timeout=0.1).timestamp > world.clock.now() - 0.01


def test_a_reader_that_falls_far_behind_loses_frames_it_is_told_about() -> None:
    bands, port, world = _bands(rx_buffer_bytes=4096)
    with bands:
        bands.read(timeout=1)
        world.advance(1.0)  # nobody reads: the 4 KiB receive buffer overflows
        for _ in range(200):
            bands.read(timeout=1)
        lost = sum(1 for s in port.log if s.overflow)
        assert lost > 500
        assert bands.link_stats()["sequence_gaps"] == lost


def test_band_layout_mismatch_is_refused() -> None:
    world = SimWorld(seed=0)
    port = make_fsrband_port(world, sensors=(6, 4))
    bands = FSRBandSerial(port=port, clock=world.clock)
    with pytest.raises(DeviceError, match=r"\(6, 4\)"):
        bands.open()
    assert not bands.is_open


def test_other_counts_work_when_configured() -> None:
    world = SimWorld(seed=0)
    port = make_fsrband_port(world, sensors=(6, 3))
    with FSRBandSerial(port=port, clock=world.clock, elbow_sensors=6, wrist_sensors=3) as bands:
        assert bands.info.channels == tuple(f"SBe{i}" for i in range(6)) + ("SBw0", "SBw1", "SBw2")
        assert bands.read(timeout=1).voltage_v.shape[1:] == (9,)


def test_url_options_are_validated() -> None:
    cfg = FSRBandSerial.from_url(parse_url("fsrband+serial:///dev/ttyACM0?baud=460800&sample_rate_hz=500")).config
    assert (cfg.port, cfg.baud, cfg.sample_rate_hz) == ("/dev/ttyACM0", 460800, 500.0)
    with pytest.raises(ConfigError, match="expected fsrband"):
        handctl.open("fsrband+serial:///dev/ttyACM0?bogus=1", do_not_open=True)
    with pytest.raises(ConfigError, match="baud"):
        FSRBandSerial(FSRBandConfig(port="/dev/ttyACM0", baud=115200, sample_rate_hz=1000))


def test_a_missing_port_is_device_not_found_through_real_pyserial() -> None:
    bands = handctl.open("fsrband+serial:///dev/handctl-no-such-port", do_not_open=True)
    with pytest.raises(DeviceNotFoundError):
        bands.open()


def test_sim_url_runs_the_real_driver() -> None:
    with handctl.open_fsr("sim://fsrband?seed=2&corrupt_p=0.1") as bands:
        assert isinstance(bands, FSRBandSerial) and bands.info.backend == "sim://fsrband"
        frames = [bands.read(timeout=1) for _ in range(100)]
        assert all(f.voltage_v.shape[1:] == (12,) for f in frames)
        assert bands.link_stats()["crc_errors"] + bands.link_stats()["malformed"] > 0


def test_damaged_commands_are_never_applied_and_are_retried() -> None:
    world = SimWorld(seed=4)
    port = make_fsrband_port(world, seed=4)
    port.host_faults = WireFaults(corrupt_p=0.4, drop_p=0.2)
    requested = {0.1}
    outcomes = {"acked": 0, "timeout": 0}
    with FSRBandSerial(port=port, clock=world.clock, ack_timeout_s=0.01, connect_timeout_s=5.0) as bands:
        for i in range(60):
            volts = round(0.2 + 0.01 * i, 3)
            requested.add(volts)
            try:
                bands.set_excitation("SBe", volts)
                outcomes["acked"] += 1
                assert port.firmware.vin_v[0] == pytest.approx(volts, abs=DAC_LSB_V)
            except DeviceTimeoutError:
                outcomes["timeout"] += 1
            applied = round(float(port.firmware.vin_v[0]), 3)
            assert min(abs(applied - r) for r in requested) <= DAC_LSB_V  # only ever a value someone asked for
        assert bands.link_stats()["retries"] > 10
    assert port.host_damaged > 20 and outcomes["acked"] > 40


def test_a_silent_port_times_out_on_open_and_is_released() -> None:
    world = SimWorld(seed=0)
    port = make_fsrband_port(world)
    port.firmware.stall()
    bands = FSRBandSerial(port=port, clock=world.clock, connect_timeout_s=0.5)
    # issue 10 item 3: open() proves the device is there, and says what it heard
    with pytest.raises(DeviceNotFoundError, match=r"emulated-fsrband-0: no HELLO within 0.5 s .*heard nothing"):
        bands.open()
    assert not bands.is_open and not port.is_open
    port.firmware.stall(False, world.clock.now())
    with bands:  # a later open works
        assert bands.read(timeout=1).voltage_v.shape[1:] == (12,)


def test_a_force_model_registered_on_the_world_drives_sim_fsrband() -> None:
    world = SimWorld(seed=0)
    world.extensions["fsr_force_source"] = lambda t: np.full(12, 1.0)  # 10 kOhm on every sensor
    with handctl.open_fsr("sim://fsrband?excitation_v=0.2", world=world) as bands:
        f = bands.read(timeout=1)
    assert f.voltage_v[-1] == pytest.approx(np.full(12, 11 * 0.2), abs=LSB_V + 11 * DAC_LSB_V / 2)


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 2**16), corrupt=st.floats(0, 0.4), drop=st.floats(0, 0.3), dup=st.floats(0, 0.3))
def test_property_delivered_frames_are_exactly_the_deliverable_ones(seed: int, corrupt: float, drop: float, dup: float) -> None:
    world = SimWorld(seed=seed)
    port = make_fsrband_port(world, faults=WireFaults(corrupt, drop, dup), seed=seed)
    with FSRBandSerial(port=port, clock=world.clock, connect_timeout_s=5.0, sample_rate_hz=500) as bands:
        times, volts = _samples([bands.read(timeout=2.0) for _ in range(120)])
    sent = [s for s in port.deliverable(PROTO.SAMPLES) if s.t <= times[-1] + 1e-9]
    assert len(times) == len(sent)
    np.testing.assert_allclose(times, [s.t for s in sent], rtol=0, atol=1e-6)
    layout = port.firmware.layout
    for v, s in zip(volts, sent):
        assert np.array_equal(np.rint(v / LSB_V), PROTO.decode_samples(s.payload, layout).counts)


def test_a_bridge_that_reboots_by_itself_is_configured_again() -> None:
    bands, port, world = _bands()
    with bands:
        bands.set_excitation("SBw", 0.9)
        bands.read(timeout=1)
        port.firmware.boot(world.clock.now())  # brown-out: HELLO, Vin back to 0, no stream
        f = bands.read(timeout=1)
        assert f.excitation_v[-1] == pytest.approx(0.9, abs=1e-3)
        assert [f.kind for f in bands.take_faults()] == [FaultKind.BRIDGE]
        assert bands.link_stats()["restarts"] == 1 and bands.link_stats()["sequence_gaps"] == 0


def test_a_saturated_sensor_reads_exactly_the_voltage_limit() -> None:
    bands, _, _ = _bands(lambda t: np.full(12, 10.0))
    with bands:
        bands.set_excitation("SBe", 1.0)
        f = bands.read(timeout=1)
        assert np.all(f.voltage_v[:, :8] == bands.info.limits["voltage_v"][1])
