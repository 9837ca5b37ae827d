"""RoboLimbHand end to end against the firmware emulator on a virtual bus, with faults."""

from __future__ import annotations

import numpy as np
import pytest

from handctl.drivers.robolimb import codec
from handctl.errors import CommandRangeError, DeviceError, NotEnabledError, SafetyFaultError
from handctl.types import DigitMotion, DigitStatus, FaultKind

from .conftest import Rig, make_rig

DIGITS = ("thumb", "index", "middle", "ring", "little", "rotator")


def kinds(state: object, kind: FaultKind) -> list[str | None]:
    return [f.digit for f in state.faults if f.kind == kind]  # type: ignore[attr-defined]


def test_serial_number_read_at_open(rig: Rig) -> None:
    assert rig.hand.info.serial_number == "TB01234"
    assert rig.hand.request_serial_number() == "TB01234"


def test_timed_motion_stops_on_its_own_without_blocking(rig: Rig) -> None:
    t0 = rig.clock.now()
    rig.hand.move_digit("index", DigitMotion.CLOSE, 297, duration_s=0.4)
    assert rig.clock.now() == t0  # the call returned at once
    rig.run(0.2)
    mid = rig.hand.read()
    assert mid.status[1] == DigitStatus.CLOSING and mid.current_a[1] > 0
    rig.run(0.4)
    state = rig.hand.read()
    assert state.status[1] == DigitStatus.STOPPED and state.current_a[1] == 0
    # 0.4 s of 1.02 s full travel, give or take the 1 ms command latency of the emulator
    assert rig.firmware.closure("index") == pytest.approx(0.4 / 1.02, abs=0.005)
    # the listener estimate in HandState follows within a feedback period or two
    assert state.closure[1] == pytest.approx(rig.firmware.closure("index"), abs=0.03)
    assert np.all(state.feedback_age_s < 0.025)


def test_commands_refused_until_enabled() -> None:
    r = make_rig()
    with r.hand:
        with pytest.raises(NotEnabledError):
            r.hand.move_digit("index", DigitMotion.CLOSE)
        with pytest.raises(NotEnabledError):
            r.hand.quick_grip(codec.QuickGrip.LATERAL)
        r.hand.stop()  # always accepted while open
    r.stop()


def test_watchdog_stops_every_digit_when_the_loop_dies(rig: Rig) -> None:
    rig.hand.close_all()
    rig.run(0.1)  # the controlling loop runs...
    killed_at = rig.clock.now()  # ...and dies here: no commands, no heartbeats from now on
    watchdog_s = rig.hand.config.watchdog_s
    bound = watchdog_s + rig.hand.config.service_period_s
    rig.clock.advance_to(killed_at + watchdog_s - 0.01)
    assert all(rig.firmware.digits[d].motion == DigitMotion.CLOSE for d in DIGITS)  # not before its time
    rig.clock.advance_to(killed_at + bound + rig.emulator.poll_period_s)  # + the emulator's 1 ms poll
    assert all(rig.firmware.digits[d].motion == DigitMotion.STOP for d in DIGITS)
    state = rig.hand.read()
    watchdog = [f for f in state.faults if f.kind == FaultKind.WATCHDOG]
    assert len(watchdog) == 1 and killed_at + watchdog_s < watchdog[0].timestamp <= killed_at + bound + 1e-9
    closures = {d: rig.firmware.closure(d) for d in DIGITS}
    assert all(0 < c < 1 for c in closures.values())  # stopped mid-travel, not at the end stops
    rig.run(0.5, heartbeat=False)
    assert {d: rig.firmware.closure(d) for d in DIGITS} == closures
    assert all(s == DigitStatus.STOPPED for s in rig.hand.read().status)


def test_watchdog_after_a_crashed_controller_thread(rig: Rig) -> None:
    import threading

    died: list[BaseException] = []

    def controller() -> None:
        try:
            rig.hand.move_digit("ring", DigitMotion.CLOSE, 100)
            rig.hand.heartbeat()
            raise RuntimeError("controller bug")  # the loop dies with the digit moving
        except RuntimeError as exc:
            died.append(exc)

    worker = threading.Thread(target=controller)
    worker.start()
    worker.join()
    assert died
    assert rig.firmware.closure("ring") == 0.0
    rig.clock.advance(rig.hand.config.watchdog_s + 0.01)
    assert rig.firmware.digits["ring"].motion == DigitMotion.STOP
    assert 0 < rig.firmware.closure("ring") < 0.5 * 297 / 100


