"""The P2GI speed work is bit-exact.

Three kinds of oracle, none produced by the code under test:

* digests of six closed-loop trials recorded with the reference step (main's code at 38abe63
  before any of the speed work; re-recorded from it once the support rule was added): every record (decisions, probabilities, estimates, plans, inputs) and the
  trial's labels and success detail;
* main's decision code kept as ``handctl.cli.experiments.p2gi_reference``, run side by side
  on the same simulated trials (``np.array_equal`` per step) and on hypothesis-generated
  inputs (map frames, plans, decoder inputs);
* main's formulas written out here for the fakes' float arithmetic.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from handctl.cli.experiments.p2gi_reference import (
    ReferenceController,
    ReferencePlanner,
    ReferencePointCloudMap,
    reference_joints_at,
    reference_predict,
    reference_predict_proba,
)
from handctl.cli.experiments.p2gi_sim import TrialResult, run_trial
from handctl.hands import GraspPosture, allegro_p2gi
from handctl.p2gi import Decoders, FingerPlanner, MapConfig, P2GIController, PointCloudMap, load_baseline
from handctl.sim.fakes.pose import _quat_mul_f, _small_rotation
from handctl.sim.scene.reach import _minimum_jerk_1, minimum_jerk
from handctl.types import Pose, ProximityFrame

HAND = allegro_p2gi()
KIN = HAND.kinematics
DEC = load_baseline()
FAST = settings(max_examples=60, deadline=None)

#: (object, posture, subject, trial, seed, self_occlusion, assigned) -> sha256 of the trial.
#: First recorded on main at 38abe63 before any speed work; re-recorded once when the support
#: rule and the retrained baseline changed the algorithm (merge of p2giacc), from
#: ReferenceController (main's straightforward step plus the support rule), not the fast path;
#: re-recorded again from ReferenceController when the decision gate (decision.py) and the
#: retrained baseline changed the algorithm (p2giacc4); and again from ReferenceController when
#: the planner's rod became a capsule as long as the scan (handctl/p2gi/rod.py) and the
#: baseline was retrained with it (p2giacc5).
RECORDED = [
    ("SS", "precision", 2, 1, 5, False, False, "6ddbd1595e7d4663b464dee98294a7f449bf3efd7d4202362121831fc3d667c1"),
    ("MC", "lateral", 1, 0, 0, False, False, "c4fc76c67d2545c3a3c7d2ac0c3d4a95f4bca8c17c5d139e7112c329d29b4bd9"),
    ("pencil", "power", 0, 0, 3, False, False, "52de7c61d630d3d46af2021e442983b1aa3ab9c59c7b7061ca47970d44ea617f"),
    ("PL", "precision", 3, 2, 1, False, False, "d88f42b2c470d0d630f82019e831792a356ad84fb3461f2aa0c64f573dfcb977"),
    ("LS", "power", 1, 0, 2, True, False, "f28ff49fdb90ecd7c235e50b864058f6a705e7bc874bb0273dd618661cd97363"),
    ("MC", "power", 1, 0, 0, False, True, "c265c5a69ac919a13bbdbe37be8a31ef561b8c5479925e0f8d9f1563708fafe6"),
]


def _digest(r: TrialResult) -> str:
    h = hashlib.sha256()

    def put(x: object) -> None:
        h.update(np.ascontiguousarray(np.asarray(x, dtype=np.float64), dtype="<f8").tobytes())

    for rec in r.records:
        h.update(rec.posture.value.encode())
        h.update(rec.plan.posture.value.encode())
        put([rec.t, rec.n_points, rec.size_m, rec.phase, rec.moving, rec.closing, rec.ramp_gain])
        for a in (rec.probabilities, rec.offset_hand_m, rec.centre_hand_m, rec.cloud_centre_hand_m,
                  rec.plan.q_open, rec.plan.q_target, rec.plan.contacts_hand_m, rec.plan.closure_at_contact,
                  rec.posture_input, rec.shape_input):
            put(a)
    for a in r.offset_true_hand_mm + r.centre_true_hand_mm:
        put(a)
    h.update(repr((r.success, sorted(r.success_detail.items()))).encode())
    return h.hexdigest()


def _run(case: tuple[object, ...], controller: type[P2GIController] = P2GIController) -> TrialResult:
    spec, p, subject, trial, seed, occlusion, assigned = case[:7]
    return run_trial(str(spec), str(p), Decoders(None, None) if assigned else DEC, subject=int(subject),  # type: ignore[call-overload]
                     trial=int(trial), seed=int(seed), self_occlusion=bool(occlusion),
                     assigned=str(p) if assigned else None, controller=controller)


@pytest.mark.parametrize("case", RECORDED, ids=[f"{c[0]}-{c[1]}-s{c[4]}" for c in RECORDED])
def test_closed_loop_trials_reproduce_the_recorded_digests(case: tuple[object, ...]) -> None:
    assert _digest(_run(case)) == case[7]


@pytest.mark.parametrize("case", [RECORDED[0], RECORDED[4]], ids=["SS-precision", "LS-power-occlusion"])
def test_every_step_equals_the_reference_controller(case: tuple[object, ...]) -> None:
    fast, ref = _run(case), _run(case, ReferenceController)
    assert len(fast.records) == len(ref.records)
    for a, b in zip(fast.records, ref.records, strict=True):
        assert (a.t, a.n_points, a.posture, a.size_m, a.phase, a.moving, a.ramp_gain) == \
            (b.t, b.n_points, b.posture, b.size_m, b.phase, b.moving, b.ramp_gain)
        for x, y in ((a.probabilities, b.probabilities), (a.offset_hand_m, b.offset_hand_m),
                     (a.centre_hand_m, b.centre_hand_m), (a.posture_input, b.posture_input),
                     (a.shape_input, b.shape_input), (a.plan.q_open, b.plan.q_open),
                     (a.plan.q_target, b.plan.q_target), (a.plan.contacts_hand_m, b.plan.contacts_hand_m),
                     (a.plan.closure_at_contact, b.plan.closure_at_contact)):
            assert np.array_equal(x, y, equal_nan=True)
    assert fast.success == ref.success and fast.success_detail == ref.success_detail


# -- the planner ---------------------------------------------------------------------------
PLANNER, REF_PLANNER = FingerPlanner(HAND), ReferencePlanner(HAND)
coord = st.floats(-0.1, 0.2, allow_nan=False)


@FAST
@given(posture=st.sampled_from(list(GraspPosture)), centre=st.tuples(coord, coord, coord),
       size=st.floats(-0.01, 0.15, allow_nan=False),
       axis=st.none() | st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)),
       phase=st.floats(-0.5, 1.5, allow_nan=False))
def test_plan_equals_the_reference(posture: GraspPosture, centre: tuple[float, float, float], size: float,
                                   axis: tuple[float, float, float] | None, phase: float) -> None:
    a = PLANNER.plan(posture, centre, size, axis)
    b = REF_PLANNER.plan(posture, centre, size, axis)
    assert a.posture is b.posture
    for x, y in ((a.q_open, b.q_open), (a.q_target, b.q_target), (a.contacts_hand_m, b.contacts_hand_m),
                 (a.closure_at_contact, b.closure_at_contact), (a.joints_at(phase), reference_joints_at(b, phase))):
        assert np.array_equal(x, y, equal_nan=True)


def test_plan_reaches_the_object_on_the_generated_range() -> None:
    # the property test above exercises the contact branch, not only "never touches"
    plan = PLANNER.plan(GraspPosture.POWER, (0.05, 0.0, 0.07), 0.05)
    touching = plan.closure_at_contact < 1
    assert touching.any() and np.isfinite(plan.contacts_hand_m[touching]).all()


# -- the map ----------------------------------------------------------------------------------
def _pose(xyz: tuple[float, float, float], rv: tuple[float, float, float]) -> Pose:
    v = np.asarray(rv, dtype=np.float64)
    ang = float(np.linalg.norm(v))
    q = np.array([0, 0, 0, 1.0]) if ang == 0 else np.append(v / ang * math.sin(ang / 2), math.cos(ang / 2))
    return Pose(timestamp=0.0, position_m=np.asarray(xyz, dtype=np.float64), orientation_xyzw=q)


frames = st.lists(st.tuples(
    hnp.arrays(np.float64, 16, elements=st.floats(-5.0, 130.0) | st.just(np.nan)),
    st.tuples(st.floats(-0.05, 0.05), st.floats(-0.05, 0.05), st.floats(-0.05, 0.05)),
    st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)),
    st.integers(0, 2),  # which of three joint vectors (repeats hit the ray cache)
    st.booleans(),  # repeat the previous timestamp
), min_size=1, max_size=25)


@FAST
@given(stream=frames, spacing=st.sampled_from([0.0, 0.004, 0.01]), cap=st.sampled_from([16, 1024]),
       keep=st.sampled_from([0, 5, 256]))
def test_map_updates_and_views_equal_the_reference(stream: list[tuple[np.ndarray, tuple[float, float, float],
                                                                      tuple[float, float, float], int, bool]],
                                                   spacing: float, cap: int, keep: int) -> None:
    cfg = MapConfig(min_spacing_m=spacing, max_points=cap, rejected_keep=keep)
    fast, ref = PointCloudMap(HAND, cfg), ReferencePointCloudMap(HAND, cfg)
    qs = [KIN.clamp(np.full(16, v)) for v in (0.1, 0.5, 0.9)]
    t = 0.0
    for d, xyz, rv, qi, repeat in stream:
        t += 0.0 if repeat else 0.01
        valid = np.isfinite(d) & (np.arange(16) % 7 != 3)
        frame = ProximityFrame(timestamp=t, distance_mm=d, valid=valid, status=np.zeros(16, np.uint8))
        pose = _pose(xyz, rv)
        assert fast.update(frame, pose, qs[qi]) == ref.update(frame, pose, qs[qi])
        va, vb = fast.view(pose), ref.view(pose)
        for x, y in ((va.object_hand_m, vb.object_hand_m), (va.floor_hand_m, vb.floor_hand_m),
                     (va.outside_hand_m, vb.outside_hand_m)):
            assert np.array_equal(x, y)
        assert np.array_equal(va.floor_height_m, vb.floor_height_m, equal_nan=True)
    assert np.array_equal(fast.world_points_m, ref.world_points_m)
    assert np.array_equal(fast.floor_heights_m, ref.floor_heights_m)
    assert np.array_equal(fast.rejected_world_m, ref.rejected_world_m)


@FAST
@given(n_plane=st.integers(0, 40), n_obj=st.integers(0, 40), tilt=st.sampled_from([0.0, 0.0, 0.3, 1.2]),
       noise=st.sampled_from([0.0, 0.001, 0.004]), seed=st.integers(0, 2**16), ties=st.booleans())
def test_floor_layer_equals_the_reference(n_plane: int, n_obj: int, tilt: float, noise: float, seed: int,
                                          ties: bool) -> None:
    # a (possibly tilted) table patch under an object; repeated calls and a changed point
    # exercise the layer cache
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-0.06, 0.06, (n_plane, 2))
    zp = 0.01 + tilt * xy[:, 0] + rng.normal(0, noise, n_plane)
    if ties:
        zp = np.round(zp, 3)
    obj = rng.uniform([-0.03, -0.03, 0.012], [0.03, 0.03, 0.08], (n_obj, 3))
    pts = np.vstack([np.column_stack([xy, zp]), obj])
    fast, ref = PointCloudMap(HAND), ReferencePointCloudMap(HAND)
    for world in (pts, pts, pts[::-1], np.vstack([pts, [[0.0, 0.0, 0.0105]]])):
        for heights in (None, world[:, 2] - 0.002):
            (ma, ha), (mb, hb) = fast.floor_mask(world, heights), ref.floor_mask(world, heights)
            assert np.array_equal(ma, mb) and np.array_equal(ha, hb, equal_nan=True)


def _reference_near(cand: np.ndarray, stored: np.ndarray, spacing2: float) -> np.ndarray:
    return np.asarray(np.min(np.sum((cand[:, None, :] - stored[None, :, :]) ** 2, axis=-1), axis=1) < spacing2)


@FAST
@given(stored=hnp.arrays(np.float64, st.tuples(st.integers(1, 40), st.just(3)), elements=st.floats(-1.0, 1.0)),
       picks=st.lists(st.tuples(st.integers(0, 39), st.integers(0, 2), st.sampled_from([-1.0, 1.0]),
                                st.integers(-2, 2)), min_size=1, max_size=16),
       spacing=st.sampled_from([0.001, 0.004, 0.0123]))
def test_spacing_test_is_the_element_wise_sum_even_at_the_threshold(stored: np.ndarray, picks: list[tuple[int, int, float, int]],
                                                                    spacing: float) -> None:
    # candidates exactly one spacing (give or take an ulp) from a stored point along an axis:
    # the squared distance rounds to either side of spacing ** 2
    m = PointCloudMap(HAND, MapConfig(min_spacing_m=spacing))
    m._store(stored, np.zeros(len(stored)))
    cand = []
    for i, ax, sign, ulps in picks:
        c = stored[i % len(stored)].copy()
        step = spacing
        for _ in range(abs(ulps)):
            step = float(np.nextafter(step, np.inf if ulps > 0 else -np.inf))
        c[ax] += sign * step
        cand.append(c)
    cand_a = np.array(cand)
    assert np.array_equal(m._near_stored(cand_a, spacing ** 2), _reference_near(cand_a, stored, spacing ** 2))


# -- the decoders ----------------------------------------------------------------------------------
@FAST
@given(xp=hnp.arrays(np.float64, st.tuples(st.integers(1, 4), st.just(32)), elements=st.floats(-200, 200)),
       xs=hnp.arrays(np.float64, st.tuples(st.integers(1, 4), st.just(48)), elements=st.floats(-200, 200)))
def test_decoders_equal_the_reference_forward_pass(xp: np.ndarray, xs: np.ndarray) -> None:
    assert DEC.posture is not None and DEC.shape is not None
    assert np.array_equal(DEC.posture.predict_proba(xp), reference_predict_proba(DEC.posture, xp))
    assert np.array_equal(DEC.shape.predict(xs), reference_predict(DEC.shape, xs))
    assert np.array_equal(DEC.posture.predict_proba(xp[0]), reference_predict_proba(DEC.posture, xp[0]))


# -- the fakes' float arithmetic: main's numpy formulas ------------------------------------------------
@FAST
@given(st.floats(allow_nan=True, allow_infinity=True) | st.floats(-0.1, 1.1))
def test_minimum_jerk_of_one_number_is_the_array_version(tau: float) -> None:
    assert np.array_equal(_minimum_jerk_1(tau), float(minimum_jerk(tau)), equal_nan=True)


def _main_small_rotation_quat(rv: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(rv))
    if angle == 0.0:
        return np.array([0.0, 0.0, 0.0, 1.0])
    axis = rv / angle
    return np.concatenate([axis * math.sin(angle / 2), [math.cos(angle / 2)]])


def _main_quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz])


@FAST
@given(rv=hnp.arrays(np.float64, 3, elements=st.floats(-0.01, 0.01)),
       q=hnp.arrays(np.float64, 4, elements=st.floats(-1.0, 1.0)).filter(lambda v: float(np.abs(v).max()) > 0.1))
def test_pose_jitter_on_floats_is_mains_numpy_arithmetic(rv: np.ndarray, q: np.ndarray) -> None:
    old = _main_quat_mul(_main_small_rotation_quat(rv), q)
    old = old / np.linalg.norm(old)
    qx, qy, qz, qw = _quat_mul_f(_small_rotation(rv.tolist()), q.tolist())
    norm = math.sqrt(((qx * qx + qy * qy) + qz * qz) + qw * qw)
    assert np.array_equal(np.array([qx / norm, qy / norm, qz / norm, qw / norm]), old)


def test_allegro_fake_state_is_mains_closure_and_status() -> None:
    from handctl.sim import SimWorld
    from handctl.sim.fakes.allegro import SimAllegroHand
    from handctl.sim.scene import Scene
    from handctl.types import DigitStatus

    world = SimWorld(seed=3)
    Scene([]).attach(world)
    rng = np.random.default_rng(7)
    with SimAllegroHand(world=world) as hand:
        hand.enable()
        for _ in range(60):
            if rng.random() < 0.6:
                hand.set_joint_positions(KIN.lower + rng.random(16) * (KIN.upper - KIN.lower))
            world.advance(float(rng.uniform(0.0, 0.2)))
            state = hand.read()
            q = state.joint_angles_rad
            assert q is not None
            frac = (q - KIN.lower) / (KIN.upper - KIN.lower)
            closure = [float(np.mean(frac[4 * i + 1: 4 * i + 4])) for i in range(4)]
            remaining = hand._history[-1].target - q
            status = []
            for i in range(4):
                r = remaining[4 * i: 4 * i + 4]
                status.append(DigitStatus.STOPPED if np.all(np.abs(r) < 1e-12) else
                              DigitStatus.CLOSING if float(np.sum(r[1:])) > 0 else DigitStatus.OPENING)
            assert np.array_equal(state.closure, closure)
            assert state.status.tolist() == [int(s) for s in status]
            # the newest segment found from the end is the one a forward scan finds
            for t in (world.now(), world.now() - 0.013, world.now() - 1.9):
                seg = hand._history[0]
                for s in hand._history:
                    if s.t0 <= t:
                        seg = s
                    else:
                        break
                assert np.array_equal(hand.joint_angles_at(t), seg.at(t, hand._v))

