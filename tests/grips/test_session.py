"""The pre-grasp session on fakes: vision -> pre-shape -> close -> open -> release."""

from __future__ import annotations

import json

import pytest

import handctl
from handctl.cli.experiments.transitions import open_hand_fully
from handctl.grips import load_library
from handctl.grips.session import PreshapeSession, SessionState
from handctl.grips.transitions import targets_of
from handctl.sim import SimWorld
from handctl.triggers import KeyboardEMGSimulator
from handctl.vision import GripMapping, PregraspSelector, available_decoders, make_decoder

pytest.importorskip("segno")
from handctl.sim.qr_scene import QRScene, ViewConditions

pytestmark = pytest.mark.skipif(not available_decoders(), reason="no QR decoder installed")
LIB = load_library()


@pytest.fixture
def rig():
    world = SimWorld(seed=11)
    shown = {"payload": None}
    QRScene(lambda t: (shown["payload"], ViewConditions(distance_m=0.15))).attach(world)
    with handctl.open_hand("sim://hand", world=world) as hand, \
            handctl.open_camera("sim://camera?width=320&height=240&fps=10", world=world) as cam:
        hand.enable()
        open_hand_fully(hand, world.clock)
        keys = KeyboardEMGSimulator(world.clock)
        session = PreshapeSession(hand, PregraspSelector(cam, make_decoder("auto"), GripMapping.from_library(LIB)),
                                  keys, LIB, world.clock)
        yield world, hand, keys, session, shown


def _closures(hand):
    return hand.closure()


def test_full_cycle_of_a_two_step_grip(rig):
    world, hand, keys, session, shown = rig
    session.run_for(0.5)
    assert session.state == SessionState.VISION
    shown["payload"] = "4"  # keys: standard precision pinch opened
    session.run_for(2.0)
    assert session.state == SessionState.READY and session.grip.name == "standard_pinch_opened"
    goal = targets_of(LIB["standard_pinch_opened"])
    assert all(abs(_closures(hand)[d] - v) < 1e-6 for d, v in goal.items())
    world.obstacles.update({"thumb": 0.7, "index": 0.7})
    keys.press("s")
    session.run_for(2.0)
    assert session.state == SessionState.HOLDING
    assert _closures(hand)["thumb"] == pytest.approx(0.7) and _closures(hand)["middle"] == 0.0
    shown["payload"] = "1"  # a cup glimpsed while holding the keys: ignored
    session.run_for(0.5)
    assert session.state == SessionState.HOLDING and session.grip.name == "standard_pinch_opened"
    keys.press("a")
    session.run_for(2.0)
    world.obstacles.clear()
    assert session.state in (SessionState.PRESHAPING, SessionState.READY)
    kinds = [e.kind for e in session.events]
    assert kinds[:5] == ["recognised", "preshaped", "closed", "released", "recognised"]
    session.run_for(2.0)
    assert session.grip.name == "cylindrical" and session.state == SessionState.READY


def test_passive_grip_ignores_close_and_triple_step_clicks(rig):
    world, hand, keys, session, shown = rig
    shown["payload"] = "8"  # plate: open palm, passive
    session.run_for(2.5)
    assert session.grip.name == "open_palm" and session.state == SessionState.READY
    keys.press("s")
    session.run_for(0.3)
    assert session.state == SessionState.READY and session.events[-1].kind == "ignored"
    shown["payload"] = "5"  # mouse, triple-step
    session.run_for(2.5)
    assert session.grip.name == "mouse" and session.state == SessionState.READY
    index_before = _closures(hand)["index"]
    keys.press("s")
    session.run_for(1.5)
    assert session.state == SessionState.HOLDING and _closures(hand)["index"] == pytest.approx(index_before)
    world.obstacles["index"] = index_before + 0.08  # the mouse button
    keys.press("s")
    session.run_for(0.3)
    assert session.state == SessionState.CLICKING
    session.run_for(1.5)
    assert session.state == SessionState.HOLDING and session.events[-1].kind == "clicked"
    keys.press("a")
    session.run_for(1.5)
    assert session.state == SessionState.READY and session.events[-1].kind == "released"


def test_demo_preshape_json(capsys):
    from handctl.cli import main

    assert main(["demo", "preshape", "--seed", "2", "--camera", "320x240", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["trials"] == 9 and sorted(t["object"] for t in data["per_trial"]) == sorted(
        g.object for g in LIB.with_objects())
    assert data["recognition_accuracy"] == 1.0 and data["task_success"] == 1.0
    assert 1.0 < data["prompt_to_recognition_s_mean"] < data["prompt_to_preshape_s_mean"] < 5.0


def test_example_session_runs_on_fakes():
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[2] / "examples" / "qr_preshape_session.py"
    out = subprocess.run([sys.executable, str(script), "--seconds", "11", "--seed", "0"], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    events = [(e["event"], e["grip"]) for e in json.loads(out.stdout)["events"] if e["event"] != "ignored"]
    assert events[:4] == [("recognised", "standard_pinch_opened"), ("preshaped", "standard_pinch_opened"),
                          ("recognised", "cylindrical"), ("preshaped", "cylindrical")]
    assert ("closed", "cylindrical") in events and ("released", "cylindrical") in events


class _BrokenTrigger:
    """A trigger whose device fails (an EMG amplifier unplugged mid-grasp)."""

    def poll(self):
        from handctl.errors import DeviceError

        raise DeviceError("EMG amplifier disconnected")


def test_an_error_outside_the_executor_still_stops_every_digit(rig):
    from handctl.errors import DeviceError

    world, hand, keys, session, shown = rig
    shown["payload"] = "4"
    session.run_for(2.0)
    assert session.state == SessionState.READY
    keys.press("s")
    session.run_for(0.1)
    assert session.state == SessionState.CLOSING
    session.trigger = _BrokenTrigger()
    with pytest.raises(DeviceError):
        session.step()
    assert session.state == SessionState.FAILED
    frozen = _closures(hand)
    world.advance(1.0)
    assert _closures(hand) == frozen  # nothing kept moving after the failure
