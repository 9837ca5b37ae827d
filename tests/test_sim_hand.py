"""The fake hand's dynamics and safety behaviour."""

import math

import numpy as np
import pytest

import handctl
from handctl.errors import CommandRangeError, NotEnabledError, SafetyFaultError, UnsupportedCommandError
from handctl.sim import SimWorld
from handctl.sim.fakes.hand import V_MAX, V_MIN
from handctl.types import DigitMotion, DigitStatus, FaultKind


@pytest.fixture
def world() -> SimWorld:
    return SimWorld(seed=3)


def _hand(world: SimWorld, **q: object) -> handctl.Hand:
    query = "&".join(f"{k}={v}" for k, v in q.items())
    hand = handctl.open_hand("sim://hand" + (f"?{query}" if query else ""), world=world)
    hand.enable()
    return hand


def test_full_close_takes_the_table_3_2_time(world: SimWorld) -> None:
    hand = _hand(world, watchdog_s=5)
    hand.move_digit("index", DigitMotion.CLOSE, 297)
    world.advance(0.51)  # index closes fully in 1.02 s at velocity 297
    idx = hand.read().digit("index")
    assert hand.read().closure[idx] == pytest.approx(0.5, abs=1e-9)
    world.advance(0.6)
    state = hand.read()
    # the end stop is a stall as on the Robo-Limb: the digit is stopped and the stall latched
    assert state.closure[idx] == 1.0 and state.status[idx] == DigitStatus.STOPPED
    assert [(f.kind, f.digit) for f in state.latched] == [(FaultKind.STALL, "index")]
    assert state.latched[0].timestamp == pytest.approx(1.02)


def test_speed_scales_with_velocity(world: SimWorld) -> None:
    hand = _hand(world, watchdog_s=5)
    hand.move_digit("ring", DigitMotion.CLOSE, 297 / 2)
    world.advance(0.9)  # ring: 0.9 s at full speed, so half speed reaches half closure
    assert hand.read().closure[hand.read().digit("ring")] == pytest.approx(0.5, abs=1e-9)


def test_timed_motion_stops_by_itself(world: SimWorld) -> None:
    hand = _hand(world, watchdog_s=5)
    hand.move_digit("middle", DigitMotion.CLOSE, 297, duration_s=0.255)
    world.advance(1.0)
    state = hand.read()
    i = state.digit("middle")
    assert state.closure[i] == pytest.approx(0.255 / 1.02, abs=1e-9)
    assert state.status[i] == DigitStatus.STOPPED


def test_watchdog_stops_every_digit_and_reports(world: SimWorld) -> None:
    hand = _hand(world, watchdog_s=0.3)
    hand.close_all()
    world.advance(0.1)
    hand.heartbeat()  # loop alive at 0.1 s: the watchdog now expires at 0.4 s
    world.advance(1.0)
    state = hand.read()
    assert all(s == DigitStatus.STOPPED for s in state.status)
    assert [f.kind for f in state.faults] == [FaultKind.WATCHDOG]
    assert state.faults[0].timestamp == pytest.approx(0.4)
    # every digit moved for exactly 0.4 s
    assert state.closure[state.digit("index")] == pytest.approx(0.4 / 1.02)
    assert hand.read().faults == ()  # events are reported once...
    assert [f.kind for f in hand.read().latched] == [FaultKind.WATCHDOG]  # ...the latch on every read
    assert not hand.read().enabled  # a watchdog trip disables the hand
    with pytest.raises(NotEnabledError):
        hand.move_digit("index", DigitMotion.CLOSE, 297)
    hand.enable()  # enabling again acknowledges the trip
    assert hand.read().latched == () and hand.read().enabled


