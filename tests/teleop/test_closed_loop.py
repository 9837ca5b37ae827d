"""The closed-loop subject of the demo: it corrects a constant decoder bias it can only see,
waits for the arm it sees, and the ball goes where the hand lets go of it."""

from __future__ import annotations

import numpy as np

from handctl.cli.experiments.teleop_closed_loop import BallWorld, ClosedLoopSubject, FeedbackParams
from handctl.cli.experiments.teleop_subject import HOME_HUMAN_M, OBJECTS_HUMAN_M, record_task_test

ROBOT_HOME = np.array([0.55, 0.0, 0.40])


def _world() -> BallWorld:
    return BallWorld(ROBOT_HOME + OBJECTS_HUMAN_M["ball"] - HOME_HUMAN_M, ROBOT_HOME + OBJECTS_HUMAN_M["place"] - HOME_HUMAN_M)


def test_the_subject_cancels_a_constant_bias_it_only_sees() -> None:
    # an ideal decoder plus a constant 8 cm offset: the arm shows the wrist displaced by `bias`;
    # integral correction of the seen error must end with the arm (not the wrist) at the goal
    bias = np.array([0.05, -0.04, 0.05])
    world = _world()
    subj = ClosedLoopSubject(0, 0, 0, world, lambda r: r - ROBOT_HOME + HOME_HUMAN_M)
    arm = ROBOT_HOME.copy()
    for _ in range(1500):  # 15 s
        emg = subj.step(arm, False)
        arm = subj.pose[:3] - HOME_HUMAN_M + ROBOT_HOME + bias
        if subj.phase != "above_ball":
            break
    assert emg.shape == (9,) and np.all(emg >= 0)
    goal = world.position_m + np.array([0.0, 0.0, FeedbackParams().hover_m])
    assert subj.phase == "at_ball"  # it saw the arm settle within tolerance above the ball
    assert np.linalg.norm(arm - goal) < 0.04
    assert np.linalg.norm(subj.correction + bias) < 0.03  # it learnt the offset, with the opposite sign


def test_the_subject_does_not_correct_a_moving_arm() -> None:
    # the arm it sees circles at 0.2 m/s (a robot still on its way, never settling): correcting
    # now would wind the transit into the intention, so it waits
    world = _world()
    subj = ClosedLoopSubject(0, 0, 0, world, lambda r: r - ROBOT_HOME + HOME_HUMAN_M)
    for k in range(300):
        w = 4.0 * 0.01 * k  # 0.05 m radius at 4 rad/s
        subj.step(ROBOT_HOME + 0.05 * np.array([np.cos(w), np.sin(w), 0.0]), False)
    assert np.linalg.norm(subj.correction) < 0.03


def test_same_seed_same_closed_loop_emg() -> None:
    runs = []
    for _ in range(2):
        subj = ClosedLoopSubject(3, 1, 0, _world(), lambda r: r - ROBOT_HOME + HOME_HUMAN_M)
        runs.append(np.array([subj.step(ROBOT_HOME, False) for _ in range(50)]))
    assert np.array_equal(runs[0], runs[1])


def test_ball_comes_only_within_reach_and_falls_where_let_go() -> None:
    w = _world()
    assert not w.on_grasp(w.position_m + np.array([0.07, 0.0, 0.0]))  # 7 cm off: the hand closes on air
    assert w.on_grasp(w.position_m + np.array([0.03, 0.02, 0.0]))
    w.follow(w.place_m + np.array([0.04, 0.0, 0.10]))
    w.on_release(w.place_m + np.array([0.04, 0.0, 0.10]))
    assert w.placed and np.allclose(w.position_m, w.place_m + np.array([0.04, 0.0, 0.0]))
    w2 = _world()
    w2.on_grasp(w2.position_m)
    w2.on_release(w2.place_m + np.array([0.0, 0.08, 0.0]))
    assert not w2.placed  # 8 cm beside the spot


def test_task_test_recording_is_shared_by_every_session() -> None:
    a, b = record_task_test(0, 1, 0, 20.0), record_task_test(0, 1, 3, 20.0)
    assert np.array_equal(a.targets, b.targets)  # one trajectory and FSR reading for every model of the subject
    assert not np.array_equal(a.emg_v, b.emg_v)  # each with its own electrodes and noise
    near = np.min([np.linalg.norm(a.pose[:, :3] - o, axis=1) for o in OBJECTS_HUMAN_M.values()], axis=0)
    assert np.mean(near < 0.08) > 0.1  # task-oriented: a good share of it at the objects
