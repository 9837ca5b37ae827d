"""The executor on the fake hand: ordering, timed stops, heartbeat, cancel, errors."""

from __future__ import annotations

import math

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from handctl.errors import CommandRangeError, ConfigError
from handctl.grips import DigitCommand, ExecutorState, GripExecutor, GripStep, MotionPlan, TimedCommand, parse_step
from handctl.types import DigitMotion, HandState


class RecordingHand:
    """Wraps a real fake hand and records the commands it receives (not a mock of the executor)."""

    def __init__(self, hand, fail_on: str | None = None):
        self._hand, self.fail_on, self.log = hand, fail_on, []

    def __getattr__(self, name):
        return getattr(self._hand, name)

    def move_digit(self, digit, motion, velocity=None, duration_s=None):
        self.log.append((round(self._hand.clock.now(), 9), "move", digit, DigitMotion(motion)))
        if digit == self.fail_on:
            raise CommandRangeError(f"refusing {digit}")
        self._hand.move_digit(digit, motion, velocity, duration_s)

    def stop(self, digits=None):
        self.log.append((round(self._hand.clock.now(), 9), "stop", tuple(digits) if digits else None, None))
        self._hand.stop(digits)


def test_commands_sent_in_start_time_order_and_stopped_after_send_time(hand, world):
    step = parse_step('<Pregrasp><Digit2 iState="1" iVelocity="297" iStartTime="300" iSendTime="200"/>'
                      '<Digit1 iState="1" iVelocity="297" iStartTime="0" iSendTime="400"/>'
                      '<Digit6 iState="1" iVelocity="297" iStartTime="100" iSendTime="50"/></Pregrasp>')
    rec = RecordingHand(hand)
    report = GripExecutor(rec, world.clock).run(step)
    moves = [(t, d) for t, kind, d, _ in rec.log if kind == "move"]
    stops = [(t, d) for t, kind, d, _ in rec.log if kind == "stop"]
    assert moves == [(0.0, "thumb"), (0.1, "rotator"), (0.3, "index")]
    assert stops == [(0.15, ("rotator",)), (0.4, ("thumb",)), (0.5, ("index",))]
    assert report.state == ExecutorState.DONE and report.duration_s == pytest.approx(0.5)
    c = hand.closure()
    assert c["thumb"] == pytest.approx(0.4 / 0.99) and c["index"] == pytest.approx(0.2 / 1.02)
    assert c["rotator"] == pytest.approx(0.05 / 1.08)


def test_non_blocking_poll_and_heartbeat_keep_a_long_motion_alive(hand, world):
    # 0.9 s of motion is longer than the fake's 0.5 s watchdog: only heartbeats keep it going.
    plan = MotionPlan((TimedCommand("ring", DigitMotion.CLOSE, 297, 0.0, 0.81),))
    ex = GripExecutor(hand, world.clock, heartbeat_s=0.1, timed_motions=False)
    ex.start(plan)
    assert ex.state == ExecutorState.RUNNING
    while not ex.done:
        world.advance(0.05)
        ex.poll()
    state: HandState = hand.read()
    assert not [f for f in state.faults if f.kind.value == "watchdog"]
    assert hand.closure()["ring"] == pytest.approx(0.9, abs=0.06)  # stopped on the poll after 0.81 s


def test_cancel_stops_everything_at_once(hand, world):
    ex = GripExecutor(hand, world.clock)
    ex.start(MotionPlan((TimedCommand("index", DigitMotion.CLOSE, 297, 0.0, 1.0),
                         TimedCommand("middle", DigitMotion.CLOSE, 297, 0.5, 0.5))))
    world.advance(0.2)
    ex.poll()
    ex.cancel()
    assert ex.state == ExecutorState.CANCELLED
    world.advance(1.0)
    ex.poll()
    c = hand.closure()
    assert c["index"] == pytest.approx(0.2 / 1.02) and c["middle"] == 0.0


def test_error_from_the_hand_stops_every_digit_then_propagates(hand, world):
    rec = RecordingHand(hand, fail_on="middle")
    ex = GripExecutor(rec, world.clock)
    plan = MotionPlan((TimedCommand("index", DigitMotion.CLOSE, 297, 0.0, 1.0),
                       TimedCommand("middle", DigitMotion.CLOSE, 297, 0.3, 0.5)))
    ex.start(plan)
    world.advance(0.3)
    with pytest.raises(CommandRangeError):
        ex.poll()
    assert ex.state == ExecutorState.FAILED and "refusing middle" in ex.report().error
    assert rec.log[-1][1:3] == ("stop", None)
    world.advance(1.0)
    assert hand.closure()["index"] == pytest.approx(0.3 / 1.02)


