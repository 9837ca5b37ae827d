"""``open()`` proves the hand is there, and a failed ``open()`` leaves nothing behind.

A fault is injected at each step of ``open()`` (calibration file, adapter, timer service,
receive thread, feedback from the digits, serial-number answer); after each, the bus ends,
the Notifier and the timer thread are released and the error says what was heard.
"""

from __future__ import annotations

import itertools
import subprocess
import sys
import threading
from typing import Any

import can
import pytest

import handctl
from handctl.clock import SimClock
from handctl.drivers.robolimb import driver as driver_module
from handctl.drivers.robolimb.codec import SERIAL_REQUEST_ID
from handctl.drivers.robolimb.driver import RoboLimbConfig, RoboLimbHand
from handctl.errors import ConfigError, DataFileError, DeviceNotFoundError
from handctl.sim import SimWorld
from handctl.sim.robolimb.bus import RoboLimbEmulator
from handctl.sim.robolimb.hand import SimRoboLimb, SimRoboLimbConfig

_n = itertools.count()


def _released(hand: RoboLimbHand, emulator: RoboLimbEmulator) -> None:
    assert not hand.is_open
    assert hand._bus is None and hand._notifier is None and hand._scheduler is None and hand._service_timer is None
    assert all(b._is_shutdown for b in emulator._host_buses), "a host bus end was left open"


def _sim_with(**options: Any) -> tuple[SimRoboLimb, RoboLimbEmulator]:
    hand = SimRoboLimb(SimRoboLimbConfig(**options), world=SimWorld(seed=0))  # constructed, not opened
    return hand, hand.emulator


def test_a_missing_calibration_file_fails_open_without_leaking_the_bus(tmp_path: Any) -> None:
    hand, emulator = _sim_with(calibration=str(tmp_path / "nonexistent.json"))
    with pytest.raises(DataFileError, match="nonexistent.json"):
        hand.open()
    _released(hand, emulator)


def test_the_cli_reports_it_in_one_line_and_no_bus_warning() -> None:
    out = subprocess.run([sys.executable, "-m", "handctl", "info", "sim://robolimb?calibration=/nonexistent.json"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert "not properly shut down" not in out.stderr and out.stderr.strip().count("\n") == 0, out.stderr


def test_a_failing_timer_service_fails_open_and_releases(monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(clock: Any) -> Any:
        raise OSError("cannot start the timer service (injected)")

    monkeypatch.setattr(driver_module, "scheduler_for", broken)
    hand, emulator = _sim_with()
    with pytest.raises(OSError, match="injected"):
        hand.open()
    _released(hand, emulator)


def test_a_silent_bus_is_not_a_hand() -> None:
    hand, emulator = _sim_with()
    emulator.firmware.faults.silent = True
    with pytest.raises(DeviceNotFoundError, match=r"virtual/handctl-robolimb-\d+: no feedback from any digit within 0.5 s"):
        hand.open()
    _released(hand, emulator)


def test_a_digit_that_never_reports_is_named() -> None:
    hand, emulator = _sim_with()
    emulator.firmware.faults.mute_digits.add("ring")
    with pytest.raises(DeviceNotFoundError, match="feedback from thumb, index, middle, little, rotator but none from ring"):
        hand.open()
    _released(hand, emulator)


def test_no_serial_number_answer_fails_open_unless_not_asked(monkeypatch: pytest.MonkeyPatch) -> None:
    hand, emulator = _sim_with()
    fw = emulator.firmware
    receive = fw.receive

    def no_serial(frame_id: int, data: bytes, is_extended_id: bool = False) -> None:
        if frame_id != SERIAL_REQUEST_ID:  # a firmware that does not implement 0x402
            receive(frame_id, data, is_extended_id)

    monkeypatch.setattr(fw, "receive", no_serial)
    with pytest.raises(DeviceNotFoundError, match="feedback from every digit but no serial-number answer"):
        hand.open()
    _released(hand, emulator)


def test_the_serial_number_is_in_info_after_open() -> None:
    with handctl.open_hand("sim://robolimb", world=SimWorld(seed=0)) as hand:
        assert hand.info.serial_number == "TB01234"


def test_no_hand_on_a_real_clock_releases_the_notifier_thread() -> None:
    before = threading.active_count()
    hand = RoboLimbHand(RoboLimbConfig(interface="virtual", channel=f"nobody-{next(_n)}", open_timeout_s=0.2))
    with pytest.raises(DeviceNotFoundError, match="no feedback from any digit within 0.2 s"):
        hand.open()
    assert hand._bus is None and hand._notifier is None and hand._scheduler is None
    assert threading.active_count() == before


def test_a_failing_receive_thread_releases_the_bus_it_built(monkeypatch: pytest.MonkeyPatch) -> None:
    built: list[can.BusABC] = []
    real_bus = can.Bus

    def tracking_bus(*args: Any, **kwargs: Any) -> can.BusABC:
        built.append(real_bus(*args, **kwargs))
        return built[-1]

    def broken_notifier(*args: Any, **kwargs: Any) -> Any:
        raise RuntimeError("cannot start the receive thread (injected)")

    monkeypatch.setattr(can, "Bus", tracking_bus)
    monkeypatch.setattr(can, "Notifier", broken_notifier)
    hand = RoboLimbHand(RoboLimbConfig(interface="virtual", channel=f"nobody-{next(_n)}"))
    with pytest.raises(RuntimeError, match="injected"):
        hand.open()
    assert len(built) == 1 and built[0]._is_shutdown and hand._scheduler is None


@pytest.mark.parametrize("interface,exc,hint", [
    ("socketcan", OSError(97, "Address family not supported by protocol"), "sudo ip link set can9 up type can bitrate 1000000"),
    ("pcan", OSError("pcanbasic library not found."), "PEAK PCAN driver and the PCANBasic library"),
])
def test_adapter_errors_say_what_to_do_in_one_line(monkeypatch: pytest.MonkeyPatch, interface: str, exc: Exception,
                                                    hint: str) -> None:
    # the errors python-can 4 raises on this machine for an absent adapter (errno 97 for can9)
    def failing_bus(*args: Any, **kwargs: Any) -> Any:
        raise exc

    monkeypatch.setattr(can, "Bus", failing_bus)
    hand = RoboLimbHand(RoboLimbConfig(interface=interface, channel="can9"))
    with pytest.raises(DeviceNotFoundError) as info:
        hand.open()
    text = str(info.value)
    assert hint in text and "\n" not in text and text.count("rrno") == 0 and info.value.__cause__ is exc


def test_open_timeout_is_a_url_parameter() -> None:
    clock = SimClock()
    emulator = RoboLimbEmulator(clock).start()
    try:
        emulator.firmware.faults.silent = True
        with pytest.raises(DeviceNotFoundError, match="within 0.05 s"):
            handctl.open_hand(f"robolimb+can://virtual/{emulator.channel}?open_timeout_s=0.05", clock=clock)
        with pytest.raises(ConfigError):
            handctl.open_hand(f"robolimb+can://virtual/{emulator.channel}?open_timeout_s=-1", clock=clock)
    finally:
        emulator.stop()
