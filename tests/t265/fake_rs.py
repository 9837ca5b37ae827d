"""A stand-in ``pyrealsense2`` with the surface the T265 backend uses (names and call
shapes as in librealsense's Python wrapper): context/query_devices/get_info,
camera_info, config.enable_device/enable_stream, stream.pose, pipeline.start/stop/
wait_for_frames, get_pose_frame, get_pose_data with translation, velocity,
acceleration, rotation, angular_velocity, angular_acceleration, tracker_confidence,
mapper_confidence, and ``__version__``. Poses come at 200 Hz of a SimClock."""

from __future__ import annotations

import importlib.machinery
import types
from dataclasses import dataclass


@dataclass
class vector:
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0


@dataclass
class quaternion:
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    w: float = 1.0


@dataclass
class pose:
    translation: vector
    velocity: vector
    acceleration: vector
    rotation: quaternion
    angular_velocity: vector
    angular_acceleration: vector
    tracker_confidence: int
    mapper_confidence: int


def make_fake_rs(clock, trajectory, *, version="2.53.1", devices=(("Intel RealSense T265", "905312110116"),),
                 stall=False):
    """``trajectory(t) -> pose`` in T265 coordinates; ``stall`` makes frames never arrive."""
    rs = types.ModuleType("pyrealsense2")
    rs.__spec__ = importlib.machinery.ModuleSpec("pyrealsense2", None)
    rs.__version__ = version
    rs.stopped = []

    class stream:
        pose = "stream.pose"
        fisheye = "stream.fisheye"

    class camera_info:
        name = "camera_info.name"
        serial_number = "camera_info.serial_number"

    class device:
        def __init__(self, name, serial):
            self._info = {camera_info.name: name, camera_info.serial_number: serial}

        def get_info(self, info):
            return self._info[info]

    class context:
        def query_devices(self):
            return [device(n, s) for n, s in devices]

    class config:
        def __init__(self):
            self.streams, self.serial = [], None

        def enable_stream(self, stream_type, *args):
            self.streams.append(stream_type)

        def enable_device(self, serial):
            self.serial = serial

    class pose_frame:
        def __init__(self, data):
            self._data = data

        def get_pose_data(self):
            return self._data

        def __bool__(self):
            return True

    class composite_frame:
        def __init__(self, data):
            self._data = data

        def get_pose_frame(self):
            return pose_frame(self._data)

    class pipeline:
        def __init__(self, ctx=None):
            self.started = None

        def start(self, cfg):
            if stream.pose not in cfg.streams:
                raise RuntimeError("No device connected")
            self.started = cfg
            self._next = clock.now()
            return object()

        def stop(self):
            if self.started is None:
                raise RuntimeError("stop() cannot be called before start()")
            rs.stopped.append(self.started.serial)
            self.started = None

        def wait_for_frames(self, timeout_ms=5000):
            if self.started is None:
                raise RuntimeError("wait_for_frames cannot be called before start()")
            if stall:
                clock.sleep(timeout_ms / 1000)
                raise RuntimeError(f"Frame didn't arrive within {timeout_ms}")
            self._next = max(self._next + 0.005, clock.now())
            clock.advance_to(self._next)
            return composite_frame(trajectory(clock.now()))

    rs.stream, rs.camera_info, rs.context, rs.config, rs.pipeline = stream, camera_info, context, config, pipeline
    rs.vector, rs.quaternion, rs.pose = vector, quaternion, pose
    return rs
