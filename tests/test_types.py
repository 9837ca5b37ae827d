import numpy as np
import pytest

from handctl.types import CommandMode, DeviceInfo, EMGChunk, FSRFrame, HandState, ImageFrame, Pose, ProximityFrame


def test_frame_arrays_are_read_only_copies() -> None:
    distances = np.array([10.0, 20.0])
    frame = ProximityFrame(0.0, distances, [True, True], [0, 0])
    distances[0] = 99.0
    assert frame.distance_mm[0] == 10.0
    with pytest.raises(ValueError):
        frame.distance_mm[0] = 1.0


def test_proximity_frame_rejects_mismatched_shapes() -> None:
    with pytest.raises(ValueError, match="one shape"):
        ProximityFrame(0.0, [1.0, 2.0], [True], [0, 0])


def test_pose_checks_quaternion_shape() -> None:
    with pytest.raises(ValueError, match="orientation_xyzw"):
        Pose(0.0, [0, 0, 0], [0, 0, 1])


def test_emg_chunk_sample_times() -> None:
    chunk = EMGChunk(2.0, np.zeros((4, 2)), 1000.0)
    assert chunk.n_samples == 4 and chunk.n_channels == 2
    np.testing.assert_allclose(chunk.sample_times(), [2.0, 2.001, 2.002, 2.003])
    with pytest.raises(ValueError):
        EMGChunk(0.0, np.zeros(4), 1000.0)  # 1-D samples are ambiguous
    with pytest.raises(ValueError):
        EMGChunk(0.0, np.zeros((4, 1)), 0.0)


def test_hand_state_needs_one_value_per_digit() -> None:
    with pytest.raises(ValueError, match="per digit"):
        HandState(0.0, ("a", "b"), [0, 0], [0.0], [0.0, 0.0])
    state = HandState(0.0, ("a", "b"), [0, 1], [0.0, 0.1], [0.0, 0.5])
    assert state.digit("b") == 1
    with pytest.raises(KeyError, match="digits are"):
        state.digit("c")


def test_fsr_and_image_shapes() -> None:
    with pytest.raises(ValueError):
        FSRFrame(0.0, [[1.0, 2.0]], [1.0], 1000.0)  # two sensors, one Vin
    with pytest.raises(ValueError):
        FSRFrame(0.0, [1.0, 2.0], [1.0, 1.0], 1000.0)  # a sample, not a block
    with pytest.raises(ValueError):
        FSRFrame(0.0, np.zeros((0, 2)), [1.0, 1.0], 1000.0)  # no sample
    with pytest.raises(ValueError):
        FSRFrame(0.0, [[1.0, 2.0]], [1.0, 1.0], 0.0)
    block = FSRFrame(2.0, np.ones((4, 3)), [0.1, 0.1, 0.2], 500.0)
    assert (block.n_samples, block.n_channels, block.duration_s, block.last_timestamp) == (4, 3, 0.008, 2.006)
    np.testing.assert_array_equal(block.sample_times(), [2.0, 2.002, 2.004, 2.006])
    with pytest.raises(ValueError):
        ImageFrame(0.0, np.zeros((4, 4, 2), dtype=np.uint8))


def test_device_info_limits_are_immutable_and_named() -> None:
    info = DeviceInfo("Hand", "sim://x", "m", digits=("a",), command_modes={"digit_velocity"}, limits={"velocity": (10, 297)})
    assert info.command_modes == frozenset({CommandMode.DIGIT_VELOCITY})
    assert info.limit("velocity") == (10.0, 297.0)
    with pytest.raises(KeyError, match="velocity"):
        info.limit("force")
    with pytest.raises(TypeError):
        info.limits["velocity"] = (0, 1)  # type: ignore[index]
    assert info.to_dict()["command_modes"] == ["digit_velocity"]
