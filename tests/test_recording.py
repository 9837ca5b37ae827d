"""Recordings: exact round trip, crash safety, hostile files, replay as a backend."""

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import handctl
from handctl.errors import ConfigError, DataFileError, DeviceTimeoutError
from handctl.recording import Recorder, decode_frame, encode_frame, read_recording
from handctl.recording.format import MAGIC, encode_record
from handctl.sim import SimWorld
from handctl.testing import check_backend, frame_digest
from handctl.types import FaultKind, HandFault, HandState, ProximityFrame

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=60, deadline=None)
@given(t=finite, d=st.lists(st.floats(width=64), min_size=0, max_size=20), data=st.data())
def test_proximity_frames_round_trip_bit_exactly(t: float, d: list[float], data: st.DataObject) -> None:
    valid = data.draw(st.lists(st.booleans(), min_size=len(d), max_size=len(d)))
    status = data.draw(st.lists(st.integers(0, 255), min_size=len(d), max_size=len(d)))
    frame = ProximityFrame(t, d, valid, status)
    assert frame_digest(decode_frame(encode_frame(frame))) == frame_digest(frame)


def test_hand_state_with_faults_round_trips() -> None:
    state = HandState(1.5, ("a", "b"), [0, 3], [0.0, 0.2], [0.1, np.nan], joint_angles_rad=[0.1, 0.2, 0.3],
                      faults=(HandFault(FaultKind.STALL, 1.4, "b", "blocked"),), enabled=True)
    back = decode_frame(encode_frame(state))
    assert frame_digest(back) == frame_digest(state) and back.faults[0].kind is FaultKind.STALL


@settings(max_examples=200, deadline=None)
@given(junk=st.binary(max_size=200))
def test_arbitrary_bytes_raise_only_data_file_error(junk: bytes) -> None:
    try:
        decode_frame(junk)
    except DataFileError:
        pass


def test_object_arrays_are_refused(tmp_path: Path) -> None:
    payload = encode_frame(ProximityFrame(0.0, [1.0], [True], [0])).replace(b'"<f8"', b'"|O8"')
    with pytest.raises(DataFileError, match="unsupported dtype"):
        decode_frame(payload)


def _record(path: Path, seed: int = 1, n: int = 30, url: str = "sim://emg") -> list[str]:
    world = SimWorld(seed=seed)
    dev = handctl.open(url, world=world)
    digests = []
    with Recorder(path, dev.info, clock=world.clock, fsync=False) as rec:
        for _ in range(n):
            frame = dev.read()
            rec.write(frame)
            digests.append(frame_digest(frame))
    return digests


def test_a_torn_tail_loses_only_the_last_record(tmp_path: Path) -> None:
    path = tmp_path / "emg.hrec"
    _record(path, n=10)
    data = path.read_bytes()
    full = read_recording(path)
    assert len(full.frames) == 10 and not full.truncated
    for cut in range(1, 200, 7):  # crash at many points inside the last record
        torn = tmp_path / "torn.hrec"
        torn.write_bytes(data[:-cut])
        rec = read_recording(torn)
        assert len(rec.frames) == 9 and rec.truncated


def test_appending_after_a_crash_drops_the_torn_tail(tmp_path: Path) -> None:
    path = tmp_path / "emg.hrec"
    _record(path, n=5)
    path.write_bytes(path.read_bytes()[:-3])
    world = SimWorld(seed=2)
    emg = handctl.open_emg("sim://emg", world=world)
    with Recorder(path, emg.info, clock=world.clock, fsync=False) as rec:
        rec.write(emg.read())
    rec2 = read_recording(path)
    assert len(rec2.frames) == 5 and not rec2.truncated


def test_corruption_before_the_end_is_an_error_naming_the_file(tmp_path: Path) -> None:
    path = tmp_path / "emg.hrec"
    _record(path, n=5)
    data = bytearray(path.read_bytes())
    data[len(MAGIC) + 200] ^= 0x01
    path.write_bytes(bytes(data))
    with pytest.raises(DataFileError, match=r"emg\.hrec.*CRC"):
        read_recording(path)
    (tmp_path / "x.hrec").write_bytes(b"not a recording")
    with pytest.raises(DataFileError, match="bad magic"):
        read_recording(tmp_path / "x.hrec")
    (tmp_path / "h.hrec").write_bytes(MAGIC + encode_record(b'{"schema": "handctl.recording", "version": 99}'))
    with pytest.raises(DataFileError, match="version 99"):
        read_recording(tmp_path / "h.hrec")


