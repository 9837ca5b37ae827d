"""The real semglove+serial driver end to end against the emulated bridge on a pyserial port."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import handctl
from handctl.drivers.semglove.codec import GloveLayout, SEMGloveProtocol
from handctl.drivers.semglove.driver import SEMGloveSerial
from handctl.errors import (
    CommandRangeError,
    ConfigError,
    DeviceError,
    DeviceTimeoutError,
    NotEnabledError,
    SafetyFaultError,
    UnsupportedCommandError,
)
from handctl.sim import SimWorld
from handctl.sim.bridge.serial_port import EmulatedSerial, WireFaults
from handctl.sim.semglove.emulator import make_semglove_port
from handctl.types import DigitMotion, DigitStatus, FaultKind

PROTO = SEMGloveProtocol()


def _glove(faults=None, force=None, **options) -> tuple[SEMGloveSerial, EmulatedSerial, SimWorld]:
    world = SimWorld(seed=5)
    fw = {k: options.pop(k) for k in ("layout", "slew_per_s") if k in options}
    port = make_semglove_port(world, faults=faults, force_source=force, seed=5, **fw)
    return SEMGloveSerial(port=port, clock=world.clock, **options), port, world


def _kinds(state) -> list[FaultKind]:
    return [f.kind for f in state.faults]


def test_assist_level_and_fingertip_forces_follow_the_command() -> None:
    glove, port, world = _glove(force=lambda t, level: np.array([10.0, 6.0, 5.0]) * level)
    with glove:
        s = glove.read(timeout=1)
        assert s.digits == ("thumb", "index", "middle") and not s.enabled and s.assist_level == 0.0
        glove.enable()
        glove.set_assist_level(0.6)
        world.advance(0.3)  # slew 4 / s: 0.6 reached after 0.15 s
        s = glove.read()
        assert s.enabled and s.assist_level == pytest.approx(0.6)
        assert s.force_n == pytest.approx([6.0, 3.6, 3.0], abs=1e-3)
        assert s.status.tolist() == [DigitStatus.STOPPED] * 3
        assert s.feedback_age_s is not None and np.all(s.feedback_age_s < 0.011)
        glove.set_assist_level(0.2)
        world.advance(0.05)
        s = glove.read()
        assert 0.2 < s.assist_level < 0.6 and s.status.tolist() == [DigitStatus.OPENING] * 3


def test_out_of_range_and_wrong_mode_commands_raise_and_send_nothing() -> None:
    glove, port, _ = _glove()
    with glove:
        with pytest.raises(NotEnabledError):
            glove.set_assist_level(0.5)
        glove.enable()
        sent = len(port.host_written)
        for bad in (1.01, -0.01, math.nan, math.inf):
            with pytest.raises(CommandRangeError):
                glove.set_assist_level(bad)
        with pytest.raises(UnsupportedCommandError):
            glove.move_digit("index", DigitMotion.CLOSE)
        assert len(port.host_written) == sent


def test_device_range_comes_from_the_bridge_and_its_refusal_raises() -> None:
    glove, port, _ = _glove(layout=GloveLayout(max_level_permille=600))
    with glove:
        assert glove.info.limits["assist_level"] == (0.0, 0.6)
        glove.enable()
        with pytest.raises(CommandRangeError):
            glove.set_assist_level(0.7)
        # the bridge's own check: a firmware whose range shrank after HELLO refuses the level
        port.firmware.glove = GloveLayout(max_level_permille=300)
        with pytest.raises(CommandRangeError, match="refused"):
            glove.set_assist_level(0.5)
        assert port.firmware.commanded == 0.0


def test_a_bridge_that_clamps_the_level_on_its_own_is_not_silent() -> None:
    glove, port, world = _glove()
    firmware = port.firmware
    original = firmware._command

    def clamping(frame, now):
        # a firmware that caps the level at 400 permille yet acknowledges OK
        if frame.type == PROTO.SET_ASSIST and PROTO.decode_set_assist(frame.payload) > 400:
            frame = type(frame)(frame.type, frame.seq, PROTO.encode_set_assist(400))
        return original(frame, now)

    firmware._command = clamping
    with glove:
        glove.enable()
        glove.set_assist_level(0.3)
        with pytest.raises(CommandRangeError, match="applied 400"):
            glove.set_assist_level(0.7)


def test_a_ramp_too_fast_for_the_wire_is_a_config_error() -> None:
    # 1000 / ramp_down_s permille/s travels in a u16: 0.01 s would not fit at enable()
    with pytest.raises(ConfigError):
        handctl.open_hand("sim://semglove?ramp_down_s=0.01")
    with pytest.raises(ValueError, match="ramp_down_s"):
        SEMGloveSerial(port=make_semglove_port(SimWorld(seed=0)), ramp_down_s=0.01)


def test_a_second_driver_on_a_bridge_that_did_not_reboot_connects_at_once() -> None:
    # a new host process starts its sequence at 0 again: the bridge must not drop its
    # first frames as repeats of the previous host's last ones
    world = SimWorld(seed=0)
    port = make_semglove_port(world)
    with SEMGloveSerial(port=port, clock=world.clock) as first:
        first.enable()
    start = world.now()
    with SEMGloveSerial(port=port, clock=world.clock) as second:
        assert world.now() - start < 0.1  # one IDENTIFY answered, not six resent
        second.enable()
        second.set_assist_level(0.3)
    assert port.firmware._decoder.stats.duplicates == 0


def test_watchdog_ramps_assistance_to_zero_when_commands_stop() -> None:
    glove, port, world = _glove(watchdog_s=0.5, ramp_down_s=0.5)
    with glove:
        glove.enable()
        glove.set_assist_level(0.8)
        t_cmd = world.clock.now()
        levels, trip_states = [], []
        for _ in range(120):  # 1.2 s, reading but never commanding
            world.advance(0.01)
            s = glove.read()
            levels.append((s.timestamp, s.assist_level))
            if FaultKind.WATCHDOG in _kinds(s):
                trip_states.append(s)
        assert port.firmware.trips == [pytest.approx(t_cmd + 0.5)]
        assert len(trip_states) == 1 and not trip_states[0].enabled
        t = np.array([a for a, _ in levels])
        lv = np.array([b for _, b in levels])
        held = lv[(t > t_cmd + 0.2) & (t < t_cmd + 0.5)]  # slew 4 / s: 0.8 reached 0.2 s after the command
        assert held.size > 20 and np.all(held == pytest.approx(0.8))
        ramp = lv[t > t_cmd + 0.5]
        assert np.all(np.diff(ramp) <= 1e-9)  # monotone release
        # 0.8 at 2 / s (full scale in 0.5 s) reaches zero 0.4 s after the trip
        assert lv[(t > t_cmd + 0.5 + 0.405)].max() == 0.0
        assert lv[(t > t_cmd + 0.5 + 0.1) & (t < t_cmd + 0.5 + 0.11)] == pytest.approx(0.6, abs=0.011)
        assert not glove.is_enabled
        with pytest.raises(NotEnabledError):
            glove.set_assist_level(0.5)
        glove.enable()  # a fresh enable resumes
        glove.set_assist_level(0.5)
        world.advance(0.2)
        assert glove.read().assist_level == pytest.approx(0.5)


def test_heartbeats_keep_the_watchdog_quiet() -> None:
    glove, port, world = _glove(watchdog_s=0.3)
    with glove:
        glove.enable()
        glove.set_assist_level(0.4)
        for _ in range(20):  # 2 s with a heartbeat every 0.1 s
            world.advance(0.1)
            glove.heartbeat()
            s = glove.read()
            assert FaultKind.WATCHDOG not in _kinds(s)
        assert s.assist_level == pytest.approx(0.4) and s.enabled and port.firmware.trips == []


def test_host_watchdog_releases_a_bridge_whose_own_watchdog_failed() -> None:
    glove, port, world = _glove(watchdog_s=0.2)
    with glove:
        glove.enable()
        glove.set_assist_level(0.5)
        port.firmware.watchdog_s = math.inf  # firmware fault: its watchdog never fires
        seen = []
        for _ in range(100):
            world.advance(0.01)
            seen += _kinds(glove.read())
        assert FaultKind.WATCHDOG in seen and not glove.is_enabled
        assert any(f.type == PROTO.DISABLE for f in port.firmware.commands)
        world.advance(0.5)
        assert glove.read().assist_level == 0.0


def test_host_watchdog_releases_a_bridge_it_no_longer_hears() -> None:
    # the bridge's transmit path died (no states, no ACKs) and its watchdog failed; the
    # host cannot see it assist, but its own loop is overdue: it must still send DISABLE
    glove, port, world = _glove(watchdog_s=0.2)
    with glove:
        glove.enable()
        glove.set_assist_level(0.5)
        world.advance(0.1)
        glove.read()
        port.firmware.watchdog_s = math.inf
        port.faults = WireFaults(drop_p=1.0)  # every device-to-host frame is damaged
        seen = []
        for _ in range(60):
            world.advance(0.01)
            seen += _kinds(glove.read())
        assert FaultKind.WATCHDOG in seen and not glove.is_enabled
        assert any(f.type == PROTO.DISABLE for f in port.firmware.commands)
        world.advance(0.5)
        port.firmware.service(world.now())
        assert port.firmware.applied == 0.0 and not port.firmware.enabled


def test_host_watchdog_never_lets_a_refused_release_escape_read() -> None:
    from handctl.drivers.bridge.codec import AckStatus

    glove, port, world = _glove(watchdog_s=0.2)
    with glove:
        glove.enable()
        glove.set_assist_level(0.5)
        firmware = port.firmware
        firmware.watchdog_s = math.inf  # its watchdog never fires...
        original = firmware._command
        # ...and it answers the release with NOT_ENABLED (a confused firmware)
        firmware._command = lambda frame, now: ((AckStatus.NOT_ENABLED, 0) if frame.type == PROTO.SET_ASSIST
                                                else original(frame, now))
        seen = []
        for _ in range(100):
            world.advance(0.01)
            seen += _kinds(glove.read())  # must not raise out of the host watchdog
        assert FaultKind.WATCHDOG in seen and not glove.is_enabled
        assert any(f.type == PROTO.DISABLE for f in firmware.commands)


def test_corrupt_bytes_are_skipped_reported_and_every_good_frame_is_used() -> None:
    glove, port, world = _glove(faults=WireFaults(corrupt_p=0.2, drop_p=0.1, duplicate_p=0.05), ack_timeout_s=0.02)
    with glove:
        glove.enable()
        faults = []
        for i in range(300):
            world.advance(0.01)
            try:
                glove.set_assist_level(0.3 + 0.2 * (i % 2))
            except DeviceTimeoutError:
                pass  # every ACK copy lost: a typed error, the loop carries on
            s = glove.read()
            faults += _kinds(s)
        good = port.deliverable()
        assert glove.link.decoder.stats.frames == len(good)  # every good frame, and nothing else
        states = [x for x in good if x.type == PROTO.STATE]
        newest = PROTO.decode_state(states[-1].payload, GloveLayout())
        assert s.assist_level == newest.applied_permille / 1000
        assert np.array_equal(np.rint(s.force_n * 1000), newest.force_mn)
        assert FaultKind.CORRUPT_FRAME in faults
        assert glove.link.decoder.stats.rejected > 50


def test_unplug_disables_and_replug_needs_a_fresh_enable() -> None:
    glove, port, world = _glove()
    with glove:
        glove.enable()
        glove.set_assist_level(0.6)
        world.advance(0.2)
        glove.read()
        port.unplug()
        world.advance(0.05)
        s = glove.read()
        assert FaultKind.BUS_ERROR in _kinds(s)
        with pytest.raises(DeviceError):
            glove.set_assist_level(0.6)
        with pytest.raises(DeviceError, match="heartbeat"):
            glove.heartbeat()  # a loop that only holds the level must learn it too
        world.advance(0.2)
        s = glove.read()
        assert s.status.tolist() == [DigitStatus.UNKNOWN] * 3
        port.replug()
        world.advance(0.3)
        s = glove.read()
        assert s.feedback_age_s is not None and s.feedback_age_s.max() < 0.05
        assert not s.enabled and s.assist_level == 0.0 and not glove.is_enabled
        assert glove.link_stats()["reconnects"] == 1
        with pytest.raises(NotEnabledError):
            glove.set_assist_level(0.6)
        glove.enable()
        glove.set_assist_level(0.6)
        world.advance(0.3)
        assert glove.read().assist_level == pytest.approx(0.6)


def test_stalled_bridge_reports_lost_feedback_once_and_commands_time_out() -> None:
    glove, port, world = _glove()
    with glove:
        glove.enable()
        glove.set_assist_level(0.3)
        world.advance(0.1)
        glove.read()
        port.firmware.stall()
        seen = []
        for _ in range(30):
            world.advance(0.01)
            s = glove.read()
            seen += _kinds(s)
        assert seen.count(FaultKind.FEEDBACK_LOST) == 1
        assert s.status.tolist() == [DigitStatus.UNKNOWN] * 3 and s.feedback_age_s.min() > 0.1
        with pytest.raises(DeviceTimeoutError):
            glove.set_assist_level(0.4)
        port.firmware.stall(False, world.clock.now())
        world.advance(0.05)
        assert glove.read().status.tolist() != [DigitStatus.UNKNOWN] * 3


def test_sim_url_runs_the_real_driver() -> None:
    with handctl.open_hand("sim://semglove?seed=1") as glove:
        assert isinstance(glove, SEMGloveSerial) and glove.info.backend == "sim://semglove"
        glove.enable()
        glove.set_assist_level(0.5)
        glove.clock.sleep(0.3)
        s = glove.read()
        assert s.assist_level == pytest.approx(0.5) and s.force_n is not None and s.force_n.min() > 1.0


def test_a_grasp_model_registered_on_the_world_drives_sim_semglove() -> None:
    world = SimWorld(seed=0)
    world.extensions["semglove_force_source"] = lambda t, level: np.array([2.0, 1.0, 0.5]) + 10.0 * level
    with handctl.open_hand("sim://semglove", world=world) as glove:
        glove.enable()
        glove.set_assist_level(0.25)
        world.advance(0.2)
        s = glove.read()
    assert s.force_n == pytest.approx([4.5, 3.5, 3.0], abs=1e-3)


def test_unplug_while_waiting_for_an_ack_raises_instead_of_hanging() -> None:
    glove, port, world = _glove()
    with glove:
        glove.enable()
        world.advance(0.05)
        glove.read()
        port.firmware.stall()  # the ACK will not come...
        world.clock.call_later(0.05, port.unplug)  # ...and the cable goes while we wait
        with pytest.raises(DeviceError, match="lost"):
            glove.set_assist_level(0.5)
        assert FaultKind.BUS_ERROR in _kinds(glove.read())


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 2**16), corrupt=st.floats(0, 0.3), drop=st.floats(0, 0.2), dup=st.floats(0, 0.2))
def test_property_a_lossy_link_only_ever_shows_states_the_bridge_sent(seed: int, corrupt: float, drop: float, dup: float) -> None:
    world = SimWorld(seed=seed)
    port = make_semglove_port(world, faults=WireFaults(corrupt, drop, dup), seed=seed)
    with SEMGloveSerial(port=port, clock=world.clock, connect_timeout_s=5.0, ack_timeout_s=0.02) as glove:
        sent_levels = set()
        for i in range(60):
            world.advance(0.01)
            try:
                if not glove.is_enabled:
                    glove.enable()
                glove.set_assist_level(0.1 * (i % 7))
            except (DeviceTimeoutError, NotEnabledError):
                pass  # typed errors only; the loop carries on
            s = glove.read()
            sent_levels |= {PROTO.decode_state(x.payload, GloveLayout()).applied_permille
                            for x in port.deliverable(PROTO.STATE)}
            assert round(s.assist_level * 1000) in sent_levels
        assert glove.link.decoder.stats.frames == len(port.deliverable())


def test_stop_releases_and_disable_ramps_down_and_unpowers() -> None:
    glove, port, world = _glove(ramp_down_s=0.5)
    with glove:
        glove.enable()
        glove.set_assist_level(0.8)
        world.advance(0.3)
        glove.stop(["index"])  # one actuator: any finger's stop releases the glove
        world.advance(0.3)
        assert glove.read().assist_level == 0.0 and glove.is_enabled
        glove.set_assist_level(0.8)
        world.advance(0.3)
        glove.disable()
        with pytest.raises(NotEnabledError):
            glove.set_assist_level(0.5)
        world.advance(0.2)
        s = glove.read()
        assert s.assist_level == pytest.approx(0.4, abs=0.011) and not s.enabled  # 2 / s release
        world.advance(0.3)
        assert glove.read().assist_level == 0.0 and not port.firmware.enabled


def test_a_bridge_that_reboots_by_itself_leaves_the_hand_disabled() -> None:
    glove, port, world = _glove()
    with glove:
        glove.enable()
        glove.set_assist_level(0.5)
        world.advance(0.2)
        glove.read()
        port.firmware.boot(world.clock.now())
        world.advance(0.05)
        s = glove.read()
        assert not s.enabled and not glove.is_enabled and s.assist_level == 0.0
        assert _kinds(s).count(FaultKind.BRIDGE) == 1
        with pytest.raises(NotEnabledError):
            glove.set_assist_level(0.5)


def test_a_reboot_whose_hello_was_lost_is_still_noticed() -> None:
    glove, port, world = _glove()
    with glove:
        glove.enable()
        glove.set_assist_level(0.5)
        world.advance(0.2)
        glove.read()
        firmware = port.firmware
        firmware.port = None  # the HELLO after this boot never reaches the host
        firmware.boot(world.now())
        firmware.port = port
        with pytest.raises(NotEnabledError):
            glove.set_assist_level(0.5)  # its ACK carries the bridge's new boot counter
        world.advance(0.05)
        s = glove.read()
        assert _kinds(s).count(FaultKind.BRIDGE) == 1
        assert not s.enabled and s.assist_level == 0.0
        assert s.feedback_age_s is not None and s.feedback_age_s.max() < 0.05  # streaming again
        glove.enable()
        glove.set_assist_level(0.5)
        world.advance(0.3)
        s = glove.read()
        assert s.assist_level == pytest.approx(0.5) and s.feedback_age_s.max() < 0.05


def test_a_command_after_an_unseen_trip_is_a_safety_fault() -> None:
    glove, port, world = _glove(watchdog_s=0.2)
    with glove:
        glove.enable()
        glove.set_assist_level(0.5)
        world.advance(0.5)  # the bridge trips; the driver has not read a state since
        with pytest.raises(SafetyFaultError, match="watchdog"):
            glove.set_assist_level(0.5)
        assert not glove.is_enabled
        s = glove.read()
        assert FaultKind.WATCHDOG in _kinds(s)


def test_a_sensor_fault_is_reported_once_while_it_lasts() -> None:
    glove, port, world = _glove()
    with glove:
        port.firmware.sensor_fault = True
        seen = []
        for _ in range(20):
            world.advance(0.01)
            seen += _kinds(glove.read())
        assert seen.count(FaultKind.SENSOR) == 1


def test_damaged_commands_never_set_a_level_nobody_asked_for() -> None:
    glove, port, world = _glove(ack_timeout_s=0.01)
    port.host_faults = WireFaults(corrupt_p=0.4, drop_p=0.2)
    asked = {0.0}
    with glove:
        glove.enable()
        for i in range(80):
            level = round(0.05 * (i % 15), 2)
            asked.add(level)
            try:
                glove.set_assist_level(level)
            except (DeviceTimeoutError, NotEnabledError):
                if not glove.is_enabled:
                    glove.enable()
            assert round(port.firmware.commanded, 3) in asked
            world.advance(0.01)
            glove.read()
    assert port.host_damaged > 20
