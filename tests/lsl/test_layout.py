"""The frame <-> channel layout shared by LSL streams and XDF files (property-based)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.errors import ConfigError
from handctl.recording.layout import info_from_json, info_to_json, layout_for
from handctl.types import DeviceInfo, EMGChunk, FSRFrame, HandState, Pose, ProximityFrame

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)
times = st.floats(min_value=0, max_value=1e6, allow_nan=False)


@settings(max_examples=50, deadline=None)
@given(st.integers(1, 16), times, st.data())
def test_fsr_and_proximity_frames_survive_the_layout(n: int, t: float, data: st.DataObject) -> None:
    names = tuple(f"s{i}" for i in range(n))
    fsr = layout_for(DeviceInfo("FSRBand", "x://", "m", channels=names, sample_rate_hz=1000.0))
    m = data.draw(st.integers(1, 5))
    block = np.array(data.draw(st.lists(st.lists(finite, min_size=n, max_size=n), min_size=m, max_size=m)))
    v = block[0]
    e = data.draw(st.lists(finite, min_size=n, max_size=n))
    rows, stamps = fsr.rows(FSRFrame(t, block, e, 1000.0))
    assert rows.shape == (m, 2 * n) and np.array_equal(stamps, t + np.arange(m) / 1000.0)
    back = fsr.frame(rows[0], float(stamps[0]))  # one sample: a block of one
    np.testing.assert_array_equal(back.voltage_v, [v])
    np.testing.assert_array_equal(back.excitation_v, e)
    assert back.timestamp == t and fsr.labels[:n] == names and fsr.channel_count == 2 * n
    (whole,) = fsr.fsr_blocks(rows, stamps)  # every sample at once: the block again
    np.testing.assert_array_equal(whole.voltage_v, block)
    np.testing.assert_array_equal(whole.excitation_v, e)
    assert whole.timestamp == t

    prox = layout_for(DeviceInfo("ProximityArray", "x://", "m", channels=names))
    valid = np.array(data.draw(st.lists(st.booleans(), min_size=n, max_size=n)))
    dist = np.where(valid, np.abs(np.array(v)), np.nan)
    status = np.array(data.draw(st.lists(st.integers(0, 255), min_size=n, max_size=n)), dtype=np.uint8)
    rows, _ = prox.rows(ProximityFrame(t, dist, valid, status))
    back = prox.frame(rows[0], t)
    np.testing.assert_array_equal(back.valid, valid)
    np.testing.assert_array_equal(back.status, status)
    np.testing.assert_array_equal(back.distance_mm[valid], dist[valid])


@settings(max_examples=50, deadline=None)
@given(times, st.lists(finite, min_size=13, max_size=13), st.integers(0, 3), st.integers(0, 3), st.booleans())
def test_pose_survives_the_layout(t: float, v: list[float], tc: int, mc: int, ok: bool) -> None:
    lay = layout_for(DeviceInfo("PoseTracker", "x://", "m"))
    pose = Pose(t, v[0:3], v[3:7], v[7:10], v[10:13], tc, mc, ok)
    rows, _ = lay.rows(pose)
    back = lay.frame(rows[0], t)
    for f in ("position_m", "orientation_xyzw", "velocity_m_s", "angular_velocity_rad_s"):
        np.testing.assert_array_equal(getattr(back, f), getattr(pose, f))
    assert (back.tracker_confidence, back.mapper_confidence, back.confident) == (tc, mc, ok)
    assert lay.content_type == "MoCap" and lay.channels[0].unit == "meters"


@settings(max_examples=50, deadline=None)
@given(st.integers(1, 6), st.integers(0, 4), st.booleans(), st.booleans(), st.data())
def test_hand_state_survives_the_layout(n: int, j: int, force: bool, enabled: bool, data: st.DataObject) -> None:
    digits = tuple(f"d{i}" for i in range(n))
    joints = tuple(f"j{i}" for i in range(j))
    lay = layout_for(DeviceInfo("Hand", "x://", "m", digits=digits, joints=joints))
    arr = st.lists(finite, min_size=n, max_size=n)
    state = HandState(1.5, digits, data.draw(st.lists(st.integers(0, 4), min_size=n, max_size=n)), data.draw(arr),
                      data.draw(arr), joint_angles_rad=data.draw(st.lists(finite, min_size=j, max_size=j)) if j else None,
                      force_n=data.draw(arr) if force else None, assist_level=0.25 if force else None, enabled=enabled)
    rows, _ = lay.rows(state)
    back = lay.frame(rows[0], 1.5)
    assert back.digits == digits and back.enabled == enabled and back.assist_level == state.assist_level
    for f in ("status", "current_a", "closure"):
        np.testing.assert_array_equal(getattr(back, f), getattr(state, f))
    assert (back.force_n is None) == (state.force_n is None)
    if j:
        np.testing.assert_array_equal(back.joint_angles_rad, state.joint_angles_rad)


def test_emg_chunks_become_samples_in_microvolts() -> None:
    lay = layout_for(DeviceInfo("EMGChannel", "x://", "m", channels=("FDS", "EDC"), sample_rate_hz=1000.0))
    chunk = EMGChunk(2.0, [[1e-6, -2e-6], [3e-6, 4e-6]], 1000.0)
    rows, stamps = lay.rows(chunk)
    np.testing.assert_allclose(rows, [[1.0, -2.0], [3.0, 4.0]], rtol=1e-12)
    np.testing.assert_allclose(stamps, [2.0, 2.001])
    np.testing.assert_allclose(lay.chunk(rows, 2.0).samples_v, chunk.samples_v, rtol=1e-12)
    with pytest.raises(ValueError, match="3 EMG channels"):
        lay.rows(EMGChunk(0.0, np.zeros((1, 3)), 1000.0))


def test_device_info_round_trips_and_cameras_have_no_layout() -> None:
    info = DeviceInfo("FSRBand", "fsrband+serial:///dev/ttyACM0", "bands", channels=("a",), units="V",
                      sample_rate_hz=1000.0, limits={"excitation_v": (0, 3.3)}, serial_number="SN1",
                      extra={"bands": ["SBe"], "band_of_channel": [0]})
    assert info_from_json(info_to_json(info), source="t").to_dict() == info.to_dict()
    with pytest.raises(ConfigError, match="has no LSL stream layout"):
        layout_for(DeviceInfo("Camera", "sim://camera", "cam"))
    with pytest.raises(ConfigError, match="not a handctl device description"):
        info_from_json("{}", source="stream X")


def test_fsr_rows_are_cut_into_blocks_where_vin_or_timing_breaks() -> None:
    fsr = layout_for(DeviceInfo("FSRBand", "x://", "m", channels=("a", "b"), sample_rate_hz=100.0))
    ts = np.array([0.0, 0.01, 0.02, 0.03, 0.05, 0.06])  # a sample lost after 0.03
    exc = np.array([[0.1, 0.2]] * 2 + [[0.3, 0.2]] * 4)  # band a's Vin changes at 0.02
    rows = np.hstack([np.arange(12.0).reshape(6, 2), exc])
    blocks = fsr.fsr_blocks(rows, ts)
    assert [(b.timestamp, b.n_samples) for b in blocks] == [(0.0, 2), (0.02, 2), (0.05, 2)]
    assert [b.excitation_v.tolist() for b in blocks] == [[0.1, 0.2], [0.3, 0.2], [0.3, 0.2]]
    np.testing.assert_array_equal(np.vstack([b.voltage_v for b in blocks]), rows[:, :2])