def test_killed_process_loses_at_most_the_flush_interval(tmp_path: Path) -> None:
    path = tmp_path / "killed.hrec"
    script = textwrap.dedent(f"""
        import os, signal, handctl
        from handctl.sim import SimWorld
        from handctl.recording import Recorder
        world = SimWorld(seed=3)
        emg = handctl.open_emg("sim://emg", world=world)
        rec = Recorder({str(path)!r}, emg.info, clock=world.clock, flush_interval_s=0.1)
        rec.open()
        while world.now() < 1.0:
            rec.write(emg.read())
        os.kill(os.getpid(), signal.SIGKILL)   # no close(), no flush: a crash
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=60)
    assert out.returncode == -signal.SIGKILL
    frames = read_recording(path).frames
    last = frames[-1].timestamp + frames[-1].duration_s
    assert 1.0 - last <= 0.1 + 0.02 + 1e-9  # at most one flush interval (+ one 20 ms chunk) lost
    assert len(frames) >= 40


def test_replay_delivers_the_same_frames_on_the_recorded_schedule(tmp_path: Path) -> None:
    path = tmp_path / "prox.hrec"
    _record(path, n=20, url="sim://proximity")
    recorded = read_recording(path).frames
    with handctl.open_proximity(f"replay://{path}") as replay:
        assert replay.info.interface == "ProximityArray" and replay.info.extra["frames"] == 20
        played = [replay.read() for _ in range(20)]
        with pytest.raises(DeviceTimeoutError, match="ended"):
            replay.read()
    for a, b in zip(recorded, played):
        np.testing.assert_array_equal(a.distance_mm, b.distance_mm)
    gaps = np.diff([f.timestamp for f in played])
    np.testing.assert_allclose(gaps, np.diff([f.timestamp for f in recorded]))


def test_replay_speed_and_interface_checks(tmp_path: Path) -> None:
    path = tmp_path / "emg.hrec"
    _record(path, n=10)
    with handctl.open_emg(f"replay://{path}?speed=2") as fast:
        a, b = fast.read(), fast.read()
        assert b.timestamp - a.timestamp == pytest.approx(0.01)
    with pytest.raises(ConfigError, match="opens a EMGChannel, not a Hand"):
        handctl.open_hand(f"replay://{path}")
    with pytest.raises(DataFileError, match="cannot read"):
        handctl.open(f"replay://{tmp_path}/missing.hrec")


@pytest.mark.parametrize("url", ["sim://emg", "sim://fsr", "sim://pose"])
def test_replay_passes_the_conformance_kit(tmp_path: Path, url: str) -> None:
    def make(seed: int) -> object:
        path = tmp_path / f"{seed}-{url.replace('/', '_').replace(':', '')}.hrec"
        if not path.exists():
            _record(path, seed=seed, n=12, url=url)
        return handctl.open(f"replay://{path}", do_not_open=True)

    check_backend(make)


def test_record_command_writes_a_replayable_file(tmp_path: Path) -> None:
    out = tmp_path / "cli.hrec"
    from handctl.cli import main

    assert main(["record", "sim://pose", "--out", str(out), "--seconds", "0.5"]) == 0
    assert len(read_recording(out).frames) == 100  # 200 Hz for 0.5 s
    assert os.path.getsize(out) > 0


def test_appending_frames_of_a_different_device_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "emg.hrec"
    _record(path, n=3)
    world = SimWorld(seed=2)
    other = handctl.open_emg("sim://emg?channels=3", world=world)
    with pytest.raises(DataFileError, match=r"emg\.hrec.*channels"):
        Recorder(path, other.info, clock=world.clock, fsync=False).open()
    recording = read_recording(path)
    assert len(recording.frames) == 3 and len(recording.header.info["channels"]) == 1


def test_unwritable_path_is_a_data_file_error_naming_it(tmp_path: Path) -> None:
    world = SimWorld(seed=2)
    emg = handctl.open_emg("sim://emg", world=world)
    path = tmp_path / "missing-dir" / "emg.hrec"
    with pytest.raises(DataFileError, match="missing-dir"):
        Recorder(path, emg.info, clock=world.clock).open()


def test_replay_of_an_appended_file_keeps_timestamps_increasing(tmp_path: Path) -> None:
    from handctl.cli import main

    out = tmp_path / "twice.hrec"
    for _ in range(2):  # a second session appends, its clock starting at 0 again
        assert main(["record", "sim://pose", "--out", str(out), "--seconds", "0.05"]) == 0
    with handctl.open(f"replay://{out}") as replay:
        stamps = [replay.read(timeout=1.0).timestamp for _ in range(replay.info.extra["frames"])]
    steps = np.diff(stamps)
    assert len(stamps) == 20 and np.all(steps > 0)
    assert np.allclose(steps, 0.005)  # the 200 Hz spacing carries across the join


def test_replay_clock_is_the_wall_clock_only_when_a_speed_is_given(tmp_path: Path) -> None:
    from handctl.clock import SimClock, WallClock

    path = tmp_path / "emg.hrec"
    _record(path, n=5)
    with handctl.open_emg(f"replay://{path}") as offline:
        assert isinstance(offline.clock, SimClock)
        chunks = list(offline)  # iteration ends at the end of the file...
        assert len(chunks) == 5 and not offline.remaining
        with pytest.raises(DeviceTimeoutError, match="ended"):  # ...and only read() past it raises
            offline.read()
    with handctl.open_emg(f"replay://{path}?speed=100") as live:
        assert isinstance(live.clock, WallClock)
        assert len(list(live)) == 5
    with handctl.open_emg(f"replay://{path}?loop=true") as looping:
        frames = iter(looping)
        assert len([next(frames) for _ in range(12)]) == 12  # a looping replay keeps iterating


def test_record_several_devices_to_xdf_and_export_hrec(tmp_path: Path) -> None:
    from handctl.cli import main
    from handctl.recording.xdf import read_xdf

    xdf = tmp_path / "s.xdf"
    assert main(["record", "sim://emg?channels=2", "sim://pose", "--format", "xdf", "--out", str(xdf),
                 "--seconds", "0.2"]) == 0
    streams = {s.name: s for s in read_xdf(xdf)}
    assert streams["sim://emg?channels=2"].samples.shape == (200, 2)  # 1 kHz for 0.2 s, nothing dropped
    assert streams["sim://pose"].samples.shape == (40, 16)  # 200 Hz for 0.2 s
    assert main(["record", "sim://emg", "sim://pose", "--out", str(tmp_path / "x.hrec")]) == 2  # one device per .hrec
    hrec = tmp_path / "p.hrec"
    assert main(["record", "sim://pose", "--out", str(hrec), "--seconds", "0.1"]) == 0
    assert main(["recording", "export", str(hrec), "--xdf"]) == 0
    (pose,) = read_xdf(hrec.with_suffix(".xdf"))
    np.testing.assert_array_equal(pose.timestamps, [f.timestamp for f in read_recording(hrec).frames])


def _old_fsr_file(path: Path, info: dict) -> None:
    """A recording as handctl wrote FSR frames before they were blocks: one sample each,
    ``voltage_v`` (N,), no ``sample_rate_hz`` (the record layout of ``encode_frame``)."""
    import json
    import struct

    from handctl.recording.format import RecordingHeader, encode_header

    body = [encode_record(encode_header(RecordingHeader("FSRBand", "FSRFrame", info)))]
    for k in range(3):
        v, e = np.full(2, 1.0 + k), np.full(2, 0.1)
        meta = json.dumps({"type": "FSRFrame", "scalars": {"timestamp": 0.001 * k},
                           "arrays": [["voltage_v", "<f8", [2]], ["excitation_v", "<f8", [2]]]}).encode()
        body.append(encode_record(struct.pack("<I", len(meta)) + meta + v.tobytes() + e.tobytes()))
    path.write_bytes(MAGIC + b"".join(body))


def test_fsr_recordings_from_before_blocks_still_load(tmp_path: Path) -> None:
    old = tmp_path / "old.hrec"
    _old_fsr_file(old, {"interface": "FSRBand", "backend": "sim://fsr", "sample_rate_hz": 1000.0, "channels": ["a", "b"]})
    frames = read_recording(old).frames
    assert [f.voltage_v.tolist() for f in frames] == [[[1.0, 1.0]], [[2.0, 2.0]], [[3.0, 3.0]]]
    assert all(f.sample_rate_hz == 1000.0 for f in frames) and frames[2].timestamp == 0.002
    no_rate = tmp_path / "no_rate.hrec"
    _old_fsr_file(no_rate, {"interface": "FSRBand", "backend": "x", "channels": ["a", "b"]})
    with pytest.raises(DataFileError, match="older handctl"):
        read_recording(no_rate)