def test_start_rejects_unknown_digits_and_double_start(hand, world):
    ex = GripExecutor(hand, world.clock)
    with pytest.raises(ConfigError, match="wrist"):
        ex.start(MotionPlan((TimedCommand("wrist", DigitMotion.CLOSE, 297, 0.0, 1.0),)))
    ex.start(MotionPlan((TimedCommand("index", DigitMotion.CLOSE, 297, 0.0, 1.0),)))
    with pytest.raises(RuntimeError, match="already running"):  # a DeviceStateError is one
        ex.start(MotionPlan())
    assert ex.next_due_s() == pytest.approx(1.0)
    with pytest.raises(ConfigError):
        GripExecutor(hand, world.clock, heartbeat_s=-1)


def test_empty_plan_is_done_immediately(hand, world):
    report = GripExecutor(hand, world.clock).run(MotionPlan())
    assert report.state == ExecutorState.DONE and report.duration_s == 0.0 and not math.isnan(report.finished_s)


@st.composite
def _steps(draw):
    cmds, busy = [], {}
    for _ in range(draw(st.integers(1, 8))):
        digit = draw(st.integers(1, 6))
        start = busy.get(digit, 0) + draw(st.integers(0, 400))
        send = draw(st.integers(1, 900))
        state = draw(st.sampled_from([DigitMotion.CLOSE, DigitMotion.OPEN]))
        cmds.append(DigitCommand(digit=digit, state=state, velocity=draw(st.integers(10, 297)), start_ms=start, send_ms=send))
        busy[digit] = start + send
    return GripStep(commands=tuple(cmds))


_BACK_TO_BACK = GripStep(commands=tuple(  # found by hypothesis: 4 ms + 5 ms lands a float hair after 9 ms
    DigitCommand(digit=1, state=DigitMotion.CLOSE, velocity=10, start_ms=s, send_ms=d)
    for s, d in ((0, 1), (1, 1), (2, 1), (3, 1), (4, 5), (9, 1))))


@settings(max_examples=25, deadline=None)
@given(_steps(), st.lists(st.floats(0, 1), min_size=6, max_size=6))
@example(_BACK_TO_BACK, [0.0] * 6)
def test_any_step_ends_where_its_timing_says(step, start):
    import handctl
    from handctl.grips.timing import DIGITS
    from handctl.sim import SimWorld

    world = SimWorld(seed=0)
    with handctl.open_hand("sim://hand", world=world) as hand:
        hand.enable()
        for d, c in zip(DIGITS, start, strict=True):
            hand._digits[d].closure = c  # place the fake's digits (test set-up of the fake, not the executor)
        report = GripExecutor(hand, world.clock).run(step)
        assert report.duration_s == pytest.approx(step.duration_ms / 1000.0)
        expected = step.final_closures(dict(zip(DIGITS, start, strict=True)))
        actual = hand.closure()
        for d in DIGITS:
            assert actual[d] == pytest.approx(expected[d], abs=1e-9)


def test_stop_at_stall_ends_a_motion_when_the_digit_reaches_its_stop(hand, world):
    """A 2 s close of the ring finger (Table 3.2: 0.90 s from open to closed) stalls at the
    stop after 0.90 s; with stop_at_stall the executor stops it within one stall poll (20 ms)
    of that and the plan ends there, while the other digit's timed motion runs its course."""
    plan = MotionPlan((TimedCommand("ring", DigitMotion.CLOSE, 297, 0.0, 2.0),
                       TimedCommand("index", DigitMotion.CLOSE, 297, 0.0, 0.51)))
    rec = RecordingHand(hand)
    report = GripExecutor(rec, world.clock, stop_at_stall=True).run(plan)
    assert report.state == ExecutorState.DONE
    assert 0.90 <= report.duration_s <= 0.90 + 0.02 + 1e-9
    stops = {d: t for t, kind, d, _ in rec.log if kind == "stop"}
    assert stops[("index",)] == pytest.approx(0.51)
    assert hand.closure()["ring"] == pytest.approx(1.0) and hand.closure()["index"] == pytest.approx(0.5)


def test_without_stop_at_stall_a_timed_motion_runs_its_full_time(hand, world):
    plan = MotionPlan((TimedCommand("ring", DigitMotion.CLOSE, 297, 0.0, 2.0),))
    assert GripExecutor(hand, world.clock).run(plan).duration_s == pytest.approx(2.0)
