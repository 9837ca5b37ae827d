"""The shape regressor's targets: Supplementary Note 7's offset against the centroid of the
half surface computed numerically from the solid (not from the label's formula), and the
offset the tracker needs."""

from __future__ import annotations

import numpy as np
import pytest

from handctl.cli.experiments.p2gi_data import offset_target
from handctl.cli.experiments.p2gi_sim import offset_label
from handctl.errors import ConfigError
from handctl.sim.scene import parse_object


def _fibonacci_sphere(n: int) -> np.ndarray:
    k = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * k / n)
    theta = np.pi * (1 + 5 ** 0.5) * k
    return np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], -1)


def test_sphere_offset_is_the_centre_minus_the_facing_hemisphere_centroid() -> None:
    obj = parse_object("sphere:d=50")
    part = obj.parts[obj.grasp_part]
    c = np.asarray(part.center)
    toward = c + np.array([-0.2, -0.1, 0.05])  # where the sensors are
    u = (toward - c) / np.linalg.norm(toward - c)
    surf = c + part.radius * _fibonacci_sphere(200_000)
    facing = surf[(surf - c) @ u > 0]
    np.testing.assert_allclose(offset_label(obj, toward), c - facing.mean(axis=0), atol=2e-5)


def test_cylinder_offset_is_the_axis_point_minus_the_facing_half_shell_centroid() -> None:
    obj = parse_object("cylinder:d=50,h=120")
    part = obj.parts[obj.grasp_part]
    toward = np.array([0.20, 0.05, 0.07])  # beside the cylinder, at its mid height
    a = np.linspace(0, 2 * np.pi, 100_000, endpoint=False)
    shell = np.stack([part.radius * np.cos(a), part.radius * np.sin(a)], -1) + np.asarray(part.center)[:2]
    w = toward[:2] - np.asarray(part.center)[:2]
    facing = shell[(shell - np.asarray(part.center)[:2]) @ w > 0]
    expect_xy = np.asarray(part.center)[:2] - facing.mean(axis=0)
    got = offset_label(obj, toward)
    np.testing.assert_allclose(got[:2], expect_xy, atol=2e-6)
    assert got[2] == pytest.approx(0.0, abs=1e-12)


class _Rec:
    def __init__(self, cloud_centre_m: np.ndarray) -> None:
        self.cloud_centre_hand_m = cloud_centre_m


class _Trial:
    def __init__(self) -> None:
        self.records = [_Rec(np.array([0.05, 0.01, 0.07]))]
        self.offset_true_hand_mm = [np.array([12.5, 0.0, 0.0])]
        self.centre_true_hand_mm = [np.array([71.0, 3.0, 80.0])]


def test_the_cloud_offset_takes_the_cloud_centre_to_the_true_centre_and_note7_is_the_label() -> None:
    r = _Trial()
    got = offset_target(r, 0, "cloud")  # type: ignore[arg-type]
    np.testing.assert_allclose(np.array([50.0, 10.0, 70.0]) + got, r.centre_true_hand_mm[0], atol=1e-12)
    np.testing.assert_array_equal(offset_target(r, 0, "note7"), r.offset_true_hand_mm[0])  # type: ignore[arg-type]
    with pytest.raises(ConfigError):
        offset_target(r, 0, "other")  # type: ignore[arg-type]
