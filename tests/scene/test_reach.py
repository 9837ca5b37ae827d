"""Reach-to-grasp trials: contacts on the surface, posture relations, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from handctl.sim.scene import P2GI_TASKS, GraspPosture, SubjectStyle, minimum_jerk, parse_object, plan_reach

#: known gaps (docs/scene.md): lateral pinches of very thin or thin round objects where one
#: side of the pinch does not reach the object for some subjects
ONE_SIDED: set[tuple[str, str]] = set()
ADL = [("can", "power"), ("jar", "power"), ("rubiks", "precision"), ("pencil", "precision"),
       ("card", "lateral"), ("file", "lateral")]


@pytest.mark.parametrize(("name", "posture"), [(o, p.value) for o, p in P2GI_TASKS] + ADL)
def test_grasp_contacts_lie_on_the_object_and_oppose(name: str, posture: str) -> None:
    obj = parse_object(name)
    for subject in (0, 3):
        tr = plan_reach(obj, posture, style=SubjectStyle.draw(subject, 1, seed=2))
        assert tr.table_clear
        fingers = {c.finger for c in tr.contacts}
        if (name, posture) in ONE_SIDED:
            assert fingers, f"{name} {posture}: no contact"
        elif posture == "power":  # the thumb may pass a thin object; the fingers wrap it
            assert len(fingers) >= 2, f"{name} {posture}: contacts {fingers}"
        else:  # pinches oppose the thumb to a finger
            assert "thumb" in fingers and len(fingers) >= 2, f"{name} {posture}: contacts {fingers}"
        for c in tr.contacts:
            assert abs(float(obj.sdf(c.point_m[None, :])[0])) < 1e-4  # on the surface, 0.1 mm
        q = tr.joints(tr.close_start_s + tr.close_s)
        np.testing.assert_allclose(q, tr.q_grasp)
        assert np.all(q >= tr.q_grasp * 0 + np.array(_limits()[0]) - 1e-9)
        assert np.all(q <= np.array(_limits()[1]) + 1e-9)


def _limits() -> tuple[np.ndarray, np.ndarray]:
    from handctl.sim.scene import default_kinematics

    k = default_kinematics()
    return k.lower, k.upper


def _palm_gap(tr) -> float:
    from handctl.sim.scene import default_kinematics

    k = default_kinematics()
    face = np.array([k.palm_center_m[0] + k.palm_size_m[0] / 2, 0.0, -0.03])
    return float(tr.obj.sdf((tr.rot @ face + tr.grasp_m)[None, :])[0])


def test_power_grasps_bring_the_palm_close_and_precision_keeps_it_back() -> None:
    for name in ("MS", "MC", "SC"):
        obj = parse_object(name)
        for subject in range(4):
            style = SubjectStyle.draw(subject, 0, seed=5)
            power = _palm_gap(plan_reach(obj, GraspPosture.POWER, style=style))
            precision = _palm_gap(plan_reach(obj, GraspPosture.PRECISION, style=style))
            assert power < 0.025 and precision > 0.04, (name, subject, power, precision)


def test_aperture_peaks_near_two_thirds_and_closure_starts_at_75_percent() -> None:
    tr = plan_reach(parse_object("MC"), "power", style=SubjectStyle.draw(1, 0, seed=0))
    t = np.linspace(tr.t0, tr.close_start_s + tr.close_s, 400)
    mcp = np.array([tr.joints(x)[1] for x in t])  # index MCP flexion: low = open
    opened = t[np.argmin(mcp)]
    assert 0.6 * tr.reach_s <= opened - tr.t0 <= 0.76 * tr.reach_s
    before = [tr.joints(x) for x in t if x < tr.close_start_s - 1e-9]
    np.testing.assert_allclose(before[-1], tr.q_aperture, atol=1e-9)
    # the wrist follows the minimum-jerk profile: bell-shaped speed peaking mid-reach
    pos = np.array([tr.wrist_path(x)[0] for x in t])
    speed = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    peak = t[np.argmax(speed)] - tr.t0
    assert abs(peak - tr.reach_s / 2) < 0.02 * tr.reach_s
    assert float(minimum_jerk(0.5)) == pytest.approx(0.5)


def test_subjects_differ_and_a_seed_repeats() -> None:
    a = SubjectStyle.draw(0, 0, seed=1)
    assert a == SubjectStyle.draw(0, 0, seed=1)
    assert a != SubjectStyle.draw(1, 0, seed=1) and a != SubjectStyle.draw(0, 1, seed=1)
    obj = parse_object("MS")
    t1, t2 = plan_reach(obj, "precision", style=a), plan_reach(obj, "precision", style=a)
    np.testing.assert_array_equal(t1.q_grasp, t2.q_grasp)
    np.testing.assert_array_equal(t1.grasp_m, t2.grasp_m)


def test_lateral_pinch_approaches_the_object_from_the_radial_side() -> None:
    from handctl.sim import SimWorld
    from handctl.sim.scene import Scene

    obj = parse_object("PL")
    scene = Scene([obj]).attach(SimWorld(seed=0))
    tr = plan_reach(obj, "lateral", style=SubjectStyle.draw(0, 0, seed=0))
    tr.play(scene)
    i = scene.sensor_names.index("index_lateral")
    times = np.linspace(tr.t0 + 0.5 * tr.reach_s, tr.t0 + tr.reach_s, 30)
    seen = np.array([scene.true_distances(t)[i] for t in times])
    assert seen[0] > 0.1 and seen[-1] < 0.01  # far at first, then the plate comes up to it
    assert np.all(np.diff(seen) < 0)  # seen all the way in: the object approaches from the side


def test_postures_are_told_apart_from_the_sensors_on_unseen_subjects() -> None:
    """The hand-object relation differs by posture (seed 000): a linear read-out of the 16
    distances and the grasp phase late in the reach, fitted on six subjects, classifies the
    posture of four others far above the majority class (7/16)."""
    from handctl.sim import SimWorld
    from handctl.sim.scene import Scene

    postures = list(GraspPosture)
    rows, labels, subjects = [], [], []
    for subject in range(10):
        for name, posture in P2GI_TASKS:
            obj = parse_object(name)
            scene = Scene([obj]).attach(SimWorld(seed=0))
            tr = plan_reach(obj, posture, style=SubjectStyle.draw(subject, 0, seed=11))
            tr.play(scene)
            for u in (0.7, 0.8, 0.9):
                t = tr.t0 + u * tr.reach_s
                d = 1e3 * scene.true_distances(t)
                rows.append(np.r_[np.where(d <= 100.0, d, 120.0), 100.0 * tr.grasp_phase(t), 1.0])
                labels.append(postures.index(posture))
                subjects.append(subject)
    x, y, s = np.array(rows), np.array(labels), np.array(subjects)
    fit = s < 6
    w = np.linalg.lstsq(x[fit], np.eye(3)[y[fit]], rcond=None)[0]
    accuracy = float(np.mean(np.argmax(x[~fit] @ w, axis=1) == y[~fit]))
    assert accuracy > 0.75


@pytest.mark.parametrize(("name", "posture"), [(o, p.value) for o, p in P2GI_TASKS] + ADL)
def test_fingers_do_not_cut_through_the_object_on_the_way(name: str, posture: str) -> None:
    from handctl.sim.scene import approach_penetration

    obj = parse_object(name)
    for subject in (1, 2):
        tr = plan_reach(obj, posture, style=SubjectStyle.draw(subject, 0, seed=4))
        end = tr.close_start_s + tr.close_s
        def bodies(x: np.ndarray) -> np.ndarray:
            return np.minimum(obj.sdf(x), x[..., 2])  # the object and the table (z = 0)

        assert approach_penetration(tr, bodies, samples=60, until=end) < 0.002  # 2 mm of skin
        start = tr.wrist_path(tr.t0)[0]
        assert start[2] >= tr.grasp_m[2] - 1e-9  # the hand comes down onto the object, never up
