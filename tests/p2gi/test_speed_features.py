"""The P2GI features' in-place layout and dispatch-free PCA give main's bits (issue 16 part 6)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from handctl.p2gi.features import cloud_pca, posture_features

from .features_reference import cloud_pca_reference, posture_features_reference

coords = st.floats(-0.5, 0.5, allow_nan=False, width=64)
distances = st.one_of(st.floats(-50.0, 400.0), st.just(float("nan")), st.just(float("inf")), st.just(-float("inf")))
phases = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -0.0, 1.0, 0.5]))


@st.composite
def clouds(draw: st.DrawFn) -> np.ndarray:
    n = draw(st.integers(0, 48))
    pts = draw(arrays(np.float64, (n, 3), elements=coords))
    shape = draw(st.sampled_from(["any", "one point", "flat", "line"]))
    if n and shape == "one point":
        pts[:] = pts[0]
    elif n and shape == "flat":
        pts[:, draw(st.integers(0, 2))] = 0.0
    elif n and shape == "line":
        pts[:, 1:] = pts[:, :1] * np.array([2.0, -1.0])
    return pts


def _same(a: tuple[np.ndarray, ...] | np.ndarray, b: tuple[np.ndarray, ...] | np.ndarray) -> bool:
    a_t = a if isinstance(a, tuple) else (a,)
    b_t = b if isinstance(b, tuple) else (b,)
    return all(x.shape == y.shape and x.dtype == y.dtype and x.tobytes() == y.tobytes() for x, y in zip(a_t, b_t))


@settings(max_examples=400, deadline=None)
@given(pts=clouds(), d=st.lists(distances, min_size=1, max_size=24), phase=phases,
       max_range=st.sampled_from([100.0, 150.0, 60.5]))
def test_posture_features_are_mains_bits(pts: np.ndarray, d: list[float], phase: float, max_range: float) -> None:
    assert _same(cloud_pca(pts), cloud_pca_reference(pts))
    fast = posture_features(pts, np.array(d), phase, max_range)
    assert fast.shape == (16 + len(d),)
    assert _same(fast, posture_features_reference(pts, np.array(d), phase, max_range))


def test_the_layout_by_hand() -> None:
    # two points 20 mm apart along y: centre between them, first axis +y with sd 10 mm
    out = posture_features(np.array([[0.0, 0.01, 0.0], [0.0, -0.01, 0.0]]), np.array([50.0, np.nan, 250.0]), 1.5)
    assert out[:3].tolist() == [0.0, 0.0, 0.0]
    assert abs(out[4]) == 1.0 and out[6] == 10.0
    assert out[15:18].tolist() == [50.0, 100.0, 100.0]
    assert out[18] == 1.0
