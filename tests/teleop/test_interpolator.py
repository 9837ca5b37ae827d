"""The 20 Hz -> 1 kHz interpolator: speed and rate limits, no overshoot, arrival.

Angles between set-points are measured with scipy's Rotation, not with the code's own helper.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from handctl.errors import ConfigError
from handctl.teleop import CartesianInterpolator

V_MAX, W_MAX, DT = 0.25, 0.3, 1e-3  # the paper's limits at the robot's 1 kHz


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return float((Rotation.from_quat(a).inv() * Rotation.from_quat(b)).magnitude())



coord = st.floats(-0.5, 0.5, allow_nan=False)
targets = st.lists(st.tuples(st.tuples(coord, coord, coord),
                             st.tuples(st.floats(-np.pi, np.pi), st.floats(-1.4, 1.4), st.floats(-np.pi, np.pi)),
                             st.integers(1, 120)),
                   min_size=1, max_size=12)


def _angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise rotation angles between two (n, 4) quaternion arrays (scipy, batched)."""
    return np.asarray((Rotation.from_quat(a).inv() * Rotation.from_quat(b)).magnitude())


@settings(max_examples=25, deadline=None)
@given(targets)
def test_random_target_jumps_never_exceed_the_limits_or_overshoot(jumps: list) -> None:
    ip = CartesianInterpolator()
    ip.reset([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])
    p0, q0 = ip.position_m, ip.orientation_xyzw
    for pos, euler, hold_steps in jumps:
        pt = np.array(pos)
        qt = Rotation.from_euler("ZYX", euler).as_quat()
        ip.set_target(pt, qt)
        steps = [ip.step() for _ in range(hold_steps)]
        p = np.vstack([p0] + [s[0] for s in steps])
        q = np.vstack([q0] + [s[1] for s in steps])
        assert np.all(np.linalg.norm(np.diff(p, axis=0), axis=1) <= V_MAX * DT + 1e-12)
        assert np.all(_angles(q[:-1], q[1:]) <= W_MAX * DT + 1e-9)
        # no overshoot: every set-point lies on the segment from the previous one to the target
        seg, moved = pt - p[:-1], np.diff(p, axis=0)
        assert np.all(np.linalg.norm(pt - p[1:], axis=1) <= np.linalg.norm(seg, axis=1) + 1e-12)
        assert np.all(np.linalg.norm(np.cross(seg, moved), axis=1) <= 1e-12)
        to_target = _angles(q, np.tile(qt, (len(q), 1)))
        assert np.all(np.diff(to_target) <= 1e-9)
        p0, q0 = p[-1], q[-1]


@settings(max_examples=10, deadline=None)
@given(st.tuples(coord, coord, coord), st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)))
def test_a_held_target_is_reached_exactly_in_the_time_the_limits_allow(pos: tuple, euler: tuple) -> None:
    ip = CartesianInterpolator()
    ip.reset([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])
    pt, qt = np.array(pos), Rotation.from_euler("ZYX", euler).as_quat()
    ip.set_target(pt, qt)
    d, theta = float(np.linalg.norm(pt)), _angle(np.array([0, 0, 0, 1.0]), qt)
    # at the limit all the way plus the acceleration ramps (1 m/s^2, 1.5 rad/s^2) at both ends
    n = int(np.ceil(1000 * max(d / V_MAX + V_MAX / 1.0, theta / W_MAX + W_MAX / 1.5))) + 50
    for _ in range(n):
        p, q = ip.step()
    assert np.array_equal(p, pt)
    assert _angle(q, qt) < 1e-9


def test_it_cruises_at_the_paper_limits_on_a_long_move() -> None:
    ip = CartesianInterpolator()
    ip.reset([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])
    ip.set_target([0.5, 0.0, 0.0], Rotation.from_euler("z", 1.0).as_quat())
    speeds, rates = [], []
    for _ in range(1500):
        ip.step()
        speeds.append(ip.speed_m_s)
        rates.append(ip.rate_rad_s)
    assert max(speeds) == pytest.approx(V_MAX)
    assert max(rates) == pytest.approx(W_MAX)
    # smooth start: the speed ramps up by at most a * dt per step
    assert np.all(np.diff(speeds[:200]) <= 1.0 * DT + 1e-12)


def test_reversal_starts_again_from_rest() -> None:
    ip = CartesianInterpolator()
    ip.reset([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])
    ip.set_target([0.5, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])
    for _ in range(500):
        ip.step()
    ip.set_target([-0.5, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])
    ip.step()
    assert ip.speed_m_s <= 1.0 * DT + 1e-12


def test_misuse_is_refused() -> None:
    ip = CartesianInterpolator()
    with pytest.raises(ConfigError):
        ip.set_target([0, 0, 0], [0, 0, 0, 1])
    ip.reset([0, 0, 0], [0, 0, 0, 1])
    with pytest.raises(ConfigError):
        ip.set_target([np.nan, 0, 0], [0, 0, 0, 1])
    with pytest.raises(ConfigError):
        CartesianInterpolator(max_speed_m_s=0.0)
