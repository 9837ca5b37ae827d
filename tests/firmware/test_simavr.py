"""The ATmega2560 image itself, under simavr: the same binary a lab flashes onto an Arduino
Mega 2560, its UART0 on a pty and its ADC inputs driven from the test. simavr runs the MCU
at most in real time (slower on a loaded machine), so these tests use a low rate and few
frames; they need gcc-avr, avr-libc, libsimavr-dev and libelf-dev (.ci/firmware.sh)."""

from __future__ import annotations

import signal

import numpy as np
import pytest

import handctl
from handctl.clock import WallClock
from handctl.types import FaultKind

from .conftest import write_adc

LSB_V = 5.0 / 1023  # the ATmega2560's 10-bit ADC over AVcc = 5 V


def test_the_avr_bridge_streams_fsr_frames_sets_vin_and_survives_a_reset(avr_build, run_bridge, tmp_path) -> None:
    harness, images = avr_build
    adc = tmp_path / "adc_mv.txt"
    millivolts = [150 * i + 100 for i in range(16)]  # ADC0..ADC15
    write_adc(adc, millivolts)
    bridge = run_bridge(harness, images / "fsrband.elf", "--adc", adc)
    url = f"fsrband+serial://{bridge.path}?baud=1000000&sample_rate_hz=100&connect_timeout_s=10&ack_timeout_s=0.5&silence_s=1"
    with handctl.open_fsr(url, clock=WallClock()) as bands:
        assert bands.info.serial_number == "AVRFSR01" and bands.info.extra["adc_bits"] == 10
        bands.set_excitation("SBe", 1.5)
        frames = [bands.read(timeout=5.0) for _ in range(15)]
        bridge.signal(signal.SIGUSR1)  # simavr reset: RAM and registers, EEPROM kept
        after = [bands.read(timeout=5.0) for _ in range(10)]
        faults = bands.take_faults()
    # what simavr's ADC model gives for mV at a 5 V reference: floor(mV * 1023 / 5000)
    expected = [mv * 1023 // 5000 for mv in millivolts[:12]]
    assert np.array_equal(np.rint(frames[-1].voltage_v[-1] / LSB_V), expected)  # SBw on ADC8-11 too
    # the 10-bit PWM Vin: round(1500 * 1023 / 5000) = 307 -> 307 * 5000 / 1023 = 1500.5 mV
    assert frames[-1].excitation_v[0] == pytest.approx(1.5, abs=1e-3)
    steps = np.diff(np.concatenate([f.sample_times() for f in frames]))  # every sample of the blocks
    assert np.median(steps) == pytest.approx(0.01, abs=1e-3)  # 100 Hz of the MCU's 10 kHz ticks
    assert [f.kind for f in faults] == [FaultKind.BRIDGE] and "boot counter" in faults[0].detail
    assert after[-1].excitation_v[0] == pytest.approx(1.5, abs=1e-3)  # configured again after the reset
    assert np.all(np.diff(np.concatenate([f.sample_times() for f in frames + after])) > 0)


def test_the_avr_glove_bridge_enables_assists_and_trips_its_watchdog(avr_build, run_bridge, tmp_path) -> None:
    harness, images = avr_build
    adc = tmp_path / "adc_mv.txt"
    write_adc(adc, [0] * 12 + [2500, 1000, 0])  # fingertip amplifiers on ADC12-14
    bridge = run_bridge(harness, images / "semglove.elf", "--adc", adc)
    clock = WallClock()
    url = (f"semglove+serial://{bridge.path}?baud=1000000&state_rate_hz=50&connect_timeout_s=10&ack_timeout_s=0.5"
           "&watchdog_s=1.5&feedback_timeout_s=1&silence_s=1")
    with handctl.open_hand(url, clock=clock) as glove:
        glove.enable()
        glove.set_assist_level(0.5)
        state = glove.read(timeout=5.0)
        while state.assist_level < 0.5 and clock.now() < state.timestamp + 5:
            state = glove.read(timeout=5.0)
        # 20 N over 1023 counts: floor(2500 * 1023 / 5000) = 511 counts -> 9.990 N
        assert state.assist_level == pytest.approx(0.5) and state.force_n[0] == pytest.approx(511 * 20 / 1023, abs=1e-3)
        tripped = False
        deadline = clock.now() + 10
        while not tripped and clock.now() < deadline:
            state = glove.read(timeout=5.0)
            tripped = any(f.kind is FaultKind.WATCHDOG for f in state.faults)
            clock.sleep(0.05)
        assert tripped
