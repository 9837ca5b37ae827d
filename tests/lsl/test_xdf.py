"""XDF files: written by handctl, read back by pyxdf (an independent reader) and by ours."""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import handctl
from handctl.drivers.lsl import marker_text
from handctl.errors import ConfigError, DataFileError
from handctl.recording import Recorder
from handctl.recording.xdf import XDFWriter, header_element, read_xdf
from handctl.recording.xdf_session import XDFSession, export_xdf
from handctl.sim import SimWorld

pyxdf: Any = pytest.importorskip("pyxdf", reason="pyxdf is a test dependency: pip install 'handctl[test]'")


def _load(path: Path) -> dict[str, dict[str, Any]]:
    streams, _ = pyxdf.load_xdf(str(path), dejitter_timestamps=False)
    return {s["info"]["name"][0]: s for s in streams}


def _session(path: Path, seconds: float = 0.5) -> dict[str, list[Any]]:
    world = SimWorld(seed=2)
    frames: dict[str, list[Any]] = {"EMG": [], "FSR": [], "Pose": []}
    with handctl.open_emg("sim://emg?channels=2", world=world) as emg, \
            handctl.open_fsr("sim://fsr?sample_rate_hz=200", world=world) as fsr, \
            handctl.open_pose("sim://pose", world=world) as pose, XDFSession(path) as xdf:
        ids = {"EMG": xdf.add_device(emg.info, name="EMG"), "FSR": xdf.add_device(fsr.info, name="FSR"),
               "Pose": xdf.add_device(pose.info, name="Pose")}
        marks = xdf.add_markers("Markers")
        devices = {"EMG": emg, "FSR": fsr, "Pose": pose}
        while world.now() < seconds:
            for key, dev in devices.items():
                f = dev.read()
                frames[key].append(f)
                xdf.write(ids[key], f)
        xdf.mark(marks, marker_text("cue", label="grasp"), 0.25)
        frames["EMG_info"], frames["FSR_info"] = [emg.info], [fsr.info]
    return frames


def test_pyxdf_reads_equal_samples_and_timestamps(tmp_path: Path) -> None:
    path = tmp_path / "s.xdf"
    frames = _session(path)
    got = _load(path)
    emg = got["EMG"]
    want = np.concatenate([c.samples_v for c in frames["EMG"]]) * 1e6
    np.testing.assert_array_equal(emg["time_series"], want)
    np.testing.assert_array_equal(emg["time_stamps"], np.concatenate([c.sample_times() for c in frames["EMG"]]))
    assert emg["info"]["type"] == ["EMG"]
    channels = emg["info"]["desc"][0]["channels"][0]["channel"]
    assert [c["label"][0] for c in channels] == list(frames["EMG_info"][0].channels)
    assert {c["unit"][0] for c in channels} == {"microvolts"}
    fsr = got["FSR"]
    np.testing.assert_array_equal(fsr["time_series"][:, :12], np.vstack([f.voltage_v for f in frames["FSR"]]))
    np.testing.assert_array_equal(fsr["time_stamps"], np.concatenate([f.sample_times() for f in frames["FSR"]]))
    pose = got["Pose"]
    np.testing.assert_array_equal(pose["time_series"][:, 3:7], np.stack([p.orientation_xyzw for p in frames["Pose"]]))
    assert got["Markers"]["time_series"] == [[marker_text("cue", label="grasp")]]
    np.testing.assert_array_equal(got["Markers"]["time_stamps"], [0.25])
    # clock offsets of 0: pyxdf's clock synchronisation leaves timestamps as written
    synced, _ = pyxdf.load_xdf(str(path), dejitter_timestamps=False, synchronize_clocks=True)
    byname = {s["info"]["name"][0]: s for s in synced}
    np.testing.assert_array_equal(byname["FSR"]["time_stamps"], fsr["time_stamps"])
    assert int(byname["FSR"]["footer"]["info"]["sample_count"][0]) == sum(f.n_samples for f in frames["FSR"])


def test_replay_of_an_xdf_stream_plays_the_recorded_frames(tmp_path: Path) -> None:
    path = tmp_path / "s.xdf"
    frames = _session(path)
    with pytest.raises(ConfigError, match="say which with"):
        handctl.open(f"replay://{path}")
    with handctl.open_fsr(f"replay://{path}?stream=FSR") as replay:
        assert replay.info.channels == frames["FSR_info"][0].channels
        got = list(replay)  # iteration ends at the end of the file
    np.testing.assert_array_equal(np.vstack([g.voltage_v for g in got]), np.vstack([f.voltage_v for f in frames["FSR"]]))
    np.testing.assert_allclose(np.diff(np.concatenate([g.sample_times() for g in got])),
                               np.diff(np.concatenate([f.sample_times() for f in frames["FSR"]])), atol=1e-9)
    with handctl.open_emg(f"replay://{path}?stream=EMG") as emg:
        samples = np.concatenate([c.samples_v for c in emg])
    np.testing.assert_allclose(samples, np.concatenate([c.samples_v for c in frames["EMG"]]), rtol=1e-14, atol=0)


def test_hrec_export_to_xdf(tmp_path: Path) -> None:
    world = SimWorld(seed=4)
    hrec, xdf = tmp_path / "p.hrec", tmp_path / "p.xdf"
    with handctl.open_proximity("sim://proximity", world=world) as prox, Recorder(hrec, prox.info, clock=world.clock) as rec:
        sent = [prox.read() for _ in range(20)]
        for f in sent:
            rec.write(f)
    assert export_xdf(hrec, xdf) == 20
    s = _load(xdf)["p"]
    assert s["info"]["type"] == ["Proximity"]
    n = len(sent[0])
    dist = s["time_series"][:, :n]
    for f, row in zip(sent, dist):
        np.testing.assert_array_equal(np.isfinite(row), f.valid)
        np.testing.assert_array_equal(row[f.valid], f.distance_mm[f.valid])
    np.testing.assert_array_equal(s["time_stamps"], [f.timestamp for f in sent])


