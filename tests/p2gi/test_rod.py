"""The planner's object model (``handctl.p2gi.rod``): a ball, a capsule or a slab as big as the scan.

Oracles: the closed-form distance from a point to a segment and to a rectangle, and point
sets generated on known surfaces (a band across a sphere, a stretch along a cylinder, a
patch of a plate) whose extent is known from the generator, not from the code.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.cli.experiments.p2gi_reference import ReferencePlanner
from handctl.hands import GraspPosture, allegro_p2gi
from handctl.p2gi import FingerPlanner
from handctl.p2gi.features import posture_features
from handctl.p2gi.rod import rod_of

HAND = allegro_p2gi()
PLANNER, REF = FingerPlanner(HAND), ReferencePlanner(HAND)
DIST = np.full(16, np.nan)


def _segment_distance(p: np.ndarray, c: np.ndarray, a: np.ndarray, h: float) -> np.ndarray:
    t = np.clip((p - c) @ a, -h, h)
    return np.asarray(np.linalg.norm(p - (c + t[:, None] * a), axis=1))


def _tips_midpoint(posture: str, c: float, finger: int) -> np.ndarray:
    lo, hi = PLANNER.path(GraspPosture(posture))
    tips = HAND.kinematics.fingertips(lo + c * (hi - lo))[0]
    return np.asarray(0.5 * (tips[3] + tips[finger]))


def test_capsule_contacts_lie_on_the_capsule_surface() -> None:
    centre = _tips_midpoint("power", 0.7, 1)
    axis, half, size = np.array([0.0, 1.0, 0.0]), 0.02, 0.05
    plan = PLANNER.plan("power", centre, size, axis, half)
    touching = np.isfinite(plan.contacts_hand_m[:, 0])
    assert touching.sum() >= 2
    d = _segment_distance(plan.contacts_hand_m[touching], centre, axis, half)
    np.testing.assert_allclose(d, size / 2, atol=1.5e-3)  # contact instants interpolated between samples


def test_a_short_capsule_does_not_stop_fingers_beyond_its_end() -> None:
    # a rod along the pinch direction of the precision pre-shape: infinite, it meets the
    # digits at the widest pre-shape; as a short capsule they close onto it
    centre = _tips_midpoint("precision", 0.6, 0)
    lo, hi = PLANNER.path(GraspPosture.PRECISION)
    tips = HAND.kinematics.fingertips(lo)[0]
    axis = (tips[0] - tips[3]) / np.linalg.norm(tips[0] - tips[3])
    endless = PLANNER.plan("precision", centre, 0.03, axis)
    short = PLANNER.plan("precision", centre, 0.03, axis, 0.005)
    assert endless.closure_at_contact[0] == 0.0 and endless.closure_at_contact[3] == 0.0
    assert short.closure_at_contact[0] > 0.2 and short.closure_at_contact[3] > 0.2


@settings(max_examples=60, deadline=None)
@given(posture=st.sampled_from(list(GraspPosture)),
       centre=st.tuples(*[st.floats(-0.1, 0.2, allow_nan=False)] * 3),
       size=st.floats(0.0, 0.12, allow_nan=False),
       axis=st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 3),
       half=st.floats(0.0, 0.2, allow_nan=False),
       second=st.none() | st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 3),
       half2=st.floats(0.0, 0.2, allow_nan=False))
def test_capsule_and_slab_plans_equal_the_reference_planner(posture: GraspPosture,
                                                            centre: tuple[float, float, float], size: float,
                                                            axis: tuple[float, float, float], half: float,
                                                            second: tuple[float, float, float] | None,
                                                            half2: float) -> None:
    a = PLANNER.plan(posture, centre, size, axis, half, second, half2)
    b = REF.plan(posture, centre, size, axis, half, second, half2)
    for x, y in ((a.q_open, b.q_open), (a.q_target, b.q_target), (a.contacts_hand_m, b.contacts_hand_m),
                 (a.closure_at_contact, b.closure_at_contact)):
        assert np.array_equal(x, y, equal_nan=True)


def _band_on_sphere(r: float, n: int, rng: np.random.Generator) -> np.ndarray:
    # a strip across the facing side of a sphere (what a pinch scans): long in z, narrow in y
    el = rng.uniform(-1.2, 1.2, n)
    az = rng.uniform(-0.15, 0.15, n)
    return np.stack([0.1 - r * np.cos(el) * np.cos(az), r * np.cos(el) * np.sin(az), r * np.sin(el)], axis=1)


def test_a_strip_across_a_ball_is_a_ball() -> None:
    pts = _band_on_sphere(0.025, 60, np.random.default_rng(3))
    pin = posture_features(pts, DIST, 0.0)
    assert pin[6] > 1.8 * pin[10]  # elongated: the old rule made it an endless rod
    assert rod_of(pts, pin, 0.05) == (None, math.inf, None, math.inf)


def test_a_long_scan_of_a_cylinder_is_a_capsule_as_long_as_the_scan() -> None:
    rng = np.random.default_rng(4)
    r, length = 0.01, 0.1  # 20 mm rod scanned over 100 mm of its length, facing side only
    z = rng.uniform(-length / 2, length / 2, 80)
    th = rng.uniform(-0.8, 0.8, 80)
    pts = np.stack([0.1 - r * np.cos(th), r * np.sin(th), z], axis=1)
    pin = posture_features(pts, DIST, 0.0)
    axis, half, plane, _ = rod_of(pts, pin, 2 * r)
    assert axis is not None and plane is None
    assert abs(abs(axis[2]) - 1.0) < 1e-3
    expected = np.max(np.abs(z - z.mean()))  # the generator's extent about the cloud centre
    assert abs(half - expected) < 1e-3


def test_slab_contacts_lie_on_the_slab_surface() -> None:
    centre = _tips_midpoint("power", 0.7, 1)
    a, b = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])  # a plate in the hand's y-z plane
    ha, hb, t = 0.03, 0.02, 0.01
    plan = PLANNER.plan("power", centre, t, a, ha, b, hb)
    touching = np.isfinite(plan.contacts_hand_m[:, 0])
    assert touching.sum() >= 2
    rel = plan.contacts_hand_m[touching] - centre
    foot = np.clip(rel @ a, -ha, ha)[:, None] * a + np.clip(rel @ b, -hb, hb)[:, None] * b
    np.testing.assert_allclose(np.linalg.norm(rel - foot, axis=1), t / 2, atol=1.5e-3)


def test_a_patch_of_a_plate_is_a_slab_as_wide_as_the_patch() -> None:
    rng = np.random.default_rng(5)
    # the face of a plate facing the palm, scanned over 80 x 30 mm (half 40 x 15)
    z, y = rng.uniform(-0.04, 0.04, 120), rng.uniform(-0.015, 0.015, 120)
    pts = np.stack([np.full(120, 0.095) + rng.normal(0, 1e-3, 120), y, z], axis=1)
    pin = posture_features(pts, DIST, 0.0)
    axis, half, plane, half2 = rod_of(pts, pin, 0.006)  # 15 mm >= 2 x 6 mm: a slab
    assert axis is not None and plane is not None
    assert abs(abs(axis[2]) - 1.0) < 1e-2 and abs(abs(plane[1]) - 1.0) < 1e-2  # a sample's principal axes
    # the generator's extents, within the sample axes' tilt (<= 0.07 rad x 40 mm)
    assert abs(half - np.max(np.abs(z - z.mean()))) < 3e-3 and abs(half2 - np.max(np.abs(y - y.mean()))) < 3e-3
    axis, _, plane, _ = rod_of(pts, pin, 0.01)  # 15 mm < 2 x 10 mm, 40 mm >= 10 mm: a rod
    assert axis is not None and plane is None
    assert rod_of(pts, pin, 0.05) == (None, math.inf, None, math.inf)  # 40 mm < 50 mm: a ball
