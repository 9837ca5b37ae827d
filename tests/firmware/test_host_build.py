"""The real drivers against the C firmware's host build, through the OS serial stack (a
pty), on the wall clock. Expected values come from the device facts (the amplifier and
ADC arithmetic, the DAC's quantisation, the watchdog timing), not from the firmware."""

from __future__ import annotations

import signal
import time

import numpy as np
import pytest

import handctl
from handctl.clock import WallClock
from handctl.types import FaultKind

from .conftest import write_adc

LSB_V = 5.0 / 4095  # the host build's 12-bit ADC over 5 V


def test_fsr_bands_stream_the_adc_inputs_and_set_the_excitation(host_build, run_bridge, tmp_path) -> None:
    adc = tmp_path / "adc.txt"
    counts = [100 * i + 7 for i in range(16)]
    write_adc(adc, counts)
    bridge = run_bridge(host_build, "--device", "fsrband", "--adc", adc, "--boot-file", tmp_path / "boot")
    with handctl.open_fsr(f"fsrband+serial://{bridge.path}?sample_rate_hz=200", clock=WallClock()) as bands:
        assert bands.info.serial_number == "HOSTFSR1" and bands.info.extra["r_ref_ohm"] == 100_000
        bands.set_excitation("SBw", 1.5)  # the seed's calibrated Vin
        frames = [bands.read(timeout=1.0) for _ in range(60)]
        write_adc(adc, [4095 - c for c in counts])
        time.sleep(0.1)
        later = [bands.read(timeout=1.0) for _ in range(60)]
    last = frames[-1]
    assert np.array_equal(np.rint(last.voltage_v[-1] / LSB_V), counts[:12])  # ADC0-11: SBe then SBw
    # a 12-bit DAC over 5 V: code round(1.5 / 5 * 4095) = 1229 applies 1229 * 5 / 4095 = 1.5006 V
    assert last.excitation_v[8:] == pytest.approx(1.501, abs=1e-9) and last.excitation_v[:8] == pytest.approx(0.1)
    assert np.array_equal(np.rint(later[-1].voltage_v[-1] / LSB_V), [4095 - c for c in counts[:12]])
    # stamped from the device's ticks at 200 Hz: on the 5 ms grid (a process the OS
    # descheduled skips samples rather than sending them late; the host's clock mapping
    # moves a stamp off the grid only when a frame arrived earlier than any before)
    steps = np.diff(np.concatenate([f.sample_times() for f in frames + later]))  # every sample of the blocks
    k = np.rint(steps / 0.005)
    assert np.all(steps > 0) and np.mean((k >= 1) & (np.abs(steps - 0.005 * k) < 5e-4)) > 0.8


@pytest.mark.parametrize("lose_hello", [False, True], ids=["hello", "hello-lost"])
def test_a_reboot_is_recovered_with_one_bridge_fault(host_build, run_bridge, tmp_path, lose_hello) -> None:
    # issue 11 item 8 against the C firmware: SIGUSR1 reboots it (HELLO sent), SIGUSR2
    # reboots it and loses the HELLO, so only the silence tells the host
    boot_file = tmp_path / "boot"
    bridge = run_bridge(host_build, "--device", "fsrband", "--boot-file", boot_file)
    with handctl.open_fsr(f"fsrband+serial://{bridge.path}?sample_rate_hz=200&silence_s=0.2",
                          clock=WallClock()) as bands:
        bands.set_excitation("SBe", 0.75)
        for _ in range(20):
            bands.read(timeout=1.0)
        bands.take_faults()
        bridge.signal(signal.SIGUSR2 if lose_hello else signal.SIGUSR1)
        frames = [bands.read(timeout=1.0) for _ in range(60)]  # never a timeout
        faults = bands.take_faults()
        stats = bands.link_stats()
    assert [f.kind for f in faults] == [FaultKind.BRIDGE]
    assert "boot counter 1 -> 2" in faults[0].detail and boot_file.read_text().strip() == "2"
    assert frames[-1].excitation_v[0] == pytest.approx(0.75, abs=2e-3)  # configured again
    assert stats["reboots"] == 1
    if lose_hello:  # found by the silence probe (a loaded machine may probe more than once)
        assert stats["identify_probes"] >= 1
    assert np.all(np.diff(np.concatenate([f.sample_times() for f in frames])) > 0)


