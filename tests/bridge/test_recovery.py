"""Serial bridges that recover from every reboot (issue 11 items 8, 9) and an open() that
proves the device is there and releases the port when it fails (issue 10 items 3, 4)."""

from __future__ import annotations

import errno
import os

import numpy as np
import pytest
import serial
from serial.serialutil import SerialException

import handctl
from handctl.drivers.bridge.framing import encode_frame
from handctl.drivers.bridge.link import describe_serial_error
from handctl.drivers.fsrband.driver import FSRBandSerial
from handctl.drivers.semglove.driver import SEMGloveSerial
from handctl.errors import DeviceNotFoundError, HandctlError
from handctl.sim import SimWorld
from handctl.sim.bridge.serial_port import EmulatedSerial
from handctl.sim.fsrband.emulator import make_fsrband_port
from handctl.sim.semglove.emulator import make_semglove_port
from handctl.types import FaultKind


def _silent_reboot(port: EmulatedSerial, now: float) -> None:
    """Reboot the bridge with the port open, its HELLO lost on the wire."""
    firmware = port.firmware
    firmware.port = None  # type: ignore[attr-defined]
    firmware.boot(now)
    firmware.port = port  # type: ignore[attr-defined]


def test_fsr_bands_recover_from_a_reboot_whose_hello_was_lost() -> None:
    # a streaming-only bridge that reboots sends nothing until START_STREAM: the host must
    # notice the silence, IDENTIFY, learn the new boot, and configure it again
    world = SimWorld(seed=1)
    port = make_fsrband_port(world, seed=1)
    bands = FSRBandSerial(port=port, clock=world.clock, silence_s=0.2)
    with bands:
        bands.set_excitation("SBw", 0.9)
        bands.read(timeout=1)
        bands.take_faults()
        t_reboot = world.now()
        _silent_reboot(port, t_reboot)
        f = bands.read(timeout=1.0)  # no DeviceTimeoutError: recovered inside the timeout
        assert f.timestamp - t_reboot < 0.2 + 0.1 + 0.01  # silence, IDENTIFY + configure, one period
        assert f.excitation_v[-1] == pytest.approx(0.9, abs=1e-3)  # re-configured, not the boot Vin
        assert f.timestamp > t_reboot
        faults = bands.take_faults()
        assert [x.kind for x in faults] == [FaultKind.BRIDGE] and "boot counter 1 -> 2" in faults[0].detail
        for _ in range(300):
            bands.read(timeout=0.1)
        assert bands.take_faults() == []  # once, not on every read
        stats = bands.link_stats()
        assert stats["reboots"] == 1 and stats["identify_probes"] == 1


def test_a_hung_bridge_is_asked_again_but_not_taken_for_a_reboot() -> None:
    world = SimWorld(seed=2)
    port = make_fsrband_port(world, seed=2)
    bands = FSRBandSerial(port=port, clock=world.clock, silence_s=0.1)
    with bands:
        bands.read(timeout=1)
        port.firmware.stall()
        with pytest.raises(handctl.errors.DeviceTimeoutError):
            bands.read(timeout=0.5)
        port.firmware.stall(False, world.now())
        bands.read(timeout=0.5)
        assert bands.take_faults() == []
        stats = bands.link_stats()
        assert stats["reboots"] == 0 and 4 <= stats["identify_probes"] <= 6  # every 0.1 s of the 0.5 s


def test_a_glove_that_reboots_silently_while_nobody_commands_it_stays_off() -> None:
    world = SimWorld(seed=4)
    port = make_semglove_port(world, seed=4)
    glove = SEMGloveSerial(port=port, clock=world.clock, silence_s=0.2, watchdog_s=2.0)
    with glove:
        glove.enable()
        glove.set_assist_level(0.6)
        world.advance(0.3)
        assert glove.read().assist_level == pytest.approx(0.6)
        _silent_reboot(port, world.now())
        faults: list = []
        state = glove.read()
        for _ in range(60):  # a monitoring loop at 100 Hz, no commands
            world.advance(0.01)
            state = glove.read()
            faults += state.faults
        kinds = [f.kind for f in faults]
        assert kinds.count(FaultKind.BRIDGE) == 1
        assert not state.enabled and not glove.is_enabled and state.assist_level == 0.0
        assert state.feedback_age_s is not None and state.feedback_age_s.max() < 0.02  # streaming again
        assert not port.firmware.enabled  # type: ignore[attr-defined]
        glove.enable()  # only the host turns assistance back on
        glove.set_assist_level(0.4)
        world.advance(0.3)
        assert glove.read().assist_level == pytest.approx(0.4)


