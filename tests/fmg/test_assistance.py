"""Proportional grasp assistance (Eq. 11-12) on the fake SEM Glove."""

import math

import numpy as np
import pytest

import handctl
from handctl.errors import CommandRangeError, UnsupportedCommandError
from handctl.fmg.assistance import GraspAssistant
from handctl.fmg.classifier import CLOSE, GRASP, OPEN, REST
from handctl.sim import SimWorld

ELBOW = [0, 1]


def glove():  # type: ignore[no-untyped-def]
    world = SimWorld(seed=0)
    hand = handctl.open_hand("sim://hand/glove", world=world)
    hand.enable()
    return world, hand


def rms(sbe_total: float) -> np.ndarray:
    return np.array([sbe_total / 2, sbe_total / 2, 9.0])  # channel 2 (wrist) must not count


def test_baseline_is_the_mean_of_the_detection_window_and_the_one_before() -> None:
    world, hand = glove()
    a = GraspAssistant(hand, elbow_channels=ELBOW, gain_per_v=0.2)
    assert a.update(rms(2.0), CLOSE, 0.0).commanded is None  # classify mode: nothing commanded
    step = a.update(rms(3.0), GRASP, 0.1)
    assert a.mode == "assist" and step.baseline_v == pytest.approx(2.5)
    assert step.requested == pytest.approx((3.0 - 2.5) * 0.2)
    step = a.update(rms(5.0), REST, 0.2)  # rest keeps assisting, on the same baseline
    assert step.commanded == pytest.approx((5.0 - 2.5) * 0.2) and not step.saturated
    world.advance(0.45)  # three actuator time constants, inside the 0.5 s watchdog
    assert hand.read().assist_level == pytest.approx(0.5, abs=0.025)
    step = a.update(rms(4.0), OPEN, 0.3)  # open hands control back to classification
    assert a.mode == "classify" and step.commanded == 0.0 and math.isnan(step.baseline_v)


def test_out_of_range_requests_are_saturated_explicitly_and_reported() -> None:
    _, hand = glove()
    a = GraspAssistant(hand, elbow_channels=ELBOW, gain_per_v=1.0)
    a.update(rms(1.0), GRASP, 0.0)
    high = a.update(rms(4.0), REST, 0.1)
    assert high.requested == pytest.approx(3.0) and high.commanded == 1.0 and high.saturated
    low = a.update(rms(0.5), REST, 0.2)
    assert low.requested == pytest.approx(-0.5) and low.commanded == 0.0 and low.saturated
    assert a.saturated_steps == 2


def test_refuse_mode_releases_and_raises() -> None:
    world, hand = glove()
    a = GraspAssistant(hand, elbow_channels=ELBOW, gain_per_v=1.0, out_of_range="refuse")
    a.update(rms(1.0), GRASP, 0.0)
    a.update(rms(1.5), REST, 0.1)
    with pytest.raises(CommandRangeError, match="outside the hand's range"):
        a.update(rms(4.0), REST, 0.2)
    world.advance(1.0)
    assert hand.read().assist_level == pytest.approx(0.0, abs=1e-6) and a.mode == "classify"


def test_a_broken_sensor_never_reaches_the_glove() -> None:
    _, hand = glove()
    a = GraspAssistant(hand, elbow_channels=ELBOW)
    a.update(rms(1.0), GRASP, 0.0)
    with pytest.raises(CommandRangeError, match="not finite"):
        a.update(np.array([np.inf, 1.0, 1.0]), REST, 0.1)
    assert a.mode == "classify"  # released, like a refused u
    # a glitch at the very grasp detection must not poison every later window either
    a.update(np.array([np.nan, 1.0, 1.0]), CLOSE, 0.2)
    with pytest.raises(CommandRangeError, match="not finite"):
        a.update(np.array([np.nan, 1.0, 1.0]), GRASP, 0.3)
    a.update(rms(1.0), CLOSE, 0.4)
    step = a.update(rms(1.2), GRASP, 0.5)
    assert a.mode == "assist" and step.baseline_v == pytest.approx(1.1) and step.commanded is not None


def test_a_disabled_glove_is_refused_before_the_loop_starts() -> None:
    from handctl.errors import NotEnabledError

    hand = handctl.open_hand("sim://hand/glove", world=SimWorld(seed=0))
    with pytest.raises(NotEnabledError):
        GraspAssistant(hand, elbow_channels=ELBOW)


def test_a_hand_without_assist_force_is_refused() -> None:
    hand = handctl.open_hand("sim://hand", world=SimWorld(seed=0))
    with pytest.raises(UnsupportedCommandError, match="assist-force"):
        GraspAssistant(hand, elbow_channels=ELBOW)
