"""The serial EMG driver (``emg+serial``, the cursor work's message set) against the C
firmware's EMG bridge, host build on a pty. Skips until that driver is in the tree."""

from __future__ import annotations

import numpy as np
import pytest

from handctl.clock import WallClock

from .conftest import write_adc


def test_emg_chunks_carry_the_adc_counts_in_electrode_volts(host_build, run_bridge, tmp_path) -> None:
    driver = pytest.importorskip("handctl.drivers.emg.driver", reason="the emg+serial driver is not in this tree")
    import serial

    adc = tmp_path / "adc.txt"
    write_adc(adc, [2048 + 100, 2048 - 7])  # +100 and -7 counts about mid-rail
    bridge = run_bridge(host_build, "--device", "emg", "--channels", "2", "--adc", adc)
    port = serial.serial_for_url(bridge.path, baudrate=921600, timeout=0.01, do_not_open=True)
    with driver.EMGSerial(port=port, clock=WallClock(), channels=2, sample_rate_hz=2000) as emg:
        chunks = [emg.read(timeout=1.0) for _ in range(40)]
        stats = emg.link_stats()
    # 12-bit signed counts over +-2.5 V at the ADC, a x300 front end: 2.5 V / 2048 / 300 per count
    volts_per_count = 2.5 / 2048 / 300
    assert chunks[-1].samples_v == pytest.approx(np.tile([100 * volts_per_count, -7 * volts_per_count], (16, 1)))
    stamps = np.array([c.timestamp for c in chunks])
    assert np.median(np.diff(stamps)) == pytest.approx(16 / 2000, abs=2e-4)  # 16 samples per packet at 2 kHz
    assert stats["samples_lost"] == 0 and stats["crc_errors"] == 0