def test_obstacle_stalls_the_digit_and_is_reported(world: SimWorld) -> None:
    world.obstacles["index"] = 0.4
    hand = _hand(world, watchdog_s=5)
    hand.move_digit("index", DigitMotion.CLOSE, 297)
    world.advance(1.0)
    state = hand.read()
    i = state.digit("index")
    assert state.closure[i] == pytest.approx(0.4)
    assert state.status[i] == DigitStatus.STOPPED  # stopped at the obstacle, not pushed on
    assert [(f.kind, f.digit) for f in state.faults] == [(FaultKind.STALL, "index")]
    assert state.faults[0].timestamp == pytest.approx(0.4 * 1.02)
    assert state.latched == state.faults
    with pytest.raises(SafetyFaultError, match="clear_faults"):
        hand.move_digit("index", DigitMotion.CLOSE, 297)
    hand.close_all()  # skips the stalled digit
    world.advance(0.1)
    assert hand.read().closure[i] == pytest.approx(0.4)
    del world.obstacles["index"]
    hand.clear_faults(["index"])
    assert hand.read().latched == ()
    hand.move_digit("index", DigitMotion.CLOSE, 297)
    world.advance(0.1)
    assert hand.read().closure[i] > 0.4


def test_current_signature(world: SimWorld) -> None:
    hand = _hand(world, watchdog_s=5)
    assert np.all(hand.read().current_a == 0.0)  # rest: zero current
    hand.move_digit("thumb", DigitMotion.CLOSE, 297)
    world.advance(0.02)
    inrush = hand.read().current_a[0]
    world.advance(0.3)
    running = hand.read().current_a[0]
    assert inrush > 2 * running > 0


def test_commands_need_enable_and_valid_ranges(world: SimWorld) -> None:
    hand = handctl.open_hand("sim://hand", world=world)
    with pytest.raises(NotEnabledError):
        hand.close_all()
    hand.enable()
    with pytest.raises(CommandRangeError, match=r"\[10, 297\]"):
        hand.move_digit("index", DigitMotion.CLOSE, 400)
    with pytest.raises(UnsupportedCommandError, match="digit_velocity"):
        hand.set_assist_level(0.5)
    with pytest.raises(CommandRangeError, match="unknown digit"):
        hand.stop(["pinky"])
    assert hand.read().closure.max() == 0.0  # nothing moved


def test_close_stops_the_hand(world: SimWorld) -> None:
    hand = _hand(world, watchdog_s=5)
    hand.close_all()
    world.advance(0.2)
    before = hand.read().closure.copy()
    hand.close()
    assert not hand.is_open and world.hand is None
    hand.open()
    world.advance(0.5)
    np.testing.assert_allclose(hand.read().closure, before)


def test_two_hands_in_one_world_need_names(world: SimWorld) -> None:
    with handctl.open_hand("sim://hand", world=world):
        with pytest.raises(ValueError, match="name"):
            handctl.open_hand("sim://hand", world=world)
        with handctl.open_hand("sim://hand?name=left", world=world) as left:
            assert set(world.hands) == {"hand", "left"} and left.is_open


def test_query_pattern_does_not_change_the_result() -> None:
    """Exact integration: reading often or rarely gives the same closure."""
    results = []
    for reads in (1, 50):
        w = SimWorld(seed=0)
        hand = _hand(w, watchdog_s=5)
        hand.close_all(150)
        for i in range(reads):
            w.clock.advance_to(0.7 * (i + 1) / reads)  # type: ignore[attr-defined]
            hand.read()
        results.append(hand.read().closure)
    np.testing.assert_array_equal(results[0], results[1])
    assert not math.isnan(results[0][0])


@pytest.mark.parametrize("late_call", ["heartbeat", "command", "stop"])
def test_watchdog_expiry_survives_a_late_heartbeat_or_command(world: SimWorld, late_call: str) -> None:
    """Nobody reads during the stall: the next call must not rewrite the past as if the
    watchdog had been refreshed in time."""
    hand = _hand(world, watchdog_s=0.3)
    hand.move_digit("index", DigitMotion.CLOSE, 297)
    world.advance(1.0)
    if late_call == "heartbeat":
        hand.heartbeat()
    elif late_call == "command":
        with pytest.raises(NotEnabledError):  # the trip disabled the hand
            hand.move_digit("middle", DigitMotion.CLOSE, 297)
    else:
        hand.stop(["middle"])
    state = hand.read()
    assert state.closure[state.digit("index")] == pytest.approx(0.3 / 1.02)
    assert [f.kind for f in state.faults] == [FaultKind.WATCHDOG]