def test_a_restarted_firmware_process_is_a_replug(host_build, run_bridge, tmp_path) -> None:
    link = tmp_path / "ttyBRIDGE"
    args = (host_build, "--device", "fsrband", "--boot-file", tmp_path / "boot", "--link", link)
    first = run_bridge(*args)
    with handctl.open_fsr(f"fsrband+serial://{link}?sample_rate_hz=200&reconnect_interval_s=0.05",
                          clock=WallClock()) as bands:
        bands.set_excitation("SBw", 2.0)
        bands.read(timeout=1.0)
        first.stop()
        run_bridge(*args)  # a new process: a new pty behind the same link, boot counter 2
        deadline = time.monotonic() + 5
        frame = None
        while frame is None and time.monotonic() < deadline:
            try:
                frame = bands.read(timeout=0.5)
            except handctl.errors.DeviceError:
                pass
        faults = bands.take_faults()
    assert frame is not None and frame.excitation_v[-1] == pytest.approx(2.0, abs=2e-3)
    assert FaultKind.BUS_ERROR in [f.kind for f in faults]


def test_the_glove_follows_the_command_and_its_watchdog_ramps_to_zero(host_build, run_bridge, tmp_path) -> None:
    adc = tmp_path / "adc.txt"
    write_adc(adc, [0] * 12 + [2048, 1024, 0])  # fingertip amplifiers: ADC12-14
    bridge = run_bridge(host_build, "--device", "semglove", "--adc", adc, "--boot-file", tmp_path / "boot")
    clock = WallClock()
    with handctl.open_hand(f"semglove+serial://{bridge.path}?watchdog_s=0.5&ramp_down_s=0.2", clock=clock) as glove:
        glove.enable()
        glove.set_assist_level(0.5)
        clock.sleep(0.2)  # slew 4 /s: 0.5 is reached after 125 ms
        state = glove.read(timeout=1.0)
        assert state.enabled and state.assist_level == pytest.approx(0.5)
        # 20 N full scale over 4095 counts: 2048 -> 10.002 N, 1024 -> 5.001 N
        assert state.force_n is not None and state.force_n == pytest.approx([10.002, 5.001, 0.0], abs=1e-3)
        glove.heartbeat()
        t0 = clock.now()
        faults = []
        while clock.now() - t0 < 1.2:  # no command: trip at 0.5 s, 0.5 -> 0 at 5 /s takes 0.1 s
            clock.sleep(0.01)
            state = glove.read(timeout=1.0)
            faults += [f for f in state.faults if f.kind is FaultKind.WATCHDOG]
        assert faults and 0.45 < faults[0].timestamp - t0 < 0.65
        assert not state.enabled and state.assist_level == 0.0


def test_a_glove_bridge_that_reboots_and_loses_its_hello_stays_off(host_build, run_bridge, tmp_path) -> None:
    bridge = run_bridge(host_build, "--device", "semglove", "--boot-file", tmp_path / "boot")
    clock = WallClock()
    with handctl.open_hand(f"semglove+serial://{bridge.path}?watchdog_s=2&silence_s=0.2", clock=clock) as glove:
        glove.enable()
        glove.set_assist_level(0.4)
        clock.sleep(0.2)
        assert glove.read(timeout=1.0).assist_level == pytest.approx(0.4)
        bridge.signal(signal.SIGUSR2)
        kinds = []
        t0 = clock.now()
        while clock.now() - t0 < 1.0:
            clock.sleep(0.01)
            state = glove.read(timeout=1.0)
            kinds += [f.kind for f in state.faults]
        assert kinds.count(FaultKind.BRIDGE) == 1
        assert not state.enabled and state.assist_level == 0.0 and state.feedback_age_s.max() < 0.1
        glove.enable()
        glove.set_assist_level(0.3)
        clock.sleep(0.2)
        assert glove.read(timeout=1.0).assist_level == pytest.approx(0.3)
