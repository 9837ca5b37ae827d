"""Camera backends: the opencv:// driver on a real video file, sim://camera with the QR scene."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import handctl
from handctl.errors import DeviceError, DeviceNotFoundError, NotOpenError
from handctl.sim import SimWorld
from handctl.vision import GripMapping, PregraspSelector, available_decoders, make_decoder

pytest.importorskip("segno")
from handctl.sim.qr_scene import QRScene, ViewConditions


def test_opencv_camera_reads_a_video_file_end_to_end(tmp_path: Path):
    cv2 = pytest.importorskip("cv2")
    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (64, 48))
    for i in range(4):
        writer.write(np.full((48, 64, 3), 30 + 50 * i, np.uint8))
    writer.release()
    cam = handctl.open_camera(f"opencv://{path}", do_not_open=True)
    with pytest.raises(NotOpenError):
        cam.read()
    with cam:
        assert cam.info.extra["width"] == 64 and cam.info.sample_rate_hz == pytest.approx(10)
        means = [cam.read().image.mean() for _ in range(4)]
        assert means == sorted(means) and means[0] == pytest.approx(30, abs=3)
        with pytest.raises(DeviceError, match="end of stream"):
            cam.read()
    cam.close()


def test_opencv_camera_missing_source_and_bad_options():
    pytest.importorskip("cv2")
    with pytest.raises(DeviceNotFoundError):
        handctl.open_camera("opencv:///nonexistent/video.avi")
    with pytest.raises(handctl.ConfigError, match="expected opencv://0"):
        handctl.open_camera("opencv://0?zoom=3", do_not_open=True)


@pytest.mark.skipif(not available_decoders(), reason="no QR decoder installed")
def test_selector_recognises_the_object_in_view_on_sim_camera():
    world = SimWorld(seed=3)
    payload = {"now": None}
    QRScene(lambda t: (payload["now"], ViewConditions(distance_m=0.2))).attach(world)
    with handctl.open_camera("sim://camera?width=640&height=480&fps=10", world=world) as cam:
        sel = PregraspSelector(cam, make_decoder("auto"), GripMapping(grips={"5": "mouse"}), confirm_frames=2)
        assert sel.wait(world.clock, 0.5) is None
        payload["now"] = "42"  # unknown payload: ignored
        assert sel.wait(world.clock, 0.5) is None
        payload["now"] = "5"
        t0 = world.now()
        got = sel.wait(world.clock, 1.0)
        assert got is not None and got.grip == "mouse" and got.payload == "5"
        assert got.timestamp - t0 == pytest.approx(0.2, abs=0.101)  # two frames at 10 fps


def test_opencv_camera_returns_frames_even_with_a_zero_timeout(tmp_path: Path):
    cv2 = pytest.importorskip("cv2")
    from handctl.clock import WallClock

    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (64, 48))
    for _ in range(3):
        writer.write(np.zeros((48, 64, 3), np.uint8))
    writer.release()
    with handctl.open_camera(f"opencv://{path}", clock=WallClock()) as cam:
        assert cam.read(timeout=0.0).shape == (48, 64, 3)  # a real read always takes > 0 s
