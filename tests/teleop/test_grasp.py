"""The grasp: close above a threshold, hold with a grip proportional to the force, release
below a lower threshold (hysteresis); on the real simulated hands, not a mock."""

from __future__ import annotations

import numpy as np
import pytest

import handctl
from handctl.errors import ConfigError
from handctl.sim import SimWorld
from handctl.teleop import GraspController


def _hand(url: str) -> handctl.interfaces.Hand:
    hand = handctl.open(url, world=SimWorld(seed=1))
    hand.enable()
    return hand


def test_noise_around_the_threshold_does_not_chatter() -> None:
    hand = _hand("sim://hand/glove")
    g = GraspController(hand, close_above_n=5.0, open_below_n=3.0)
    rng = np.random.default_rng(0)
    # rise to 5.5 N and hover there with +-1.2 N noise: crosses 5 N often, never falls under 3 N
    forces = list(np.linspace(0, 5.5, 20)) + list(5.5 + rng.uniform(-1.2, 1.2, 200)) + list(np.linspace(5.5, 0, 20))
    events = [e.kind for i, f in enumerate(forces) if (e := g.update(float(f), 0.05 * i)) is not None]
    assert events == ["grasp", "release"]
    # without hysteresis (a single 5 N threshold) the same signal would toggle many times
    toggles = np.sum(np.diff((np.array(forces) > 5.0).astype(int)) != 0)
    assert toggles > 20
    hand.close()


def test_assist_level_is_proportional_to_the_force_while_holding() -> None:
    hand = _hand("sim://hand/glove?watchdog_s=5&ramp_per_s=1")
    lo, hi = hand.info.limit("assist_level")
    g = GraspController(hand, close_above_n=5.0, open_below_n=3.0, full_force_n=20.0)
    g.update(2.0, 0.0)
    hand.clock.advance(3.0)  # the glove ramps at 1 / s, then settles with tau 0.15 s
    assert hand.read().assist_level == pytest.approx(lo, abs=1e-6)  # not holding: no assistance
    for f in (6.0, 10.0, 15.0, 4.0, 25.0):
        g.update(f, 0.0)
        hand.clock.advance(3.0)
        assert g.holding
        assert hand.read().assist_level == pytest.approx(lo + (hi - lo) * min(1.0, f / 20.0), abs=1e-6)
    g.update(2.9, 0.0)
    hand.clock.advance(3.0)
    assert not g.holding and hand.read().assist_level == pytest.approx(lo, abs=1e-6)
    hand.close()


def test_joint_position_hand_closes_in_proportion_and_reopens() -> None:
    hand = _hand("sim://hand/allegro")
    info = hand.info
    lo = np.array([info.limits[j][0] for j in info.joints])
    hi = np.array([info.limits[j][1] for j in info.joints])
    g = GraspController(hand, min_closure=0.6, full_force_n=20.0)
    opened = np.clip(np.zeros(lo.size), lo, hi)
    closed = lo + 0.7 * (hi - lo)
    clock = hand.clock
    for force in (8.0, 20.0):
        g.update(force, clock.now())
        clock.advance(2.0)  # joints reach their targets (4 rad/s)
        hand.heartbeat()
        c = 0.6 + 0.4 * force / 20.0
        np.testing.assert_allclose(hand.read().joint_angles_rad, opened + c * (closed - opened), atol=1e-9)
    g.update(1.0, clock.now())
    clock.advance(2.0)
    np.testing.assert_allclose(hand.read().joint_angles_rad, opened, atol=1e-9)
    hand.close()


def test_velocity_hand_closes_and_opens_on_the_events() -> None:
    hand = _hand("sim://hand")
    g = GraspController(hand)
    g.update(8.0, 0.0)
    hand.clock.advance(0.3)
    state = hand.read()
    assert np.all(state.status[:5] == 1)  # closing
    g.update(0.0, 0.3)
    hand.clock.advance(0.05)
    assert np.all(hand.read().status[:5] == 2)  # opening
    hand.close()


def test_inconsistent_thresholds_are_refused() -> None:
    hand = _hand("sim://hand/glove")
    with pytest.raises(ConfigError):
        GraspController(hand, close_above_n=3.0, open_below_n=5.0)
    hand.close()
