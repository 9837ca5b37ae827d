"""``sim://arm`` against the closed-form response of a critically damped spring-damper."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import handctl
from handctl.clock import SimClock
from handctl.errors import CommandRangeError, NotEnabledError
from handctl.interfaces import Arm


def _arm(**opts: float) -> tuple[handctl.sim.fakes.arm.SimArm, SimClock]:
    clock = SimClock()
    query = "&".join(f"{k}={v}" for k, v in opts.items())
    arm = handctl.open("sim://arm" + ("?" + query if query else ""), clock=clock)
    return arm, clock


def test_step_response_is_the_critically_damped_solution() -> None:
    arm, clock = _arm(watchdog_s=5)
    assert isinstance(arm, Arm)
    arm.enable()
    x0 = arm.read().position_m.copy()
    step = 0.05  # m, small enough that the 1 m/s speed limit never acts
    arm.set_cartesian_target(x0 + [step, 0, 0], [0, 0, 0, 1])
    w = math.sqrt(1500.0 / 3.0)  # rad/s, from K and m
    for t in (0.02, 0.05, 0.1, 0.2, 0.4):
        clock.advance(t - (clock.now()))
        x = arm.read().position_m[0] - x0[0]
        exact = step * (1 - (1 + w * t) * math.exp(-w * t))
        # semi-implicit Euler is first order: global error below dt * w * step (2 % of the step here)
        assert abs(x - exact) <= 1e-3 * w * step
        assert x <= step  # critical damping: no overshoot
    assert arm.saturated_steps == 0
    arm.close()


def test_orientation_converges_along_the_commanded_rotation() -> None:
    arm, clock = _arm(watchdog_s=5)
    arm.enable()
    q_t = Rotation.from_euler("ZYX", [0.3, -0.2, 0.1]).as_quat()
    arm.set_cartesian_target(arm.read().position_m, q_t)
    clock.advance(1.0)
    q = arm.read().orientation_xyzw
    assert (Rotation.from_quat(q).inv() * Rotation.from_quat(q_t)).magnitude() < 1e-3
    arm.close()


def test_speed_limit_saturates_a_large_jump() -> None:
    arm, clock = _arm(watchdog_s=5, max_velocity_m_s=0.2)
    arm.enable()
    x0 = arm.read().position_m.copy()
    arm.set_cartesian_target(x0 + [0.3, 0, 0], [0, 0, 0, 1])
    peak = 0.0
    for _ in range(200):
        clock.advance(0.005)
        peak = max(peak, float(np.linalg.norm(arm.read().velocity_m_s)))
    assert peak == pytest.approx(0.2) and arm.saturated_steps > 0
    arm.close()


def test_watchdog_holds_where_the_arm_was_at_expiry_and_disables() -> None:
    arm, clock = _arm(watchdog_s=0.2)
    arm.enable()
    x0 = arm.read().position_m.copy()
    arm.set_cartesian_target(x0 + [0.1, 0, 0], [0, 0, 0, 1])
    clock.advance(1.0)
    state = arm.read()
    assert not state.enabled and [f.kind.value for f in state.faults] == ["watchdog"]
    assert state.faults[0].timestamp == pytest.approx(0.2)
    assert state.target_position_m[0] < x0[0] + 0.1  # held short of the target
    with pytest.raises(NotEnabledError):
        arm.set_cartesian_target(x0, [0, 0, 0, 1])
    arm.enable()  # re-enable to continue
    arm.set_cartesian_target(x0, [0, 0, 0, 1])
    arm.close()


def test_targets_outside_the_workspace_raise_and_are_not_clamped() -> None:
    arm, _ = _arm()
    arm.enable()
    before = arm.read().target_position_m.copy()
    with pytest.raises(CommandRangeError, match="workspace"):
        arm.set_cartesian_target([0.5, 0.0, 0.81], [0, 0, 0, 1])
    with pytest.raises(CommandRangeError, match="unit quaternion"):
        arm.set_cartesian_target([0.5, 0.0, 0.4], [0, 0, 0.1, 1])
    assert np.array_equal(arm.read().target_position_m, before)
    arm.close()
