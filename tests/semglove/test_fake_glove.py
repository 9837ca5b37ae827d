"""sim://hand/glove: fingertip force with assistance and payload, the ramping watchdog."""

import numpy as np
import pytest

import handctl
from handctl.errors import CommandRangeError, NotEnabledError, UnsupportedCommandError
from handctl.sim import SimWorld
from handctl.types import FaultKind


def glove_holding(mass_kg: float, seed: int = 0):  # type: ignore[no-untyped-def]
    world = SimWorld(seed=seed)
    world.extensions["grasp_object"] = lambda t: (True, mass_kg)
    glove = handctl.open_hand("sim://hand/glove?watchdog_s=0.5&ramp_per_s=1", world=world)
    glove.enable()
    return world, glove


def test_fingertip_force_rises_with_assistance_and_with_payload() -> None:
    forces = {}
    for mass in (1.2, 3.4):
        for level in (0.0, 0.6):
            world, glove = glove_holding(mass)
            glove.set_assist_level(level)
            world.advance(0.4)  # several actuator time constants
            forces[mass, level] = float(glove.read().force_n.sum())
    assert forces[1.2, 0.6] > forces[1.2, 0.0] + 10 and forces[3.4, 0.0] > forces[1.2, 0.0] + 15
    assert forces[3.4, 0.6] > forces[3.4, 0.0]


def test_watchdog_ramps_assistance_down_and_reports_it() -> None:
    world, glove = glove_holding(2.3)
    glove.set_assist_level(0.8)
    world.advance(0.45)
    assert glove.read().assist_level == pytest.approx(0.8, abs=0.05)
    world.advance(0.25)  # watchdog expired at 0.5 s: ramping at 1 / s
    state = glove.read()
    assert [f.kind for f in state.faults] == [FaultKind.WATCHDOG]
    assert 0.5 < state.assist_level < 0.78
    world.advance(1.0)
    assert glove.read().assist_level == 0.0


def test_heartbeats_keep_the_assistance() -> None:
    world, glove = glove_holding(2.3)
    glove.set_assist_level(0.5)
    for _ in range(20):
        world.advance(0.1)
        glove.heartbeat()
    state = glove.read()
    assert state.assist_level == pytest.approx(0.5, abs=1e-3) and not state.faults


def test_out_of_range_and_wrong_mode_commands_raise() -> None:
    _, glove = glove_holding(1.2)
    with pytest.raises(CommandRangeError, match="outside"):
        glove.set_assist_level(1.2)
    with pytest.raises(UnsupportedCommandError):
        glove.close_all()
    assert glove.read().assist_level == 0.0
    glove.close()


def test_no_object_no_force() -> None:
    world = SimWorld(seed=1)
    glove = handctl.open_hand("sim://hand/glove", world=world)
    glove.enable()
    glove.set_assist_level(1.0)
    world.advance(0.3)
    assert np.all(glove.read().force_n < 0.3)


def test_a_tripped_glove_refuses_a_late_command_until_enabled_again() -> None:
    """Like the real bridge: after the watchdog trips, the next command (even one that is
    the first call after the stall) is refused until enable() is called again."""
    world = SimWorld(seed=0)
    glove = handctl.open_hand("sim://hand/glove?watchdog_s=0.2", world=world)
    glove.enable()
    glove.set_assist_level(0.6)
    world.advance(1.0)  # the loop stalled; nobody read the glove
    with pytest.raises(NotEnabledError):
        glove.set_assist_level(0.6)
    state = glove.read()
    assert not state.enabled and [f.kind for f in state.faults] == [FaultKind.WATCHDOG]
    glove.enable()
    glove.set_assist_level(0.3)
    assert glove.read().enabled
