"""The seven-stage pipeline (seed 002 Sec. V-A): every transition, going back from every
stage, the demonstration hand, reachability and the five-nearest-neighbour vote."""

from __future__ import annotations

import math

import numpy as np
import pytest

from handctl.cursor.grasps import (
    GraspCandidate,
    GripDatabase,
    SceneObject,
    TableScene,
    angle_deg,
    demonstration_unreachable,
    rotate_about_object,
)
from handctl.cursor.pipeline import GraspPipeline, Stage
from handctl.cursor.selectors import Activation
from handctl.grips import load_library

SCENE = TableScene(objects=(SceneObject("bottle", 0.0, 0.05, 0.05, 0.25), SceneObject("can", 0.2, 0.05, 0.04, 0.12)))
_T = [0.0]


def _send(p: GraspPipeline, inp: int, *, first: bool = True, dt: float = 0.0) -> Stage:
    _T[0] += 1.0
    p.handle(Activation(inp, _T[0], dt, first))
    return p.stage


def _to(stage: Stage) -> GraspPipeline:
    p = GraspPipeline(SCENE)
    route = {Stage.INITIALIZATION: [], Stage.OBJECT_SELECTION: [1, 1], Stage.INITIAL_REVIEW: [1, 1, 2],
             Stage.PLANNER_INITIALIZATION: [1, 1, 2, 2], Stage.REFINEMENT: [1, 1, 2, 2, 2],
             Stage.FINAL_REVIEW: [1, 1, 2, 2, 2, 2], Stage.CONFIRMATION: [1, 1, 2, 2, 2, 2, 2]}[stage]
    for inp in route:
        _send(p, inp)
    assert p.stage is stage
    return p


def test_initialization_runs_recognition_then_accepts_or_reruns() -> None:
    runs = []
    p = GraspPipeline(SCENE, recognize=lambda: runs.append(1) or SCENE, recognition_s=60.0)
    p.handle(Activation(1, 0.0))
    assert p.recognized and runs == [1] and p.stage is Stage.INITIALIZATION
    assert p.handle(Activation(1, 30.0)) is None  # recognition still running: ignored
    p.handle(Activation(2, 61.0))  # re-run
    assert runs == [1, 1]
    p.handle(Activation(1, 122.0))
    assert p.stage is Stage.OBJECT_SELECTION


def test_object_selection_cycles_with_1_and_selects_with_2() -> None:
    p = _to(Stage.OBJECT_SELECTION)
    assert p.highlighted_object.name == "bottle"
    _send(p, 1)
    assert p.highlighted_object.name == "can"
    _send(p, 1)
    assert p.highlighted_object.name == "bottle"  # the list wraps
    assert _send(p, 2) is Stage.INITIAL_REVIEW
    assert p.grasps and all(g.object == "bottle" for g in p.grasps)


def test_initial_review_lists_library_grips_reachable_first() -> None:
    p = _to(Stage.INITIAL_REVIEW)
    library = load_library()
    assert all(g.grip in library for g in p.grasps)
    flags = [g.reachable for g in p.grasps]
    assert True in flags and False in flags
    assert flags == sorted(flags, reverse=True)  # unreachable ones at the end
    first = p.current_grasp
    _send(p, 1)
    assert p.current_grasp != first
    assert _send(p, 2) is Stage.PLANNER_INITIALIZATION and p.chosen == p.current_grasp


def test_planner_initialization_accepts_to_confirmation_or_refines() -> None:
    assert _send(_to(Stage.PLANNER_INITIALIZATION), 1) is Stage.CONFIRMATION
    assert _send(_to(Stage.PLANNER_INITIALIZATION), 2) is Stage.REFINEMENT


def test_refinement_rotates_the_demonstration_hand_and_reranks() -> None:
    p = _to(Stage.REFINEMENT)
    n0 = p.demo_normal.copy()
    _send(p, 4)  # first activation: dt 0
    for _ in range(45):  # 45 frames of 1/32 s at 20 deg/s about z
        _send(p, 4, first=False, dt=1 / 32)
    assert p.demo_rz_deg == pytest.approx(45 * 20 / 32)
    assert angle_deg(p.demo_normal, rotate_about_object(n0, 0.0, 45 * 20 / 32)) < 1e-6
    reach = [g for g in p.grasps if g.reachable]
    angles = [angle_deg(g.palm_normal, p.demo_normal) for g in reach]
    assert angles == sorted(angles)  # reachable grasps ranked by closeness to the demonstration
    assert any(g.source == "planner" for g in p.grasps)  # the on-line planner added grasps
    for _ in range(10):
        _send(p, 3, first=False, dt=1 / 32)
    assert p.demo_rx_deg == pytest.approx(10 * 20 / 32)
    assert _send(p, 2) is Stage.FINAL_REVIEW