def test_heartbeat_keeps_a_long_motion_alive(rig: Rig) -> None:
    rig.hand.move_digit("thumb", DigitMotion.CLOSE, 100)  # slow: 0.99 s x 297 / 100 ~ 2.9 s
    rig.run(1.5)
    state = rig.hand.read()
    assert not kinds(state, FaultKind.WATCHDOG) and state.status[0] == DigitStatus.CLOSING


def test_feedback_loss_is_reported_within_the_bound_and_the_digit_stopped(rig: Rig) -> None:
    rig.hand.move_digit("middle", DigitMotion.CLOSE, 297)
    rig.run(0.1)
    rig.firmware.faults.mute_digits.add("middle")
    muted_at = rig.clock.now()
    rig.run(0.2)
    state = rig.hand.read()
    lost = [f for f in state.faults if f.kind == FaultKind.FEEDBACK_LOST]
    assert [f.digit for f in lost] == ["middle"]
    # last frame came at most one period before muting; detection within bound + service period
    assert lost[0].timestamp <= muted_at + rig.hand.config.feedback_timeout_s + 0.005 + 1e-9
    assert state.status[2] == DigitStatus.UNKNOWN and np.isnan(state.current_a[2])
    assert rig.firmware.digits["middle"].motion == DigitMotion.STOP
    with pytest.raises(SafetyFaultError):
        rig.hand.move_digit("middle", DigitMotion.OPEN)
    rig.hand.clear_faults(["middle"])  # still silent: the loss cannot be acknowledged away
    assert [f.kind for f in rig.hand.read().latched_for("middle")] == [FaultKind.FEEDBACK_LOST]
    rig.firmware.faults.mute_digits.clear()
    rig.run(0.1)
    state = rig.hand.read()
    assert state.status[2] == DigitStatus.STOPPED and state.latched_for("middle")  # latched until acknowledged
    with pytest.raises(SafetyFaultError, match="clear_faults"):
        rig.hand.move_digit("middle", DigitMotion.OPEN)
    rig.hand.clear_faults(["middle"])
    rig.hand.move_digit("middle", DigitMotion.OPEN)  # feedback is back and acknowledged: accepted again


def test_stall_is_reported_stopped_and_not_driven_further(rig: Rig) -> None:
    rig.firmware.set_obstacle("index", 0.4)
    rig.hand.move_digit("index", DigitMotion.CLOSE, 297)
    rig.run(0.8)
    state = rig.hand.read()
    assert kinds(state, FaultKind.STALL) == ["index"]
    assert rig.firmware.digits["index"].motion == DigitMotion.STOP  # the driver sent a stop
    assert rig.firmware.closure("index") == pytest.approx(0.4)
    with pytest.raises(SafetyFaultError, match="stalled"):
        rig.hand.move_digit("index", DigitMotion.CLOSE)
    assert rig.hand.stalled() == {"index": DigitMotion.CLOSE}
    rig.hand.move_digit("index", DigitMotion.OPEN, duration_s=0.1)  # away from the stall is fine
    rig.run(0.3)
    rig.hand.move_digit("index", DigitMotion.CLOSE, duration_s=0.3)
    rig.run(0.5)
    assert rig.hand.stalled() == {"index": DigitMotion.CLOSE}  # pressed against the obstacle again
    rig.firmware.set_obstacle("index", None)  # the object is taken away...
    rig.hand.clear_faults(["index"])  # ...and the user says so
    rig.hand.move_digit("index", DigitMotion.CLOSE, duration_s=0.2)
    rig.run(0.4)
    assert rig.firmware.closure("index") > 0.5


def test_send_errors_are_retried_then_raised(rig: Rig) -> None:
    rig.bus.fail_sends = rig.hand.config.send_retries  # fails twice, the third attempt goes through
    rig.hand.move_digit("ring", DigitMotion.CLOSE)
    rig.run(0.05)
    assert rig.firmware.digits["ring"].motion == DigitMotion.CLOSE
    rig.bus.fail_sends = rig.hand.config.send_retries + 1
    with pytest.raises(DeviceError, match="3 attempts"):
        rig.hand.move_digit("ring", DigitMotion.OPEN)
    assert kinds(rig.hand.read(), FaultKind.BUS_ERROR) == [None]


