"""Both drivers through the operating system's serial stack: real pyserial on a pty."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import handctl
from handctl.clock import WallClock

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="needs POSIX ptys")


def test_fsrband_driver_on_a_pty_through_its_url() -> None:
    from handctl.sim.fsrband_emulator import FSRBandFirmware
    from handctl.sim.pty_bridge import PtyBridge

    firmware = FSRBandFirmware(lambda t: np.full(12, 1.0))  # 1 N everywhere: 10 kOhm
    with PtyBridge(firmware) as bridge:
        url = f"fsrband+serial://{bridge.path}?baud=921600&sample_rate_hz=200"
        with handctl.open_fsr(url, clock=WallClock()) as bands:
            assert bands.info.serial_number == "EMU00001"
            bands.set_excitation("SBe", 0.3)
            frames = [bands.read(timeout=2.0) for _ in range(40)]
    last = frames[-1]
    assert last.excitation_v[0] == pytest.approx(0.3, abs=1e-3)
    assert last.voltage_v[0] == pytest.approx(11 * 0.3, abs=0.01)  # (1 + 100k / 10k) * Vin
    steps = np.diff([f.timestamp for f in frames[-20:]])
    assert np.all(steps > 0) and np.median(steps) == pytest.approx(0.005, abs=5e-4)


def test_semglove_driver_on_a_pty_through_its_url() -> None:
    from handctl.sim.pty_bridge import PtyBridge
    from handctl.sim.semglove_emulator import SEMGloveFirmware

    firmware = SEMGloveFirmware(lambda t, level: np.array([10.0, 6.0, 6.0]) * level)
    with PtyBridge(firmware) as bridge:
        clock = WallClock()
        with handctl.open_hand(f"semglove+serial://{bridge.path}?watchdog_s=1.0", clock=clock) as glove:
            glove.enable()
            glove.set_assist_level(0.5)
            clock.sleep(0.3)
            state = glove.read(timeout=1.0)
    assert state.enabled and state.assist_level == pytest.approx(0.5)
    assert state.force_n is not None and state.force_n[0] == pytest.approx(5.0, abs=0.01)