def test_final_review_and_confirmation() -> None:
    p = _to(Stage.FINAL_REVIEW)
    top = p.current_grasp
    _send(p, 1)
    assert p.current_grasp != top
    assert _send(p, 2) is Stage.CONFIRMATION
    assert _send(p, 1) is Stage.REFINEMENT  # the seed's way back from confirmation
    p = _to(Stage.CONFIRMATION)
    assert _send(p, 2) is Stage.EXECUTE and p.chosen is not None
    assert _send(p, 1) is Stage.EXECUTE  # nothing after execution


@pytest.mark.parametrize(("stage", "back_input", "previous"), [
    (Stage.OBJECT_SELECTION, 3, Stage.INITIALIZATION),
    (Stage.INITIAL_REVIEW, 3, Stage.OBJECT_SELECTION),
    (Stage.PLANNER_INITIALIZATION, 3, Stage.INITIAL_REVIEW),
    (Stage.REFINEMENT, 1, Stage.PLANNER_INITIALIZATION),
    (Stage.FINAL_REVIEW, 3, Stage.REFINEMENT),
    (Stage.CONFIRMATION, 3, Stage.FINAL_REVIEW),
    (Stage.CONFIRMATION, 1, Stage.REFINEMENT),
])
def test_every_stage_can_go_back(stage: Stage, back_input: int, previous: Stage) -> None:
    p = _to(stage)
    assert _send(p, back_input) is previous


def test_a_held_back_input_goes_back_only_once() -> None:
    p = _to(Stage.PLANNER_INITIALIZATION)
    _send(p, 3)
    for _ in range(20):
        _send(p, 3, first=False, dt=1 / 32)
    assert p.stage is Stage.INITIAL_REVIEW


def test_reachability_clearance_checks() -> None:
    bottle, can = SCENE.objects
    assert SCENE.reachable(bottle, (0.0, 1.0, 0.0))  # from the arm's side
    assert not SCENE.reachable(bottle, (0.0, 0.0, 1.0))  # from below the table
    assert not SCENE.reachable(bottle, (-1.0, 0.0, 0.0))  # the can is in the corridor (hand comes from +x)
    far = TableScene(objects=(SceneObject("far", 0.0, 1.2, 0.05, 0.2),))
    assert not far.reachable(far.objects[0], (0.0, 1.0, 0.0))  # beyond the arm's reach


def _cand(n: tuple[float, float, float], ok: bool) -> GraspCandidate:
    v = np.asarray(n, float) / np.linalg.norm(n)
    return GraspCandidate("bottle", "cylindrical", (float(v[0]), float(v[1]), float(v[2])), 0.5, reachable=ok)


def test_five_nearest_neighbour_vote() -> None:
    demo = (1.0, 0.0, 0.0)
    near = [(1.0, 0.1 * i, 0.0) for i in range(1, 6)]  # the five closest
    far = [(-1.0, 0.1 * i, 0.0) for i in range(1, 6)]
    two_bad = [_cand(n, ok) for n, ok in zip(near, [False, False, True, True, True])]
    three_bad = [_cand(n, ok) for n, ok in zip(near, [False, False, False, True, True])]
    assert not demonstration_unreachable(demo, two_bad + [_cand(n, False) for n in far])  # 2/5 < 50 %
    assert demonstration_unreachable(demo, three_bad + [_cand(n, True) for n in far])  # 3/5 >= 50 %
    assert not demonstration_unreachable(demo, three_bad[:4])  # fewer than five known: no verdict


def test_database_comes_from_the_grip_library_over_a_fan_of_approaches() -> None:
    cands = GripDatabase().database(SCENE.objects[0])
    assert {c.grip for c in cands} == {"cylindrical", "lateral", "standard_tripod_opened"}
    assert all(math.isclose(float(np.linalg.norm(c.palm_normal)), 1.0, rel_tol=1e-6) for c in cands)
    assert [c.quality for c in cands] == sorted((c.quality for c in cands), reverse=True)
