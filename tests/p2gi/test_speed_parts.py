"""The P2GI speed work, part by part, against main's code or numpy's own functions.

Each fast path is compared bit for bit with an oracle it did not produce: numpy's
``np.cov``, the reference map's and planner's straightforward code
(``handctl.cli.experiments.p2gi_reference``, main's code), main's support rule and
tracker glue, and a second, memo-free evaluation of the forward kinematics.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from handctl.cli.experiments.p2gi_reference import ReferencePointCloudMap, ReferenceTracker, reference_object_mask
from handctl.hands import allegro_p2gi
from handctl.hands.kinematics import AllegroKinematics
from handctl.p2gi import PointCloudMap, load_baseline
from handctl.p2gi.mapping import MapConfig, _cov_rows
from handctl.p2gi.segment import SupportRule, object_mask, object_rows
from handctl.p2gi.tracking import ObjectTracker

HAND = allegro_p2gi()
FAST = settings(max_examples=60, deadline=None)
_CFG = MapConfig()
#: every corner coordinate of the two graspable boxes: points exactly on a face
_FACES = sorted({v for box in (_CFG.palmar_box_m, _CFG.lateral_box_m) for corner in box for v in corner})
coordinate = st.floats(-0.1, 0.2) | st.sampled_from(_FACES) | st.just(float("nan"))


@FAST
@given(points=hnp.arrays(np.float64, st.tuples(st.integers(0, 300), st.just(3)), elements=coordinate))
def test_graspable_equals_the_reference_for_small_and_large_clouds(points: np.ndarray) -> None:
    # more than 64 points take the column-by-column path
    fast, ref = PointCloudMap(HAND), ReferencePointCloudMap(HAND)
    assert np.array_equal(fast.graspable(points), ref.graspable(points))


@FAST
@given(m=hnp.arrays(np.float64, st.tuples(st.just(3), st.integers(2, 200)), elements=st.floats(-1.0, 1.0)))
def test_floor_covariance_is_numpys_cov(m: np.ndarray) -> None:
    assert np.array_equal(_cov_rows(m), np.cov(m))
    assert np.array_equal(_cov_rows(np.ascontiguousarray(m.T).T), np.cov(np.ascontiguousarray(m.T).T))


def test_floor_layer_above_a_sparse_bottom_is_found_as_before() -> None:
    # nothing of floor_min_points within floor_search_m of the lowest height: the first
    # qualifying window lies higher up (the branch that takes every window count)
    rng = np.random.default_rng(4)
    low = np.column_stack([rng.uniform(-0.05, 0.05, (3, 2)), [0.0, 0.015, 0.03]])
    table = np.column_stack([rng.uniform(-0.06, 0.06, (30, 2)), 0.06 + rng.normal(0, 0.001, 30)])
    pts = np.vstack([low, table])
    fast, ref = PointCloudMap(HAND), ReferencePointCloudMap(HAND)
    (ma, ha), (mb, hb) = fast.floor_mask(pts), ref.floor_mask(pts)
    assert np.array_equal(ma, mb) and np.array_equal(ha, hb, equal_nan=True)


@FAST
@given(q=hnp.arrays(np.float64, 16, elements=st.floats(-1.0, 2.0)), other=hnp.arrays(np.float64, 16,
                                                                                  elements=st.floats(-1.0, 2.0)))
def test_forward_kinematics_memo_gives_fresh_copies_of_the_same_values(q: np.ndarray, other: np.ndarray) -> None:
    kin = AllegroKinematics()
    first = kin.forward(q)
    first.rot[...] = 0.0  # a caller writing into its frames must not change the next answer
    again = kin.forward(q.copy())  # the memo: same bytes
    batch = AllegroKinematics().forward(q[None, :])  # no memo: a one-row batch on a fresh object
    assert np.array_equal(again.rot, batch.rot) and np.array_equal(again.pos, batch.pos)
    assert again.rot.flags.writeable and not np.shares_memory(again.rot, first.rot)
    moved = kin.forward(other)
    fresh = AllegroKinematics().forward(other[None, :])
    assert np.array_equal(moved.rot, fresh.rot) and np.array_equal(moved.pos, fresh.pos)


heights = st.floats(-0.1, 0.1) | st.sampled_from([0.0, 0.012, 0.024, 0.0241])


@FAST
@given(z=st.lists(heights, min_size=0, max_size=60), xy=st.floats(-0.05, 0.05),
       tilt=st.sampled_from([0.0, 0.4, 1.3]), gap=st.sampled_from([0.005, 0.012]), enabled=st.booleans())
def test_support_rule_equals_mains(z: list[float], xy: float, tilt: float, gap: float, enabled: bool) -> None:
    c, s = np.cos(tilt), np.sin(tilt)
    up = np.array([s, 0.0, c])
    pts = np.array([[xy + 0.001 * i, -xy, h] for i, h in enumerate(z)]).reshape(-1, 3)
    pts = pts @ np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]).T  # heights along ``up``
    rule = SupportRule(gap_m=gap, enabled=enabled)
    ref = reference_object_mask(pts, up, rule)
    assert np.array_equal(object_mask(pts, up, rule), ref)
    rows = object_rows(pts, up, rule)
    assert ref.all() if rows is None else np.array_equal(rows, ref)


@FAST
@given(steps=st.lists(st.tuples(st.floats(0.0, 0.05), hnp.arrays(np.float64, 3, elements=st.floats(-0.5, 0.5)),
                                st.floats(0.0, 0.15)), min_size=1, max_size=30))
def test_tracker_equals_mains_measurement_handling(steps: list[tuple[float, np.ndarray, float]]) -> None:
    fast, ref = ObjectTracker((0.004, 0.005, 0.003, 0.006)), ReferenceTracker((0.004, 0.005, 0.003, 0.006))
    t = 0.0
    for dt, centre, size in steps:
        t += dt
        (ca, sa), (cb, sb) = fast.update(t, centre, size), ref.update(t, centre, size)
        assert np.array_equal(ca, cb) and sa == sb
        assert np.array_equal(fast.covariance, ref.covariance)


def test_decoders_take_lists_and_other_dtypes_as_before() -> None:
    dec = load_baseline()
    assert dec.posture is not None and dec.shape is not None
    x = np.linspace(-3.0, 3.0, 32)
    for same in (x.tolist(), x[None, :]):
        assert np.array_equal(dec.posture.predict_proba(same), dec.posture.predict_proba(x))
    x32 = x.astype(np.float32)  # converted to float64 first, as before
    assert np.array_equal(dec.posture.predict_proba(x32), dec.posture.predict_proba(x32.astype(np.float64)))
    xs = np.linspace(-1.0, 1.0, 48)
    assert np.array_equal(dec.shape.predict(list(xs)), dec.shape.predict(xs))


@FAST
@given(q=hnp.arrays(np.float64, st.tuples(st.sampled_from([1, 2, 33, 64, 65, 130]), st.just(16)),
                    elements=st.floats(-3.0, 3.0)), finger=st.integers(0, 3))
def test_one_fingers_frames_are_the_whole_hands(q: np.ndarray, finger: int) -> None:
    # batches across the 64-row chunks of forward(); the simulator's probes use this path
    kin = AllegroKinematics()
    rot, pos = kin.finger_frames(q, finger)
    whole = AllegroKinematics().forward(q)
    assert np.array_equal(rot, whole.rot[:, finger]) and np.array_equal(pos, whole.pos[:, finger])


@FAST
@given(q=hnp.arrays(np.float64, st.tuples(st.sampled_from([1, 2, 70]), st.just(16)), elements=st.floats(-3.0, 3.0)))
def test_sensor_poses_are_mains_gather_and_products(q: np.ndarray) -> None:
    # main's sensor_poses: frames gathered by (finger, frame) pairs, then the mount offsets
    # and beams rotated by one (3, 3) @ (3, 1) product per sensor
    fr = AllegroKinematics().forward(q)
    f = np.array([HAND.kinematics.link_frame(m.link)[0] for m in HAND.mounts])
    k = np.array([HAND.kinematics.link_frame(m.link)[1] for m in HAND.mounts])
    rot, org = fr.rot[:, f, k], fr.pos[:, f, k]
    pos_l = np.array([m.position_m for m in HAND.mounts])
    dir_l = np.array([m.beam_direction for m in HAND.mounts])
    origins, beams = HAND.sensor_poses(q)
    assert np.array_equal(origins, (rot @ pos_l[:, :, None])[..., 0] + org)
    assert np.array_equal(beams, (rot @ dir_l[:, :, None])[..., 0])


def _assert_same_track(fast: ObjectTracker, ref: ObjectTracker, steps: list[tuple[float, np.ndarray, float]]) -> None:
    """Feed both trackers the same measurements (dt s, centre m, size m): state and
    covariance equal byte for byte after every one."""
    t = 0.0
    for dt, centre, size in steps:
        t += dt
        (ca, sa), (cb, sb) = fast.update(t, centre, size), ref.update(t, centre, size)
        assert ca.tobytes() == cb.tobytes() and np.float64(sa).tobytes() == np.float64(sb).tobytes()
        assert fast.covariance.tobytes() == ref.covariance.tobytes()


@FAST
@given(sd=hnp.arrays(np.float64, 4, elements=st.floats(1e-4, 0.05)), process=st.floats(0.0, 0.1),
       initial=st.floats(1e-3, 0.2),
       steps=st.lists(st.tuples(st.floats(0.0, 0.2), hnp.arrays(np.float64, 3, elements=st.floats(-2.0, 2.0)),
                                st.floats(0.0, 0.3)), min_size=2, max_size=40))
def test_tracker_is_filterpys_predict_and_update_for_any_noise(sd: np.ndarray, process: float, initial: float,
                                                               steps: list[tuple[float, np.ndarray, float]]) -> None:
    # the fast tracker evaluates filterpy's equations itself, per component while every
    # measurement is finite and not -0.0 (after that, filterpy's own methods); the reference calls
    # KalmanFilter.predict() and .update(): state and covariance must match byte for byte
    fast = ObjectTracker(sd, process_sd_m_per_sqrt_s=process, initial_sd_m=initial)
    ref = ReferenceTracker(sd, process_sd_m_per_sqrt_s=process, initial_sd_m=initial)
    _assert_same_track(fast, ref, steps)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # nan and inf in both filters' arithmetic
@FAST
@given(steps=st.lists(st.tuples(st.floats(0.0, 0.05), hnp.arrays(np.float64, 3, elements=st.sampled_from(
    [0.0, -0.0, 0.1, -0.3, float("nan"), float("inf")]) | st.floats(-1.0, 1.0)), st.sampled_from([0.0, -0.0, 0.05])),
    min_size=1, max_size=12))
def test_tracker_hands_zero_signs_and_non_finite_values_to_filterpy(
        steps: list[tuple[float, np.ndarray, float]]) -> None:
    fast, ref = ObjectTracker(), ReferenceTracker()
    _assert_same_track(fast, ref, steps)


def test_decoder_output_is_reused_only_for_the_same_input_and_model() -> None:
    from handctl.p2gi.controller import _LastOutput

    dec = load_baseline()
    assert dec.posture is not None and dec.shape is not None
    rng = np.random.default_rng(3)
    xs = [rng.normal(size=32) for _ in range(3)]
    memo = _LastOutput("predict_proba")
    # repeats, a changed input, a change of -0.0 / 0.0 (other bytes: computed again)
    seq = [xs[0], xs[0].copy(), xs[1], xs[1], xs[0], np.zeros(32), -np.zeros(32), xs[2]]
    outs = []
    for x in seq:
        got = memo.get(dec.posture, x)
        assert np.array_equal(got, dec.posture.predict_proba(x)[0])
        outs.append(got)
    outs[0][...] = 0.0  # a record's probabilities are its own: writing one changes no other
    assert np.array_equal(outs[1], dec.posture.predict_proba(xs[0])[0])
    shape = _LastOutput("predict")
    s = rng.normal(size=48)
    assert np.array_equal(shape.get(dec.shape, s), dec.shape.predict(s)[0])
    other = load_baseline().shape  # another model object: never the first one's output
    assert other is not None
    assert np.array_equal(shape.get(other, s), other.predict(s)[0])


tight = st.floats(-0.013, 0.013) | st.sampled_from([0.0, 0.012, -0.012, float("nan"), float("inf"), -float("inf")])


@pytest.mark.filterwarnings("ignore:invalid value encountered in subtract:RuntimeWarning")  # inf - inf, both
@FAST
@given(z=st.lists(tight, min_size=2, max_size=40), gap=st.sampled_from([0.005, 0.012, 0.024]))
def test_support_rule_on_clouds_without_a_hole_equals_mains(z: list[float], gap: float) -> None:
    # clouds whose whole height range is about the gap (the no-sort shortcut) or just over
    # it, with nan and infinite heights, and points exactly gap_m apart
    pts = np.array([[0.001 * i, 0.0, h] for i, h in enumerate(z)])
    rule = SupportRule(gap_m=gap, min_points=2)
    up = np.array([0.0, 0.0, 1.0])
    ref = reference_object_mask(pts, up, rule)
    assert np.array_equal(object_mask(pts, up, rule), ref)
    rows = object_rows(pts, up, rule)  # the controller's form: None for every point
    assert ref.all() if rows is None else np.array_equal(rows, ref)
