"""Forward kinematics against transforms composed by hand (scipy rotations), limits, layout."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from handctl.errors import CommandRangeError
from handctl.sim.scene import AllegroKinematics, p2gi_layout

K = AllegroKinematics()
L_FINGER = 0.054 + 0.0384 + 0.0267  # proximal + medial + distal-to-tip-centre


def test_middle_finger_straight_and_flexed_at_the_mcp() -> None:
    q = K.zero_pose()
    np.testing.assert_allclose(K.fingertips(q)[0, 1], [0.0, 0.0, 0.0007 + 0.0164 + L_FINGER], atol=1e-12)
    q[5] = math.pi / 2  # mfj1: the finger points along the palmar normal +x
    np.testing.assert_allclose(K.fingertips(q)[0, 1], [L_FINGER, 0.0, 0.0007 + 0.0164], atol=1e-12)


def test_index_abduction_then_flexion_matches_a_hand_composed_transform() -> None:
    a, b = 0.3, 0.8
    q = K.zero_pose()
    q[0], q[1] = a, b
    rx = Rotation.from_euler("x", -0.08726646255).as_matrix()
    rz = Rotation.from_euler("z", a).as_matrix()
    ry = Rotation.from_euler("y", b).as_matrix()
    expected = np.array([0, 0.0435, -0.001542]) + rx @ rz @ (np.array([0, 0, 0.0164]) + ry @ [0, 0, L_FINGER])
    np.testing.assert_allclose(K.fingertips(q)[0, 0], expected, atol=1e-12)


def test_thumb_chain_matches_a_hand_composed_transform() -> None:
    q = K.zero_pose()
    q[12:16] = [0.9, 0.4, 0.6, 0.5]
    base = Rotation.from_euler("ZYX", [-1.5707963259, -1.65806278845, 0.0]).as_matrix()  # Rz(yaw) Ry(pitch) Rx(roll)
    r0 = Rotation.from_rotvec([-0.9, 0, 0]).as_matrix()  # axis -x
    r1 = Rotation.from_rotvec([0, 0, 0.4]).as_matrix()
    r2 = Rotation.from_rotvec([0, 0.6, 0]).as_matrix()
    r3 = Rotation.from_rotvec([0, 0.5, 0]).as_matrix()
    p = np.array([-0.0182, 0.019333, -0.045987])
    tip = p + base @ r0 @ (np.array([-0.027, 0.005, 0.0399]) + r1 @ (np.array([0, 0, 0.0177]) + r2 @ (
        np.array([0, 0, 0.0514]) + r3 @ np.array([0, 0, 0.0423]))))
    np.testing.assert_allclose(K.fingertips(q)[0, 3], tip, atol=1e-12)


def test_batch_equals_one_at_a_time() -> None:
    rng = np.random.default_rng(0)
    qs = rng.uniform(K.lower, K.upper, (20, 16))
    batch = K.forward(qs)
    for i in (0, 7, 19):
        one = K.forward(qs[i])
        np.testing.assert_allclose(batch.pos[i], one.pos[0], atol=1e-15)
        np.testing.assert_allclose(batch.rot[i], one.rot[0], atol=1e-15)
    r = batch.rot.reshape(-1, 3, 3)
    np.testing.assert_allclose(r @ r.transpose(0, 2, 1), np.broadcast_to(np.eye(3), r.shape), atol=1e-12)


def test_thumb_zero_pose_is_clamped_and_limits_are_checked() -> None:
    zero = K.zero_pose()
    assert zero[12] == pytest.approx(0.263) and np.count_nonzero(zero) == 1
    K.check(zero)
    with pytest.raises(CommandRangeError, match="thj0_rot"):
        K.check(np.zeros(16))
    assert K.limits()["ffj1_mcp"] == (-0.196, 1.61)


def test_layout_is_the_papers_16_sensors() -> None:
    mounts = p2gi_layout(K)
    assert len(mounts) == 16
    per_finger = np.bincount([K.link_frame(m.link)[0] for m in mounts])
    assert per_finger.tolist() == [5, 4, 4, 3]
    for m in mounts:
        d = np.array(m.beam_direction)
        tilt = math.degrees(math.acos(np.clip(d[0], -1, 1)))
        if m.name.endswith(("proximal", "medial")):
            assert tilt == pytest.approx(20.0)
        elif m.name.endswith("tip45"):
            assert tilt == pytest.approx(45.0)
        elif m.name.endswith("tip"):
            assert tilt == pytest.approx(0.0)
        else:
            assert m.name == "index_lateral" and d[1] == pytest.approx(1.0)
    # the two segment sensors of a finger tilt in opposite directions along it
    assert mounts[0].beam_direction[2] < 0 < mounts[1].beam_direction[2]