def test_bus_off_surfaces_as_faults_and_errors_and_close_still_works() -> None:
    r = make_rig()
    r.hand.open()
    r.hand.enable()
    r.hand.move_digit("little", DigitMotion.CLOSE)
    r.run(0.1)
    r.emulator.set_bus_off()
    with pytest.raises(DeviceError):
        r.hand.move_digit("thumb", DigitMotion.CLOSE)
    r.run(0.2)
    state = r.hand.read()
    assert set(kinds(state, FaultKind.FEEDBACK_LOST)) == set(DIGITS)
    assert all(s == DigitStatus.UNKNOWN for s in state.status)
    r.hand.close()  # tries to stop everything, reports, does not raise
    assert not r.hand.is_open
    r.stop()


def test_close_stops_every_digit_even_when_not_enabled() -> None:
    r = make_rig()
    r.hand.open()
    r.hand.enable()
    r.hand.close_all()
    r.run(0.1)
    r.hand._is_enabled = False  # a motion left over from a crashed session
    r.hand.close()
    stops = [(i, d) for i, d in r.bus.sent if 0x101 <= i <= 0x106 and d[1] == 0]
    assert {i for i, _ in stops} == set(range(0x101, 0x107))
    r.clock.advance(0.01)
    assert all(r.firmware.digits[d].motion == DigitMotion.STOP for d in DIGITS)
    r.stop()


def test_corrupt_feedback_is_a_fault_not_a_crash(rig: Rig) -> None:
    rig.firmware.faults.corrupt_rate = 0.3
    rig.hand.move_digit("thumb", DigitMotion.CLOSE, duration_s=0.3)
    rig.run(0.4)
    state = rig.hand.read()
    assert len(kinds(state, FaultKind.CORRUPT_FRAME)) > 5
    # the good frames still got through: the thumb's motion was seen and estimated
    assert state.closure[0] == pytest.approx(rig.firmware.closure("thumb"), abs=0.05)
    assert rig.firmware.closure("thumb") > 0.25


def test_delayed_feedback_lags_the_state(rig: Rig) -> None:
    rig.firmware.faults.delay_s = 0.04
    rig.run(0.2)
    rig.hand.move_digit("index", DigitMotion.CLOSE, duration_s=0.5)
    rig.run(0.03)
    assert rig.hand.read().status[1] == DigitStatus.STOPPED  # the news is still on its way
    rig.run(0.06)
    state = rig.hand.read()
    assert state.status[1] == DigitStatus.CLOSING and not kinds(state, FaultKind.FEEDBACK_LOST)


def test_dropped_feedback_still_tracks_the_motion(rig: Rig) -> None:
    rig.firmware.faults.drop_rate = 0.2
    rig.hand.move_digit("ring", DigitMotion.CLOSE, duration_s=0.6)
    rig.run(1.2)
    state = rig.hand.read()
    assert state.closure[3] == pytest.approx(rig.firmware.closure("ring"), abs=0.06)


def test_silent_hand_is_lost_on_every_digit(rig: Rig) -> None:
    rig.run(0.2)
    rig.firmware.faults.silent = True  # stops responding altogether
    rig.run(0.2)
    assert set(kinds(rig.hand.read(), FaultKind.FEEDBACK_LOST)) == set(DIGITS)


def test_open_all_sequences_the_rotator_after_the_thumb(rig: Rig) -> None:
    for d in DIGITS:
        rig.firmware.set_closure(d, 1.0)
    rig.hand.open_all()
    rig.run(0.1)
    assert rig.firmware.digits["thumb"].motion == DigitMotion.OPEN
    assert rig.firmware.digits["rotator"].motion == DigitMotion.STOP  # waits for the thumb to clear
    rig.run(rig.hand.config.rotator_delay_s)
    assert rig.firmware.digits["rotator"].motion == DigitMotion.OPEN
    rig.run(1.5)
    assert all(rig.firmware.closure(d) == 0.0 for d in DIGITS)
    assert rig.hand.rotator_edge


