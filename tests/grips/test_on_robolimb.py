"""The grips on the Robo-Limb firmware emulator through the real robolimb+can driver."""

from __future__ import annotations

import json

import pytest

import handctl
from handctl.cli.experiments.transitions import open_hand_fully
from handctl.grips import GripCategory, GripExecutor, load_library
from handctl.sim import SimWorld

LIB = load_library()


@pytest.mark.parametrize("name", list(LIB))
def test_every_grip_runs_on_the_robolimb_emulator_to_the_closures_its_files_describe(name):
    grip = LIB[name]
    world = SimWorld(seed=0)
    with handctl.open_hand("sim://robolimb", world=world) as hand:
        hand.enable()
        firmware = hand.emulator.firmware
        open_hand_fully(hand, world.clock)
        executor = GripExecutor(hand, world.clock)
        described = grip.described_closures()
        steps = ["preshape"] if grip.category == GripCategory.PASSIVE else \
            ["preshape", "close", *(["click"] if grip.click is not None else []), "open"]
        for step in steps:
            hand.clear_faults()  # every Hand latches stalls at the end stops the steps drive into
            assert executor.run(grip.steps()[step]).state.value == "done"
            world.advance(0.6)
            hand.heartbeat()
            # the firmware reads host frames every 1 ms (RoboLimbEmulator.poll_period_s): a start and
            # its stop each land up to 1 ms late, i.e. up to ~1.1e-3 of closure per motion at 297
            for digit, closure in described[step].items():
                assert firmware.closure(digit) == pytest.approx(closure, abs=2.5e-3), (step, digit)


def test_closed_loop_transitions_on_the_robolimb_use_the_listener_estimate(capsys):
    from handctl.cli import main

    args = ["preshape", "evaluate-transitions", "--hand", "sim://robolimb", "--strategy", "closed_loop",
            "--transitions", "27", "--seed", "2", "--grasping", "--json"]
    assert main(args) == 0
    result = json.loads(capsys.readouterr().out)["strategies"]["closed_loop"]
    assert result["correct_fraction"] == 1.0
    assert 0 < result["estimate_error_max"] < 0.1  # a real estimate: not exact, not far off


def test_overlapped_transitions_on_the_robolimb_are_all_correct(capsys):
    """The faster closed loop on the emulator through the real driver: every transition of a
    seeded sequence ends within tolerance of its target, judged on the emulator's truth."""
    from handctl.cli import main

    args = ["preshape", "evaluate-transitions", "--hand", "sim://robolimb", "--strategy", "overlapped",
            "--transitions", "27", "--seed", "4", "--json"]
    assert main(args) == 0
    data = json.loads(capsys.readouterr().out)
    result = data["strategies"]["overlapped"]
    assert data["judged_on"] == "simulated truth"
    assert result["correct_fraction"] == 1.0 and result["transitions"] == 27
    assert 0 < result["estimate_error_max"] < 0.1
