"""Feature layout for N sensors / M joints, and PCA against an analytic cloud."""

from __future__ import annotations

import numpy as np
import pytest

from handctl.p2gi import FeatureSchema, cloud_pca, posture_features, schemas_for, shape_features


def test_the_papers_32_and_48_inputs_on_the_16_sensor_hand() -> None:
    ps, ss = schemas_for()
    assert (ps.size, ss.size) == (32, 48)
    assert ps.names[:3] == ("centre_x_mm", "centre_y_mm", "centre_z_mm") and ps.names[-1] == "grasp_phase"
    assert not any(n.startswith("q_") for n in ps.names)  # joint angles never reach the posture decoder
    assert ss.names[:32] == ps.names and all(n.startswith("q_") for n in ss.names[32:])


def test_layout_is_written_for_any_sensor_and_joint_count() -> None:
    s = FeatureSchema.for_hand("shape", ("a", "b", "c", "d", "e"), tuple(f"j{i}" for i in range(7)))
    assert s.size == 3 + 12 + 5 + 1 + 7
    x = shape_features(posture_features(np.zeros((0, 3)), np.full(5, np.nan), 0.5), np.zeros(7))
    assert x.shape == (s.size,)
    assert x[15:20].tolist() == [100.0] * 5  # no target reads the range limit
    assert x[20] == 0.5


def test_pca_of_points_on_a_segment() -> None:
    # 101 points evenly on a 100 mm segment along (1, 1, 0)/sqrt(2): sd = 100 mm * sqrt((n+1)/(12 (n-1)))
    u = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    t = np.linspace(-0.05, 0.05, 101)
    pts = np.array([0.01, 0.02, 0.03]) + t[:, None] * u
    centre, vecs, sd = cloud_pca(pts)
    np.testing.assert_allclose(centre, [10.0, 20.0, 30.0], atol=1e-9)
    np.testing.assert_allclose(vecs[0], u, atol=1e-9)  # sign: component sum >= 0
    assert sd[0] == pytest.approx(100.0 * np.sqrt(102 / (12 * 100)), rel=1e-9)
    assert sd[1] == pytest.approx(0.0, abs=1e-6)


def test_empty_cloud_gives_zero_centre_and_values() -> None:
    centre, _, sd = cloud_pca(np.zeros((0, 3)))
    assert centre.tolist() == [0, 0, 0] and sd.tolist() == [0, 0, 0]
