"""Real pyrealsense2 objects standing in for a T265: an ``rs.software_device`` named
"Intel RealSense T265" with a 200 Hz 6-DoF pose stream, frames pushed with
``rs.software_pose_frame`` into a real ``rs.syncer``.

The real ``rs.pipeline`` cannot see software devices ("No device connected"), so
:class:`SyncerStream` gives the backend the shape of a pipeline (start / wait_for_frames /
stop) over the software sensor and the syncer; everything the backend touches is the
library's own object.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass
class SoftwareT265:
    rs: Any
    device: Any
    sensor: Any
    profile: Any


def add_software_t265(rs, context, serial="905312110116", name="Intel RealSense T265"):
    """Register a software T265 with a pose stream on ``context``; ``serial=None`` registers none."""
    dev = rs.software_device()
    dev.register_info(rs.camera_info.name, name)
    if serial is not None:
        dev.register_info(rs.camera_info.serial_number, serial)
    sensor = dev.add_sensor("Tracking Module")
    ps = rs.pose_stream()
    ps.type, ps.index, ps.uid, ps.fps, ps.fmt = rs.stream.pose, 0, 0, 200, rs.format.six_dof
    profile = sensor.add_pose_stream(ps, True).as_pose_stream_profile()
    dev.add_to(context)
    return SoftwareT265(rs, dev, sensor, profile)


def make_pose(rs, translation=(0.0, 0.0, 0.0), rotation_xyzw=(0.0, 0.0, 0.0, 1.0), velocity=(0.0, 0.0, 0.0),
              angular_velocity=(0.0, 0.0, 0.0), tracker_confidence=3, mapper_confidence=2):
    """An ``rs.pose``; its vector fields are copies, so each is built whole and assigned."""

    def vec(xyz):
        v = rs.vector()
        v.x, v.y, v.z = xyz
        return v

    p = rs.pose()
    p.translation, p.velocity, p.angular_velocity = vec(translation), vec(velocity), vec(angular_velocity)
    if rotation_xyzw is not None:
        q = rs.quaternion()
        q.x, q.y, q.z, q.w = rotation_xyzw
        p.rotation = q
    p.tracker_confidence, p.mapper_confidence = tracker_confidence, mapper_confidence
    return p


def push(cam: SoftwareT265, pose, frame_number, timestamp_ms, domain=None):
    """Inject one pose frame into the software sensor (as the camera's firmware would send it)."""
    rs = cam.rs
    f = rs.software_pose_frame()
    f.data = pose
    f.timestamp = float(timestamp_ms)
    f.domain = rs.timestamp_domain.global_time if domain is None else domain
    f.frame_number = int(frame_number)
    f.profile = cam.profile
    cam.sensor.on_pose_frame(f)


class SyncerStream:
    """A :class:`~handctl.drivers.t265.library.PoseStream` over a software sensor and a real
    ``rs.syncer`` (queue of one, like a pipeline's latest-frame behaviour)."""

    def __init__(self, cam: SoftwareT265, serial: str) -> None:
        self.cam, self.serial = cam, serial
        self.syncer = cam.rs.syncer()
        self.started = False
        self.starts = self.stops = 0

    def start(self) -> None:
        self.cam.sensor.open(self.cam.profile)
        self.cam.sensor.start(self.syncer)
        self.started = True
        self.starts += 1

    def wait_for_frames(self, timeout_ms):
        return self.syncer.wait_for_frames(timeout_ms)

    def stop(self) -> None:
        self.cam.sensor.stop()
        self.cam.sensor.close()
        self.started = False
        self.stops += 1
