"""The scene behind sim://proximity, sim://pose and sim://hand/allegro sharing one SimWorld."""

from __future__ import annotations

import numpy as np
import pytest

import handctl
from handctl.errors import CommandRangeError, NotEnabledError
from handctl.sim import SimWorld
from handctl.sim.scene import Scene, SubjectStyle, parse_object, plan_reach
from handctl.types import FaultKind


def _world(seed: int = 0, spec: str = "MC", posture: str = "power") -> tuple[SimWorld, Scene]:
    world = SimWorld(seed=seed)
    obj = parse_object(spec)
    scene = Scene([obj]).attach(world)
    plan_reach(obj, posture, style=SubjectStyle.draw(0, 0, seed=seed)).play(scene)
    return world, scene


def _record(seed: int, noise: float = 2.0) -> np.ndarray:
    world, _ = _world(seed)
    prox = handctl.open_proximity(f"sim://proximity?noise_mm={noise}", world=world)
    return np.array([prox.read().distance_mm for _ in range(150)])


def test_same_seed_same_frames_and_noise_is_seeded() -> None:
    a, b, c = _record(4), _record(4), _record(5)
    np.testing.assert_array_equal(a, b)
    both = np.isfinite(a) & np.isfinite(c)
    assert both.sum() > 50 and not np.array_equal(a[both], c[both])


def test_readings_are_ray_cast_truth_plus_2mm_noise_and_no_target_maps_to_status_7() -> None:
    world, scene = _world(1)
    prox = handctl.open_proximity("sim://proximity", world=world)
    errs, invalid = [], 0
    for _ in range(200):
        f = prox.read()
        true = 1e3 * scene.true_distances(f.timestamp)
        ok = f.valid
        errs.extend((f.distance_mm[ok] - true[ok]).tolist())
        invalid += int((~ok).sum())
        assert np.all(np.isnan(f.distance_mm[~ok])) and np.all(f.status[~ok] == 7) and np.all(f.status[ok] == 0)
        assert np.all(true[~ok] > 90.0)  # only far or absent targets are reported missing
        assert np.all(f.distance_mm[ok] == np.round(f.distance_mm[ok]))  # 1 mm register resolution
    assert len(errs) > 300 and invalid > 300
    assert 1.6 < np.std(errs) < 2.5 and abs(np.mean(errs)) < 0.4


def test_sample_and_hold_uses_the_scene_at_the_sample_instant() -> None:
    world, scene = _world(2)
    prox = handctl.open_proximity("sim://proximity?noise_mm=0&period_s=0.01", world=world)
    world.advance(1.237)  # the simulation stepped past several sensor periods
    f = prox.read()
    assert f.timestamp == pytest.approx(1.23)
    true = np.round(1e3 * scene.true_distances(1.23))
    np.testing.assert_array_equal(f.distance_mm[f.valid], true[f.valid])
    late = np.round(1e3 * scene.true_distances(1.237))
    assert not np.array_equal(late[f.valid], true[f.valid])  # the hand moved in between


def test_commanding_the_allegro_joints_moves_the_sensors() -> None:
    world = SimWorld(seed=3)
    hand = handctl.open_hand("sim://hand/allegro?watchdog_s=5", world=world)
    prox = handctl.open_proximity("sim://proximity?noise_mm=0&max_range_mm=254", world=world)
    assert world.extensions["scene"].hand is hand
    held = world.wrist_path(2.0)  # the default reach's end, at the default cylinder
    world.wrist_path = lambda t: held
    world.advance(1.9)
    before = prox.read()
    hand.enable()
    q = hand.read().joint_angles_rad.copy()
    q[1] = 1.0  # index MCP
    hand.set_joint_positions(q)
    world.advance(0.1)  # 4 rad/s: 1 rad takes 0.25 s
    mid = hand.read().joint_angles_rad
    assert mid[1] == pytest.approx(0.4, abs=1e-9)
    world.advance(0.3)
    after = prox.read()
    idx = [i for i, n in enumerate(prox.info.channels) if n.startswith("index")]
    # the middle and ring fingers' sensors look away from the index (the thumb may see it)
    others = [i for i, n in enumerate(prox.info.channels) if n.startswith(("middle", "ring"))]
    changed = ~np.isclose(np.nan_to_num(before.distance_mm, nan=-1), np.nan_to_num(after.distance_mm, nan=-1))
    assert changed[idx].any()
    # the wrist holds still, so those sensors keep their readings
    np.testing.assert_array_equal(np.nan_to_num(before.distance_mm[others], nan=-1),
                                  np.nan_to_num(after.distance_mm[others], nan=-1))
    with pytest.raises(CommandRangeError):
        hand.set_joint_positions(np.full(16, 3.0))


