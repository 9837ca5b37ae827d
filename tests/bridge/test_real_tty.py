"""Both drivers through the operating system's serial stack: real pyserial on a pty."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import handctl
from handctl.clock import WallClock

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="needs POSIX ptys")


def test_fsrband_driver_on_a_pty_through_its_url() -> None:
    from handctl.sim.bridge.pty import PtyBridge
    from handctl.sim.fsrband.emulator import FSRBandFirmware

    firmware = FSRBandFirmware(lambda t: np.full(12, 1.0))  # 1 N everywhere: 10 kOhm
    with PtyBridge(firmware) as bridge:
        url = f"fsrband+serial://{bridge.path}?baud=921600&sample_rate_hz=200"
        with handctl.open_fsr(url, clock=WallClock()) as bands:
            assert bands.info.serial_number == "EMU00001"
            bands.set_excitation("SBe", 0.3)
            frames = [bands.read(timeout=2.0) for _ in range(40)]
    last = frames[-1]
    assert last.excitation_v[0] == pytest.approx(0.3, abs=1e-3)
    assert last.voltage_v[-1, 0] == pytest.approx(11 * 0.3, abs=0.01)  # (1 + 100k / 10k) * Vin
    steps = np.diff(np.concatenate([f.sample_times() for f in frames[-20:]]))
    assert np.all(steps > 0) and np.median(steps) == pytest.approx(0.005, abs=5e-4)


def test_semglove_driver_on_a_pty_through_its_url() -> None:
    from handctl.sim.bridge.pty import PtyBridge
    from handctl.sim.semglove.emulator import SEMGloveFirmware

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


class _Chatty:
    """A firmware that floods the wire and a host that never reads it."""

    def __init__(self) -> None:
        self.port = None

    def attach(self, port) -> None:  # type: ignore[no-untyped-def]
        self.port = port

    def boot(self, now: float) -> None:
        pass

    def power_off(self) -> None:
        pass

    def service(self, now: float) -> None:
        self.port.transmit(b"\x55" * 4096, 0, 0, b"")  # type: ignore[union-attr]

    def next_output_time(self) -> float | None:
        return 0.0

    def receive(self, data: bytes, now: float) -> None:
        pass


def test_a_pty_bridge_nobody_reads_still_stops() -> None:
    # a full pty buffer must drop bytes (as a UART overrun does), not block the serving
    # thread inside its lock, where stop() could not end it
    import time

    from handctl.sim.bridge.pty import PtyBridge

    bridge = PtyBridge(_Chatty()).start()  # type: ignore[arg-type]
    time.sleep(0.3)  # long enough to fill any pty buffer
    bridge.stop()
    assert not bridge._thread.is_alive()
