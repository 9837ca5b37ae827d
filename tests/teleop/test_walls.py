"""Virtual walls: the target never ends up behind a wall; far points are left alone; the
interpolated path between constrained targets never crosses either."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.errors import ConfigError
from handctl.teleop import CartesianInterpolator, PlanarWall, VirtualWalls, box_walls

TABLE = PlanarWall("table", (0.0, 0.0, 1.0), 0.37, 0.04)
PEDESTAL = PlanarWall("pedestal", (1.0, 0.0, 0.0), 0.30, 0.04)
SLANTED = PlanarWall("slanted", (1.0, 0.0, 1.0), 0.80, 0.03)  # not orthogonal to the others
WALLS = VirtualWalls([TABLE, PEDESTAL, SLANTED])
point = st.tuples(*[st.floats(-2.0, 2.0, allow_nan=False)] * 3)


@settings(max_examples=200, deadline=None)
@given(point)
def test_no_constrained_target_is_behind_any_wall(p: tuple) -> None:
    q = WALLS.constrain(p)
    for w in WALLS.walls:
        assert float(np.asarray(q) @ w.unit) - w.offset_m >= -1e-12, w.name


@settings(max_examples=100, deadline=None)
@given(point)
def test_points_beyond_every_influence_band_are_untouched(p: tuple) -> None:
    if all(float(np.asarray(p) @ w.unit) - w.offset_m >= w.influence_m for w in WALLS.walls):
        assert np.array_equal(WALLS.constrain(p), np.asarray(p))


@settings(max_examples=100, deadline=None)
@given(point, point)
def test_one_wall_never_moves_two_targets_further_apart(a: tuple, b: tuple) -> None:
    # the repelling map is 1-Lipschitz, so the walls cannot make the set-point speed up
    walls = VirtualWalls([TABLE])
    da = np.linalg.norm(walls.constrain(a) - walls.constrain(b))
    assert da <= np.linalg.norm(np.subtract(a, b)) + 1e-12


def test_repelling_term_is_continuous_at_the_band_edge_and_grows_toward_the_wall() -> None:
    walls = VirtualWalls([TABLE])
    zs = np.linspace(0.30, 0.45, 301)
    out = np.array([walls.constrain([0.6, 0.0, z])[2] for z in zs])
    assert np.all(out > TABLE.offset_m)  # strictly in front, even for targets deep behind
    assert np.all(np.diff(out) > 0)  # order kept
    push = out - zs
    assert np.all(np.diff(push) <= 1e-15)  # the push grows as the target nears (or passes) the wall
    assert push[-1] == 0.0


@settings(max_examples=15, deadline=None)
@given(st.lists(point, min_size=2, max_size=8))
def test_interpolated_path_between_constrained_targets_stays_free(points: list) -> None:
    ip = CartesianInterpolator(max_speed_m_s=2.0)  # fast, so the path reaches far in few steps
    ip.reset(WALLS.constrain(points[0]), [0, 0, 0, 1])
    path = []
    for p in points[1:]:
        ip.set_target(WALLS.constrain(p), [0, 0, 0, 1])
        path += [ip.step()[0] for _ in range(300)]
    assert WALLS.violations(np.array(path)) == 0


def test_box_walls_keep_targets_inside_the_arm_workspace() -> None:
    limits = {"x_m": (0.2, 0.9), "y_m": (-0.6, 0.6), "z_m": (-0.2, 0.8)}
    walls = VirtualWalls(box_walls(limits, margin_m=0.01))
    for p in ([5, 5, 5], [-5, 0, 0], [0.5, -3, 0.3]):
        q = walls.constrain(p)
        assert all(limits[k][0] + 0.01 - 1e-12 <= q[i] <= limits[k][1] - 0.01 + 1e-12 for i, k in enumerate(limits))


def test_contradictory_walls_are_reported() -> None:
    walls = VirtualWalls([PlanarWall("a", (0, 0, 1), 1.0, 0.0), PlanarWall("b", (0, 0, -1), 0.0, 0.0)])  # z >= 1, z <= 0
    with pytest.raises(ConfigError):
        walls.constrain([0, 0, 0.5])
    with pytest.raises(ConfigError):
        PlanarWall("zero", (0, 0, 0), 0.0)
