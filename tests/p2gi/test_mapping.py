"""The three mapping rules and the memory bound, against geometry computed independently
(the scene's ray origins and directions, hand-placed points)."""

from __future__ import annotations

import numpy as np
import pytest

from handctl.hands import allegro_p2gi
from handctl.p2gi import MapConfig, PointCloudMap
from handctl.sim.scene import Scene
from handctl.types import Pose, ProximityFrame

HAND = allegro_p2gi()
Q = HAND.kinematics.clamp(np.array([0, 0.3, 0.3, 0.2] * 3 + [1.0, 0.2, 0.2, 0.2]))


def _frame(t: float, d_mm: np.ndarray) -> ProximityFrame:
    valid = np.isfinite(d_mm)
    return ProximityFrame(timestamp=t, distance_mm=np.where(valid, d_mm, np.nan), valid=valid,
                          status=np.where(valid, 0, 7).astype(np.uint8))


def _pose(p: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Pose:
    return Pose(timestamp=0.0, position_m=np.array(p, dtype=float), orientation_xyzw=np.array([0.0, 0.0, 0.0, 1.0]))


def test_a_reading_becomes_the_point_along_the_sensor_ray() -> None:
    rays = Scene(cone_rays=0).sensor_rays(np.eye(3), np.array([0.1, 0.2, 0.3]), Q)
    m = PointCloudMap(HAND, MapConfig(min_spacing_m=0.0, palmar_box_m=((-1, -1, -1), (1, 1, 1))))
    d = np.full(16, 40.0)
    m.update(_frame(0.01, d), _pose((0.1, 0.2, 0.3)), Q)
    expect = np.stack([rays.ox[0, :, 0], rays.oy[0, :, 0], rays.oz[0, :, 0]], -1) + 0.040 * np.stack(
        [rays.dx[0, :, 0], rays.dy[0, :, 0], rays.dz[0, :, 0]], -1)
    np.testing.assert_allclose(m.world_points_m, expect, atol=1e-12)


def test_minimum_spacing_rejects_points_closer_than_the_parameter() -> None:
    cfg = MapConfig(min_spacing_m=0.004, palmar_box_m=((-1, -1, -1), (1, 1, 1)))
    m = PointCloudMap(HAND, cfg)
    d = np.full(16, np.nan)
    d[2] = 50.0
    assert m.update(_frame(0.01, d), _pose(), Q).added == 1
    d[2] = 53.0  # 3 mm along the same ray: closer than 4 mm
    u = m.update(_frame(0.02, d), _pose(), Q)
    assert (u.added, u.too_close) == (0, 1)
    d[2] = 55.0  # 5 mm away
    assert m.update(_frame(0.03, d), _pose(), Q).added == 1


def test_invalid_out_of_range_and_repeated_frames_add_nothing() -> None:
    m = PointCloudMap(HAND, MapConfig(palmar_box_m=((-1, -1, -1), (1, 1, 1))))
    d = np.full(16, np.nan)
    d[0] = 100.0  # at the range limit: the register's no-target reading
    assert m.update(_frame(0.01, d), _pose(), Q).added == 0
    d[0] = 30.0
    assert m.update(_frame(0.02, d), _pose(), Q).added == 1
    again = m.update(_frame(0.02, d), _pose(), Q)  # sample-and-hold repeat: same timestamp
    assert again.repeat and m.n_points == 1


def test_graspable_space_is_the_palmar_and_lateral_boxes() -> None:
    m = PointCloudMap(HAND)
    pts = np.array([[0.05, 0.0, 0.05],     # in front of the palm
                    [0.0, 0.08, 0.12],     # radial side of the index tip
                    [-0.08, 0.0, 0.05],    # behind the hand
                    [0.05, -0.12, 0.05],   # far beyond the little-finger side
                    [0.05, 0.0, 0.30]])    # far beyond the fingertips
    assert m.graspable(pts).tolist() == [True, True, False, False, False]


def test_points_passed_on_the_way_are_rejected() -> None:
    m = PointCloudMap(HAND)
    d = np.full(16, 30.0)
    far = _pose((0.0, 0.0, 0.0))
    m.update(_frame(0.01, d), far, Q)
    n_in = m.n_points
    # the same readings taken with the hand turned away: the points fall behind the palm
    behind = Pose(timestamp=0.0, position_m=np.zeros(3), orientation_xyzw=np.array([0.0, 0.0, 1.0, 0.0]))
    view = m.view(behind)
    assert n_in > 0 and len(view.object_hand_m) < n_in


def test_floor_points_are_the_flat_bottom_band() -> None:
    m = PointCloudMap(HAND)
    g = np.linspace(-0.04, 0.04, 9)
    plane = np.array([[x, y, 0.001 * ((i + j) % 2)] for i, x in enumerate(g) for j, y in enumerate(g)])
    rng = np.random.default_rng(0)
    v = rng.normal(size=(60, 3))
    sphere = 0.025 * v / np.linalg.norm(v, axis=1, keepdims=True) + np.array([0.0, 0.0, 0.06])
    is_floor, h = m.floor_mask(np.vstack([plane, sphere]))
    assert is_floor[: len(plane)].all() and not is_floor[len(plane):].any()
    assert h == pytest.approx(0.0, abs=0.001)
    only_sphere, h2 = m.floor_mask(sphere)
    assert not only_sphere.any() and np.isnan(h2)


def test_memory_is_capped_and_forgets_the_oldest() -> None:
    m = PointCloudMap(HAND, MapConfig(max_points=32, min_spacing_m=0.0, palmar_box_m=((-1, -1, -1), (1, 1, 1))))
    d = np.full(16, 20.0)
    for k in range(10):  # 160 points through a 32-point map
        m.update(_frame(0.01 * (k + 1), d + k), _pose(), Q)
    assert m.n_points == 32
    newest = m.world_points_m
    m2 = PointCloudMap(HAND, MapConfig(min_spacing_m=0.0, palmar_box_m=((-1, -1, -1), (1, 1, 1))))
    m2.update(_frame(1.0, d + 8), _pose(), Q)
    m2.update(_frame(2.0, d + 9), _pose(), Q)
    np.testing.assert_allclose(newest, m2.world_points_m)


def test_floor_height_of_a_cone_reading_is_the_floor_seen_obliquely() -> None:
    """The scene's ray caster (a 25 degree cone of 72 edge rays, nearest hit, table only)
    reads the table from tilted hand poses; the point on the beam axis sits well above
    the table, its floor height lies on it (the cone's closest ray to the normal)."""
    from handctl.hands.frames import quat_from_matrix, rot_y

    scene = Scene([], table_z=0.0, cone_angle_deg=25.0, cone_rays=72)
    m = PointCloudMap(HAND, MapConfig(min_spacing_m=0.0, palmar_box_m=((-1, -1, -1), (1, 1, 1)),
                                      cone_half_angle_deg=12.5))
    above, heights = [], []
    for k, tilt in enumerate((2.0, 2.3, 2.6)):  # palm facing down and forward, beams 25..70 deg off vertical
        rot, pos = rot_y(tilt), np.array([0.0, 0.0, 0.19])
        rays = scene.sensor_rays(rot, pos, Q)
        d_mm = 1e3 * scene.cast_sensors(rays)[0][0]
        d_mm = np.where((d_mm > 1.0) & (d_mm < 99.0), d_mm, np.nan)
        m.reset()
        m.update(_frame(0.01 * (k + 1), d_mm), Pose(timestamp=0.0, position_m=pos,
                                                     orientation_xyzw=quat_from_matrix(rot)), Q)
        above.append(m.world_points_m[:, 2])
        heights.append(m.floor_heights_m)
    z, h = np.concatenate(above), np.concatenate(heights)
    assert len(z) >= 6
    assert np.max(z) > 0.005  # on the axis: well above the table
    np.testing.assert_allclose(h, 0.0, atol=0.0015)  # the cone's nearest ray: on it