def test_allegro_watchdog_holds_the_joints_where_they_are() -> None:
    world = SimWorld(seed=0)
    hand = handctl.open_hand("sim://hand/allegro?watchdog_s=0.2&max_velocity_rad_s=1", world=world)
    hand.enable()
    q = hand.read().joint_angles_rad.copy()
    q[5] = 1.5
    hand.set_joint_positions(q)
    world.advance(1.0)
    state = hand.read()
    assert state.joint_angles_rad[5] == pytest.approx(0.2)  # 1 rad/s for the 0.2 s before expiry
    assert [f.kind for f in state.faults] == [FaultKind.WATCHDOG]
    world.advance(1.0)
    assert hand.read().joint_angles_rad[5] == pytest.approx(0.2) and not hand.read().faults


@pytest.mark.parametrize("late_call", ["heartbeat", "command"])
def test_allegro_watchdog_expiry_survives_a_late_heartbeat_or_command(late_call: str) -> None:
    """Nobody reads during the stall: the next heartbeat or command must not rewrite the
    past as if the watchdog had been refreshed in time."""
    world = SimWorld(seed=0)
    hand = handctl.open_hand("sim://hand/allegro?watchdog_s=0.2&max_velocity_rad_s=1", world=world)
    hand.enable()
    q = hand.read().joint_angles_rad.copy()
    q[5] = 1.5
    hand.set_joint_positions(q)
    world.advance(1.0)
    if late_call == "heartbeat":
        hand.heartbeat()
    else:
        q[5] = 0.2
        with pytest.raises(NotEnabledError):  # (no read in between: the command is the first call)
            hand.set_joint_positions(q)  # the trip disabled the hand (the latch rule of every Hand)
    assert hand.joint_angles_at(0.9)[5] == pytest.approx(0.2)
    state = hand.read()
    assert state.joint_angles_rad[5] == pytest.approx(0.2)
    assert [f.kind for f in state.faults] == [FaultKind.WATCHDOG]


def test_t265_model_error_below_5_percent_and_drift_below_1_percent() -> None:
    for seed in range(3):
        world, _ = _world(seed)
        path = world.wrist_path
        start = np.asarray(path(0.0)[0])
        pose = handctl.open_pose("sim://pose", world=world)
        assert pose.info.extra["model"] == "t265"
        rel = []
        for _ in range(400):
            p = pose.read()
            truth = np.asarray(path(p.timestamp)[0])
            travelled = np.linalg.norm(truth - start)
            if travelled > 0.1:
                rel.append(np.linalg.norm(p.position_m - truth) / travelled)
        assert 0 < max(rel) < 0.05
    # drift over an out-and-back cycle of the default reach
    world = SimWorld(seed=7)
    Scene([]).attach(world)
    pose = handctl.open_pose("sim://pose", world=world)
    first = pose.read().position_m
    for _ in range(799):
        last = pose.read()
    assert np.linalg.norm(last.position_m - first) < 0.01 * 0.6  # 1 % of the 0.6 m travelled


def test_proximity_models_and_options() -> None:
    from handctl.errors import ConfigError

    world = SimWorld(seed=0)
    with pytest.raises(ConfigError, match="16 sensors"):
        handctl.open_proximity("sim://proximity?sensors=17&model=scene", world=world)
    four = handctl.open_proximity("sim://proximity?sensors=4", world=world)
    assert four.model == "scene" and four.info.channels == ("index_proximal", "index_medial", "index_tip", "index_tip45")
    assert isinstance(world.extensions["scene"], Scene)  # the default scene was attached
    assert len(four.read()) == 4
    legacy = SimWorld(seed=0)
    handctl.open_hand("sim://hand", world=legacy)
    assert handctl.open_proximity("sim://proximity", world=legacy).model == "simple"
    assert "scene" not in legacy.extensions
    with pytest.raises(ConfigError):
        handctl.open_proximity("sim://proximity?model=raytrace", world=legacy)


def test_one_scene_drives_only_one_allegro_hand() -> None:
    world = SimWorld(seed=0)
    handctl.open_hand("sim://hand/allegro", world=world)
    with pytest.raises(ValueError, match="already"):
        handctl.open_hand("sim://hand/allegro?name=second", world=world)


def test_pose_drift_walks_again_after_reopen() -> None:
    """The drift random walk restarts with the sample numbers at open(): a reopened
    tracker's error evolves as a fresh one's does, not frozen at the last session's drift."""

    def errors(reopen: bool) -> np.ndarray:
        world = SimWorld(seed=3)
        pose = handctl.open_pose("sim://pose?model=simple&noise_m=0&drift_m_per_sqrt_s=0.01", world=world)
        if reopen:
            for _ in range(200):
                pose.read()
            pose.close()
            pose.open()
        out = []
        for _ in range(50):
            p = pose.read()
            out.append(p.position_m - np.asarray(world.wrist_path(p.timestamp)[0]))
        pose.close()
        return np.array(out)

    fresh, reopened = errors(False), errors(True)
    assert np.ptp(reopened, axis=0).max() > 1e-4  # it moves
    np.testing.assert_allclose(reopened, fresh, atol=1e-12)
