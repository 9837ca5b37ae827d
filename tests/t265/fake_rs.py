"""A stand-in ``pyrealsense2`` for what the real library cannot do here: simulated time.

Names, call shapes and defaults follow librealsense 2.53.1's Python wrapper, and
``test_fake_matches_the_real_library`` checks them against the real module where it is
installed: context/query_devices, device.supports/get_info, camera_info, config.
enable_device/enable_stream, stream.pose, pipeline(ctx).start/stop/wait_for_frames,
composite_frame.get_pose_frame, frame.get_pose_data/get_frame_number/get_timestamp/
get_frame_timestamp_domain, pose/vector/quaternion (all zero by default, as ``rs.quaternion()``
is), ``rs.pyrealsense2.__version__`` (the 2.53.1 wheel has no top-level ``__version__``) and the
``rs.tm2`` extension that 2.54 removed. Poses are captured every 5 ms of a SimClock and arrive
``latency_s(k)`` later; the camera stamps them in ms of the global time domain (an epoch far
from the SimClock's origin, as host time is).
"""

from __future__ import annotations

import importlib.machinery
import types
from dataclasses import dataclass, field

EPOCH_MS = 1_765_000_000_000.0  # global-time timestamps are host time in ms: far from SimClock's 0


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
    w: float = 0.0  # the real default is all zero (not the identity)


@dataclass
class pose:
    translation: vector = field(default_factory=vector)
    velocity: vector = field(default_factory=vector)
    acceleration: vector = field(default_factory=vector)
    rotation: quaternion = field(default_factory=quaternion)
    angular_velocity: vector = field(default_factory=vector)
    angular_acceleration: vector = field(default_factory=vector)
    tracker_confidence: int = 0
    mapper_confidence: int = 0


def make_fake_rs(clock, trajectory, *, version="2.53.1", devices=(("Intel RealSense T265", "905312110116"),),
                 stall=False, latency_s=lambda k: 0.0, drop=lambda k: False, has_tm2=True):
    """``trajectory(t) -> pose`` in T265 coordinates at capture time ``t`` (s); ``stall`` makes
    frames never arrive; ``drop(k)`` loses capture ``k`` on the way (its frame number is skipped);
    a device given as ``(name, None)`` has no serial number (recovery mode)."""
    rs = types.ModuleType("pyrealsense2")
    rs.__spec__ = importlib.machinery.ModuleSpec("pyrealsense2", None)
    binary = types.ModuleType("pyrealsense2.pyrealsense2")
    binary.__version__ = version
    rs.pyrealsense2 = binary
    rs.stopped = []
    rs.started = []

    class stream:
        pose = "stream.pose"
        fisheye = "stream.fisheye"

    class camera_info:
        name = "camera_info.name"
        serial_number = "camera_info.serial_number"

    class timestamp_domain:
        hardware_clock = "timestamp_domain.hardware_clock"
        system_time = "timestamp_domain.system_time"
        global_time = "timestamp_domain.global_time"

    class device:
        def __init__(self, name, serial):
            self._info = {camera_info.name: name}
            if serial is not None:
                self._info[camera_info.serial_number] = serial

        def supports(self, info):
            return info in self._info

        def get_info(self, info):
            if info not in self._info:
                raise RuntimeError(f"info {info} not supported by the device!")
            return self._info[info]

    class context:
        def query_devices(self):
            return [device(n, s) for n, s in devices]

    class config:
        def __init__(self):
            self.streams, self.serial = [], None

        def resolve(self, pipe):
            if stream.pose not in self.streams or self.serial not in [s for _, s in devices]:
                raise RuntimeError("No device connected")
            return object()

        def enable_stream(self, stream_type, *args):
            self.streams.append(stream_type)

        def enable_device(self, serial):
            self.serial = serial

    class pose_frame:
        def __init__(self, data, number, timestamp_ms):
            self._data, self._number, self._timestamp_ms = data, number, timestamp_ms

        def get_pose_data(self):
            return self._data

        def get_frame_number(self):
            return self._number

        def get_timestamp(self):
            return self._timestamp_ms

        def get_frame_timestamp_domain(self):
            return timestamp_domain.global_time

        def __bool__(self):
            return True

    class composite_frame:
        def __init__(self, frame):
            self._frame = frame

        def get_pose_frame(self, index=0):
            return self._frame

    class pipeline:
        def __init__(self, ctx=None):
            self.started = None

        def start(self, cfg):
            if stream.pose not in cfg.streams:
                raise RuntimeError("No device connected")
            self.started = cfg
            rs.started.append(cfg.serial)
            self._k = 0  # next capture; frame numbers count captures from 1
            self._t0 = clock.now()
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
            while True:
                k = self._k
                self._k += 1
                if not drop(k):
                    break
            capture = self._t0 + 0.005 * (k + 1)
            clock.advance_to(max(capture + latency_s(k), clock.now()))
            return composite_frame(pose_frame(trajectory(capture), k + 1, EPOCH_MS + capture * 1000.0))

    class tm2:  # the T265 device extension; present up to 2.53.1
        pass

    rs.stream, rs.camera_info, rs.context, rs.config, rs.pipeline = stream, camera_info, context, config, pipeline
    rs.timestamp_domain = timestamp_domain
    rs.pipeline_wrapper = lambda pipe: pipe
    rs.vector, rs.quaternion, rs.pose = vector, quaternion, pose
    if has_tm2:
        rs.tm2 = tm2
    return rs