def _chunk(tag: int, content: bytes) -> bytes:
    # XDF 1.0 spec: [NumLengthBytes][Length][Tag u16][Content], Length counts tag + content
    body = struct.pack("<H", tag) + content
    return struct.pack("<BI", 4, len(body)) + body


def test_reader_matches_pyxdf_on_a_hand_built_file(tmp_path: Path) -> None:
    """A file assembled by hand from the specification: 4-byte length fields, samples
    without timestamps (filled in from the nominal rate), a string stream, no footers."""
    hdr = (b'<?xml version="1.0"?><info><name>Amp</name><type>EMG</type><channel_count>2</channel_count>'
           b'<nominal_srate>100</nominal_srate><channel_format>int16</channel_format><desc><channels>'
           b'<channel><label>FDS</label><unit>microvolts</unit></channel><channel><label>EDC</label>'
           b'<unit>microvolts</unit></channel></channels></desc></info>')
    samples = struct.pack("<I", 1) + struct.pack("<BI", 4, 3)
    samples += struct.pack("<Bd", 8, 10.0) + struct.pack("<hh", 5, -7)
    samples += struct.pack("<B", 0) + struct.pack("<hh", 6, -8)
    samples += struct.pack("<B", 0) + struct.pack("<hh", 7, -9)
    mhdr = (b'<?xml version="1.0"?><info><name>Cues</name><type>Markers</type><channel_count>1</channel_count>'
            b'<nominal_srate>0</nominal_srate><channel_format>string</channel_format></info>')
    msamples = struct.pack("<I", 2) + struct.pack("<BB", 1, 1) + struct.pack("<Bd", 8, 10.015) + \
        struct.pack("<BB", 1, 5) + b"grasp"
    data = b"XDF:" + _chunk(1, b'<?xml version="1.0"?><info><version>1.0</version></info>') + \
        _chunk(2, struct.pack("<I", 1) + hdr) + _chunk(2, struct.pack("<I", 2) + mhdr) + \
        _chunk(3, samples) + _chunk(3, msamples)
    path = tmp_path / "hand.xdf"
    path.write_bytes(data)
    ours = {s.name: s for s in read_xdf(path)}
    theirs = _load(path)
    np.testing.assert_array_equal(ours["Amp"].samples, theirs["Amp"]["time_series"])
    np.testing.assert_allclose(ours["Amp"].timestamps, theirs["Amp"]["time_stamps"], atol=1e-12)
    np.testing.assert_allclose(ours["Amp"].timestamps, [10.0, 10.01, 10.02], atol=1e-12)
    assert ours["Cues"].samples == theirs["Cues"]["time_series"] == [["grasp"]]
    # a foreign EMG stream replays in volts from its declared units
    with handctl.open_emg(f"replay://{path}?stream=Amp") as emg:
        volts = np.concatenate([c.samples_v for c in emg])
        assert emg.info.channels == ("FDS", "EDC") and emg.info.sample_rate_hz == 100
    np.testing.assert_allclose(volts, [[5e-6, -7e-6], [6e-6, -8e-6], [7e-6, -9e-6]], rtol=1e-12)


def test_torn_file_reads_to_its_last_complete_chunk(tmp_path: Path) -> None:
    path = tmp_path / "t.xdf"
    with XDFWriter(path) as w:
        sid = w.add_stream(header_element([("name", "X"), ("type", "Misc"), ("channel_count", "1"),
                                           ("nominal_srate", "10"), ("channel_format", "double64")]))
        w.write_samples(sid, [[1.0], [2.0]], [0.0, 0.1])
        w.write_samples(sid, [[3.0]], [0.2])
    whole = path.read_bytes()
    path.write_bytes(whole[:-40])  # a crash while the footer was written
    (s,) = read_xdf(path)
    np.testing.assert_array_equal(s.samples[:, 0], [1.0, 2.0, 3.0])
    assert s.footer is None
    path.write_bytes(b"NOPE")
    with pytest.raises(DataFileError, match="not an XDF file"):
        read_xdf(path)


@settings(max_examples=15, deadline=None)
@given(st.lists(st.lists(st.floats(allow_nan=False, width=64), min_size=3, max_size=3), min_size=1, max_size=100),
       st.lists(st.text(max_size=300), min_size=1, max_size=5))
def test_samples_round_trip_through_both_readers(tmp_path_factory: pytest.TempPathFactory, rows: list[list[float]],
                                                 texts: list[str]) -> None:
    path = tmp_path_factory.mktemp("x") / "r.xdf"
    stamps = [0.5 + i * 0.001 for i in range(len(rows))]
    with XDFWriter(path) as w:
        a = w.add_stream(header_element([("name", "A"), ("type", "Misc"), ("channel_count", "3"),
                                         ("nominal_srate", "1000"), ("channel_format", "double64")]))
        b = w.add_stream(header_element([("name", "B"), ("type", "Markers"), ("channel_count", "1"),
                                         ("nominal_srate", "0"), ("channel_format", "string")]))
        w.write_samples(a, rows, stamps)
        w.write_samples(b, [[t] for t in texts], list(range(len(texts))))
    ours = {s.name: s for s in read_xdf(path)}
    theirs = _load(path)
    np.testing.assert_array_equal(ours["A"].samples, np.asarray(rows))
    np.testing.assert_array_equal(theirs["A"]["time_series"], np.asarray(rows))
    np.testing.assert_array_equal(theirs["A"]["time_stamps"], stamps)
    assert ours["B"].samples == theirs["B"]["time_series"] == [[t] for t in texts]