@pytest.mark.parametrize("late", ["heartbeat", "command"])
def test_a_late_heartbeat_or_command_does_not_undo_a_watchdog_lapse(world: SimWorld, late: str) -> None:
    hand = _hand(world, watchdog_s=0.3)
    hand.move_digit("index", DigitMotion.CLOSE, 297)
    world.advance(1.0)  # the loop hung for 1 s with nothing reading the hand...
    if late == "heartbeat":  # ...then comes back
        hand.heartbeat()
    else:
        with pytest.raises(NotEnabledError):  # the trip disabled the hand
            hand.move_digit("ring", DigitMotion.OPEN, 297)
    state = hand.read()
    assert [f.kind for f in state.faults] == [FaultKind.WATCHDOG]
    assert state.faults[0].timestamp == pytest.approx(0.3)
    assert state.closure[state.digit("index")] == pytest.approx(0.3 / 1.02)


def test_state_and_faults_print_as_names(world: SimWorld) -> None:
    world.obstacles["index"] = 0.4
    hand = _hand(world, watchdog_s=5)
    hand.move_digit("index", DigitMotion.CLOSE, 297)
    world.advance(0.2)
    text = repr(hand.read())
    assert "index=CLOSING" in text and "thumb=STOPPED" in text
    world.advance(0.5)
    state = hand.read()
    assert state.status_names()[1] == "STOPPED" and str(DigitStatus.STALLED_CLOSED) == "STALLED_CLOSED"
    assert "latched=[stall (index) at 0.408 s: index stalled closing against an obstacle" in repr(state)


def _state_bytes(s: object) -> tuple:  # type: ignore[type-arg]
    return (s.timestamp, s.status.tobytes(), s.current_a.tobytes(), s.closure.tobytes(),  # type: ignore[attr-defined]
            s.feedback_age_s.tobytes(), s.enabled, repr(s.faults), repr(s.latched))  # type: ignore[attr-defined]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_idle_fast_path_is_the_full_integration(seed: int) -> None:
    # reference: the fake integrating and stall-checking every digit on every call
    from handctl.cli.experiments.core_reference import ReferenceSimHand
    from handctl.sim.fakes.hand import SimHand

    def run(kind: type[SimHand]) -> list[tuple]:  # type: ignore[type-arg]
        world = SimWorld(seed=seed)
        world.obstacles["index"] = 0.4
        script = np.random.default_rng(100 + seed)
        out = []
        with kind(world=world) as hand:
            hand.enable()
            for _ in range(400):
                world.advance(float(script.choice([0.005, 0.02, 0.13, 0.7])))  # 0.7 s: the watchdog lapses
                action, velocity = int(script.integers(8)), float(script.uniform(V_MIN, V_MAX))
                try:
                    if action == 0:
                        hand.close_all()
                    elif action == 1:
                        hand.open_all(velocity)
                    elif action == 2:
                        hand.move_digit("thumb", DigitMotion.CLOSE, duration_s=0.05)
                    elif action == 3:
                        hand.clear_faults()
                    else:
                        hand.heartbeat()
                except NotEnabledError:  # the watchdog disabled it meanwhile
                    out.append(("not enabled", world.now()))
                    hand.enable()
                except SafetyFaultError as e:  # driven again into a latched stall
                    out.append(("refused", world.now(), str(e)))
                out.append(_state_bytes(hand.read()))
        return out

    assert run(SimHand) == run(ReferenceSimHand)
