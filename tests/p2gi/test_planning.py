"""Finger planning against the geometry it is given, the velocity ramp and the tracker."""

from __future__ import annotations

import numpy as np
import pytest

from handctl.hands import GraspPosture, allegro_p2gi
from handctl.p2gi import FingerPlanner, ObjectTracker, VelocityRamp

PLANNER = FingerPlanner(allegro_p2gi())


def _between_digits(posture: str, c: float, finger: int) -> np.ndarray:
    """The midpoint of the thumb and ``finger`` tips at closure ``c`` along the path: an
    object there is reached by both."""
    lo, hi = PLANNER.path(GraspPosture(posture))
    tips = allegro_p2gi().kinematics.fingertips(lo + c * (hi - lo))[0]
    return np.asarray(0.5 * (tips[3] + tips[finger]))


@pytest.mark.parametrize("posture,finger,size", [("power", 1, 0.05), ("precision", 0, 0.03), ("lateral", 0, 0.015)])
def test_contacts_lie_on_the_estimated_ball(posture: str, finger: int, size: float) -> None:
    centre = _between_digits(posture, 0.7, finger)
    plan = PLANNER.plan(posture, centre, size)
    touching = np.isfinite(plan.contacts_hand_m[:, 0])
    assert touching[3], "the thumb reaches an object between its tip and the finger's"
    r = np.linalg.norm(plan.contacts_hand_m[touching] - centre, axis=1)
    np.testing.assert_allclose(r, size / 2, atol=1.5e-3)  # contact instants interpolated between samples


def test_a_bigger_object_opens_the_hand_wider_and_closes_less() -> None:
    centre = _between_digits("power", 0.7, 1)
    small = PLANNER.plan("power", centre, 0.03)
    big = PLANNER.plan("power", centre, 0.07)
    assert big.closure_at_contact[3] < small.closure_at_contact[3]
    lo, hi = PLANNER.path(GraspPosture.POWER)
    both = np.repeat(np.isfinite(big.contacts_hand_m[:, 0]) & np.isfinite(small.contacts_hand_m[:, 0]), 4)
    assert both.any() and np.all(big.q_open[both] <= small.q_open[both] + 1e-12)  # flexion grows along the path
    np.testing.assert_allclose(big.joints_at(0.0), big.q_open)
    np.testing.assert_allclose(big.joints_at(1.0), big.q_target)


def test_a_rod_axis_moves_contacts_around_the_axis() -> None:
    centre = _between_digits("power", 0.7, 1)
    plan = PLANNER.plan("power", centre, 0.05, axis_hand=(0.0, 1.0, 0.0))
    c = plan.contacts_hand_m[np.isfinite(plan.contacts_hand_m[:, 0])]
    assert len(c) >= 2
    rel = c - centre
    np.testing.assert_allclose(np.hypot(rel[:, 0], rel[:, 2]), 0.025, atol=1.5e-3)


def test_velocity_ramp_restarts_on_a_changed_decision() -> None:
    ramp = VelocityRamp(4)
    gains = [ramp.update(d) for d in ["a", "a", "a", "a", "a", "b", "b", "a"]]
    assert gains == [0.25, 0.5, 0.75, 1.0, 1.0, 0.25, 0.5, 0.25]


def test_tracker_of_a_still_object_converges_to_the_measurement_mean() -> None:
    rng = np.random.default_rng(1)
    truth = np.array([0.3, -0.1, 0.05])
    tr = ObjectTracker((0.005, 0.005, 0.005, 0.005), process_sd_m_per_sqrt_s=0.0)
    meas = truth + rng.normal(0, 0.005, size=(400, 3))
    for k, m in enumerate(meas):
        centre, size = tr.update(0.025 * k, m, 0.05 + rng.normal(0, 0.005))
    # with no process noise the filter is the running mean of the measurements
    np.testing.assert_allclose(centre, meas.mean(axis=0), atol=1e-4)
    assert size == pytest.approx(0.05, abs=0.002)


@pytest.mark.parametrize("posture,finger,size", [("power", 1, 0.05), ("precision", 0, 0.03)])
def test_the_target_presses_past_the_estimated_surface(posture: str, finger: int, size: float) -> None:
    """An object a few mm further than estimated is still reached: at the target the
    touching fingers' tips (forward kinematics, not the planner's table) are at least
    ``press_depth_m`` minus a path sample inside the estimated ball, unless fully closed."""
    centre = _between_digits(posture, 0.6, finger)
    plan = PLANNER.plan(posture, centre, size)
    lo, hi = PLANNER.path(GraspPosture(posture))
    tips = allegro_p2gi().kinematics.fingertips(plan.q_target)[0]
    tip_r = allegro_p2gi().kinematics.tip_radius_m
    for f in np.flatnonzero(np.isfinite(plan.contacts_hand_m[:, 0])):
        fully = np.allclose(plan.q_target[4 * f:4 * f + 4], hi[4 * f:4 * f + 4])
        depth = size / 2 + tip_r - float(np.linalg.norm(tips[f] - centre))
        assert fully or depth >= PLANNER.press_depth_m - 0.006, (f, depth)