def test_old_frames_replayed_on_the_wire_are_dropped_not_taken_for_a_reboot() -> None:
    world = SimWorld(seed=3)
    port = make_fsrband_port(world, seed=3, force_source=lambda t: np.full(12, 1.0))
    bands = FSRBandSerial(port=port, clock=world.clock)
    with bands:
        frames = [bands.read(timeout=1) for _ in range(200)]
        old = [s for s in port.log if s.type == bands.protocol.SAMPLES][10:13]
        boot = port.firmware.boots & 0xFF  # type: ignore[attr-defined]
        for s in old:  # e.g. a USB hub or a buffering adapter replaying what it held
            port._rx += encode_frame(s.type, s.seq, s.payload, boot=boot)
        more = [bands.read(timeout=1) for _ in range(50)]
        stamps = np.array([f.timestamp for f in frames + more])
        assert np.all(np.diff(stamps) > 0)  # no old sample delivered as new, no repeated stamp
        assert bands.take_faults() == []  # no spurious reboot
        stats = bands.link_stats()
        assert stats["stale"] == 3 and stats["restarts"] == 0 and stats["reboots"] == 0


# -- open() --------------------------------------------------------------------------------

class _Faulty(EmulatedSerial):  # type: ignore[misc]
    """An emulated port that raises ``SerialException`` at its ``fail_at``-th call."""

    fail_at = -1
    calls = 0

    def _step(self, what: str) -> None:
        n = type(self).calls
        type(self).calls += 1
        if n == type(self).fail_at:
            raise SerialException(f"injected failure in {what}")

    def open(self) -> None:
        self._step("open")
        super().open()

    def read(self, size: int = 1) -> bytes:
        self._step("read")
        return super().read(size)

    def write(self, data: bytes) -> int:
        self._step("write")
        return super().write(data)

    def reset_input_buffer(self) -> None:
        self._step("reset_input_buffer")
        super().reset_input_buffer()


@pytest.mark.parametrize("make", [make_fsrband_port, make_semglove_port])
def test_a_failed_open_releases_the_port_whatever_step_fails(make) -> None:  # type: ignore[no-untyped-def]
    driver_cls = FSRBandSerial if make is make_fsrband_port else SEMGloveSerial

    def attempt(fail_at: int) -> tuple[_Faulty, object]:
        world = SimWorld(seed=0)
        port = make(world)
        faulty = _Faulty(port.firmware, world.clock, name="faulty")
        _Faulty.calls, _Faulty.fail_at = 0, fail_at
        driver = driver_cls(port=faulty, clock=world.clock, connect_timeout_s=0.3)
        try:
            driver.open()
        except HandctlError as exc:
            return faulty, exc
        return faulty, driver

    _, driver = attempt(-1)
    clean_calls = _Faulty.calls
    driver.close()  # type: ignore[attr-defined]
    assert clean_calls > 5
    for step in range(clean_calls):
        port, outcome = attempt(step)
        if isinstance(outcome, HandctlError):
            assert not port.is_open, f"port left open after a failure at call {step}: {outcome}"
        else:  # a failed read or write the link recovered from (resent, reopened)
            assert port.is_open
            outcome.close()  # type: ignore[attr-defined]


def test_a_port_that_answers_with_garbage_is_not_found_and_says_what_it_heard() -> None:
    world = SimWorld(seed=0)
    port = make_fsrband_port(world)

    class Noisy(EmulatedSerial):  # type: ignore[misc]
        def reset_input_buffer(self) -> None:
            super().reset_input_buffer()
            self._rx += b"\x55\x13\x00" * 20  # a device at another baud rate, or another protocol

    noisy = Noisy(port.firmware, world.clock, name="noisy")
    port.firmware.stall()
    bands = FSRBandSerial(port=noisy, clock=world.clock, connect_timeout_s=0.2)
    with pytest.raises(DeviceNotFoundError, match=r"noisy: no HELLO within 0.2 s .*heard \d+ bytes, 0 frames, \d+ malformed"):
        bands.open()
    assert not noisy.is_open


def test_a_missing_serial_port_is_one_line_with_the_errno_once_and_a_hint() -> None:
    with pytest.raises(DeviceNotFoundError) as info:
        handctl.open_fsr("fsrband+serial:///dev/ttyACM97")
    message = str(info.value)
    assert "\n" not in message and message.count("rrno") == 0 and message.count("No such file or directory") == 1
    assert "/dev/ttyACM97" in message and "python -m serial.tools.list_ports" in message


def test_permission_denied_points_at_the_dialout_group() -> None:
    # the exception pyserial 3.5 raises from Serial.open() (serialposix.py), with its cause
    try:
        try:
            raise PermissionError(errno.EACCES, "Permission denied", "/dev/ttyUSB0")
        except OSError as msg:
            raise serial.SerialException(msg.errno, f"could not open port /dev/ttyUSB0: {msg}") from None
    except serial.SerialException as exc:
        text = describe_serial_error(exc, "/dev/ttyUSB0")
    assert text.count("Permission denied") == 1 and "Errno" not in text and "dialout" in text


def test_a_path_that_is_not_a_tty_says_so_in_one_line() -> None:
    # real pyserial on /dev/null: termios refuses it with ENOTTY inside "Could not configure port"
    with pytest.raises(DeviceNotFoundError) as info:
        handctl.open_hand("semglove+serial:///dev/null?connect_timeout_s=0.2")
    message = str(info.value)
    assert "\n" not in message and os.strerror(errno.ENOTTY) in message and "not a serial device" in message