def test_quick_grip_and_grip_request(rig: Rig) -> None:
    rig.hand.quick_grip(codec.QuickGrip.LATERAL)
    assert rig.hand.request_grip() == codec.QuickGrip.LATERAL
    rig.run(1.5)
    assert rig.firmware.closure("index") == 1.0
    rig.hand.move_digit("index", DigitMotion.OPEN, duration_s=0.2)  # ignored by the firmware in a quick grip
    rig.run(0.4)
    assert rig.firmware.closure("index") == 1.0
    rig.hand.quick_grip(codec.QuickGrip.NORMAL)
    rig.hand.move_digit("index", DigitMotion.OPEN, duration_s=0.2)
    rig.run(0.4)
    assert rig.firmware.closure("index") < 1.0
    with pytest.raises(CommandRangeError):
        rig.hand.quick_grip(0x04)


def test_left_aligned_current_option() -> None:
    from handctl.clock import SimClock
    from handctl.drivers.robolimb.driver import RoboLimbConfig, RoboLimbHand
    from handctl.sim.robolimb.bus import RoboLimbEmulator

    clock = SimClock()
    emu = RoboLimbEmulator(clock, alignment="left").start()
    buses = [emu.host_bus(), emu.host_bus()]
    right = RoboLimbHand(RoboLimbConfig(interface="virtual", channel=emu.channel), bus=buses[0], clock=clock)
    left = RoboLimbHand(RoboLimbConfig(interface="virtual", channel=emu.channel, current_alignment="left"),
                        bus=buses[1], clock=clock)
    with right, left:
        left.enable()
        left.move_digit("index", DigitMotion.CLOSE, duration_s=0.3)
        clock.advance(0.2)
        left.heartbeat()
        good, bad = left.read(), right.read()
    assert 0.02 < good.current_a[1] < 0.12
    # read with the wrong alignment, the shifted word has bits beyond the 12-bit field: decoded
    # (tolerantly) but counted, and logged once, so the misconfiguration shows
    assert right.unexpected_feedback_bits()["index"] > 0 and left.unexpected_feedback_bits()["index"] == 0
    assert bad.status[1] == DigitStatus.CLOSING
    for bus in buses:
        bus.shutdown()
    emu.stop()


def test_same_seed_same_session() -> None:
    def session(seed: int) -> list[bytes]:
        r = make_rig(seed)
        out = []
        with r.hand:
            r.hand.enable()
            r.hand.move_digit("thumb", DigitMotion.CLOSE, duration_s=0.5)
            r.hand.move_digit("index", DigitMotion.CLOSE, 200, duration_s=0.7)
            for _ in range(50):
                r.run(0.02)
                s = r.hand.read()
                out.append(s.current_a.tobytes() + s.closure.tobytes())
        r.stop()
        return out

    assert session(3) == session(3)
    assert session(3) != session(4)


def test_urls_pick_interface_channel_and_options() -> None:
    import handctl
    from handctl.errors import ConfigError

    hand = handctl.open_hand("robolimb+can://slcan/%2Fdev%2FttyACM0?watchdog_s=0.2", do_not_open=True)
    assert (hand.config.interface, hand.config.channel, hand.config.bitrate) == ("slcan", "/dev/ttyACM0", 1_000_000)
    assert hand.config.watchdog_s == 0.2 and hand.info.backend == "robolimb+can://slcan//dev/ttyACM0"
    pcan = handctl.open_hand("robolimb+can://pcan/PCAN_USBBUS1", do_not_open=True)
    assert pcan.config.channel == "PCAN_USBBUS1" and not pcan.is_open
    for bad in ("robolimb+can://pcan/PCAN_USBBUS1?watchdog=1", "robolimb+can://pcan", "robolimb+can://pcan/X?bitrate=-1"):
        with pytest.raises(ConfigError):
            handctl.open_hand(bad, do_not_open=True)


def test_watchdog_also_covers_a_quick_grip_in_motion(rig: Rig) -> None:
    rig.hand.quick_grip(codec.QuickGrip.LATERAL)
    rig.run(rig.hand.config.watchdog_s + 0.1, heartbeat=False)
    state = rig.hand.read()
    assert kinds(state, FaultKind.WATCHDOG) == [None]
    assert 0 < rig.firmware.closure("index") < 1  # stopped before the grip completed
    assert rig.firmware.digits["index"].motion == DigitMotion.STOP
