"""One scripted fault sequence on every Hand backend: the latch rule is the same everywhere.

The script a user would write once on ``sim://hand`` (drive into an obstacle, see the
stall, acknowledge it, reverse; let the watchdog trip, see it, resume) runs unchanged on
every Hand backend, and the observable outcomes are compared across backends: the fault
kinds reported and latched, which commands are refused, and where the digit ends up.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

import handctl
from handctl.clock import SimClock
from handctl.errors import NotEnabledError, SafetyFaultError
from handctl.sim import SimWorld
from handctl.types import CommandMode, DigitMotion, FaultKind, HandState

_channels = itertools.count()


@dataclass
class Bench:
    hand: Any
    clock: SimClock
    set_obstacle: Callable[[str, float | None], None]
    truth: Callable[[str], float]

    def run(self, seconds: float, *, heartbeat: bool = True) -> list[HandState]:
        """A 50 Hz loop for ``seconds``: read (and refresh the watchdog), like a controller."""
        states = []
        for _ in range(round(seconds / 0.02)):
            self.clock.advance(0.02)
            if heartbeat:
                self.hand.heartbeat()
            states.append(self.hand.read())
        return states


def _sim_hand() -> Iterator[Bench]:
    world = SimWorld(seed=0)
    with handctl.open_hand("sim://hand", world=world) as hand:
        def set_obstacle(d: str, c: float | None) -> None:
            if c is None:
                world.obstacles.pop(d, None)
            else:
                world.obstacles[d] = c
        yield Bench(hand, world.clock, set_obstacle, lambda d: hand.closure()[d])  # type: ignore[arg-type]


def _sim_robolimb() -> Iterator[Bench]:
    world = SimWorld(seed=0)
    with handctl.open_hand("sim://robolimb", world=world) as hand:
        fw = hand.emulator.firmware  # type: ignore[attr-defined]
        yield Bench(hand, world.clock, fw.set_obstacle, fw.closure)  # type: ignore[arg-type]


def _robolimb_can() -> Iterator[Bench]:
    from handctl.sim.robolimb.bus import RoboLimbEmulator

    clock = SimClock()
    emulator = RoboLimbEmulator(clock, channel=f"conformance-faults-{next(_channels)}").start()
    try:
        with handctl.open_hand(f"robolimb+can://virtual/{emulator.channel}", clock=clock) as hand:
            fw = emulator.firmware
            yield Bench(hand, clock, fw.set_obstacle, fw.closure)
    finally:
        emulator.stop()


def _glove() -> Iterator[Bench]:
    world = SimWorld(seed=0)
    with handctl.open_hand("sim://hand/glove", world=world) as hand:
        yield Bench(hand, world.clock, lambda d, c: None, lambda d: hand.level)  # type: ignore[attr-defined]


def _allegro() -> Iterator[Bench]:
    world = SimWorld(seed=0)
    with handctl.open_hand("sim://hand/allegro?max_velocity_rad_s=0.5", world=world) as hand:
        yield Bench(hand, world.clock, lambda d, c: None, lambda d: hand.closure()[d])  # type: ignore[attr-defined]


def _semglove() -> Iterator[Bench]:
    world = SimWorld(seed=0)
    with handctl.open_hand("sim://semglove", world=world) as hand:
        yield Bench(hand, world.clock, lambda d, c: None, lambda d: 0.0)


VELOCITY = {"sim://hand": _sim_hand, "sim://robolimb": _sim_robolimb, "robolimb+can": _robolimb_can}
EVERY_HAND = {**VELOCITY, "sim://hand/glove": _glove, "sim://hand/allegro": _allegro, "sim://semglove": _semglove}


def _kinds(states: list[HandState]) -> list[tuple[str, str | None]]:
    return [(f.kind.value, f.digit) for s in states for f in s.faults if f.latching]


def _refused(fn: Callable[[], Any]) -> str:
    try:
        fn()
    except SafetyFaultError as exc:
        return "refused: " + ("clear_faults" if "clear_faults" in str(exc) else str(exc))
    except NotEnabledError:
        return "not enabled"
    return "accepted"


def stall_script(b: Bench) -> dict[str, Any]:
    """Drive into an obstacle, stall, acknowledge, drive on, reverse."""
    hand, out = b.hand, {}
    hand.enable()
    b.set_obstacle("index", 0.4)
    hand.move_digit("index", DigitMotion.CLOSE, 297)
    states = b.run(1.0)
    last = states[-1]
    out["events"] = _kinds(states)
    out["latched"] = [(f.kind.value, f.digit, f.motion) for f in last.latched]
    out["latched_on_every_read_after"] = all(s.stalled("index", DigitMotion.CLOSE) for s in states[-10:])
    out["at_obstacle"] = round(b.truth("index"), 2)
    out["close_again"] = _refused(lambda: hand.move_digit("index", DigitMotion.CLOSE, 297))
    hand.close_all()  # accepted: the stalled digit is skipped, the others close
    b.run(0.2)
    out["index_after_close_all"] = round(b.truth("index"), 2)
    hand.stop()
    b.set_obstacle("index", None)  # the object is taken away...
    hand.clear_faults(["index"])  # ...and the user acknowledges the stall
    out["latched_after_ack"] = [(f.kind.value, f.digit) for f in hand.read().latched if f.digit == "index"]
    out["close_after_ack"] = _refused(lambda: hand.move_digit("index", DigitMotion.CLOSE, 297, duration_s=0.2))
    b.run(0.4)
    out["closed_further"] = b.truth("index") > 0.5
    out["reverse"] = _refused(lambda: hand.move_digit("index", DigitMotion.OPEN, 297))
    states = b.run(1.5)
    out["reopened"] = round(b.truth("index"), 2)
    out["stalled_open"] = states[-1].stalled("index", DigitMotion.OPEN)
    return out


def _start_motion(hand: Any) -> Callable[[], None]:
    modes = hand.info.command_modes
    if CommandMode.DIGIT_VELOCITY in modes:
        return lambda: hand.move_digit("index", DigitMotion.CLOSE, 30)  # slow: still moving at the trip
    if CommandMode.JOINT_POSITION in modes:
        lo, hi = np.array([hand.info.limit(j) for j in hand.info.joints]).T
        return lambda: hand.set_joint_positions(lo + 0.9 * (hi - lo))
    return lambda: hand.set_assist_level(0.5)


def watchdog_script(b: Bench) -> dict[str, Any]:
    """Start a motion, let the loop hang, see the trip, resume."""
    hand, out = b.hand, {}
    start = _start_motion(hand)
    hand.enable()
    start()
    states = b.run(1.5, heartbeat=False)
    out["events"] = [k for k, _ in _kinds(states)].count("watchdog")
    out["latched"] = [(f.kind.value, f.digit) for f in states[-1].latched if f.kind == FaultKind.WATCHDOG]
    out["latched_on_every_read_after"] = all(s.latched_for(None) for s in states[-5:])
    out["enabled"] = hand.is_enabled
    out["command"] = _refused(start)
    hand.enable()  # enabling again acknowledges a fault of the whole hand
    out["latched_after_enable"] = [f.kind.value for f in hand.read().latched if f.kind == FaultKind.WATCHDOG]
    out["command_after_enable"] = _refused(start)
    hand.clear_faults()
    return out


@pytest.fixture(scope="module")
def stall_outcomes() -> dict[str, dict[str, Any]]:
    results = {}
    for name, make in VELOCITY.items():
        gen = make()
        results[name] = stall_script(next(gen))
        gen.close()
    return results


@pytest.mark.parametrize("backend", list(VELOCITY))
def test_the_stall_script_behaves_as_on_sim_hand(backend: str, stall_outcomes: dict[str, dict[str, Any]]) -> None:
    got = stall_outcomes[backend]
    # the facts the latch rule promises, stated independently of any backend
    assert got["events"][0] == ("stall", "index")
    assert got["latched"] == [("stall", "index", DigitMotion.CLOSE)]
    assert got["latched_on_every_read_after"]
    assert got["at_obstacle"] == 0.4 and got["index_after_close_all"] == 0.4
    assert got["close_again"] == "refused: clear_faults"
    assert got["latched_after_ack"] == [] and got["close_after_ack"] == "accepted" and got["closed_further"]
    assert got["reverse"] == "accepted" and got["reopened"] == 0.0 and got["stalled_open"]
    assert got == stall_outcomes["sim://hand"]  # and every observable outcome is the fake's


@pytest.mark.parametrize("backend", list(EVERY_HAND))
def test_the_watchdog_script_behaves_alike_on_every_hand(backend: str) -> None:
    gen = EVERY_HAND[backend]()
    got = watchdog_script(next(gen))
    gen.close()
    assert got == {
        "events": 1, "latched": [("watchdog", None)], "latched_on_every_read_after": True, "enabled": False,
        "command": "not enabled", "latched_after_enable": [], "command_after_enable": "accepted",
    }
