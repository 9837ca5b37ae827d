"""``t265://[SERIAL]``: the Intel RealSense T265 tracking camera as a :class:`PoseTracker`.

Needs ``pyrealsense2 <= 2.53.1`` (extra ``realsense``): librealsense dropped the T265 in
2.54, and a newer pyrealsense2 imports fine but never finds one, so the backend checks
the version first and names the one to install. Poses are converted from the T265's frame
(X right, Y up, Z backwards, origin where tracking started) to handctl's world frame
(x forward, y left, z up; see ``docs/frames.md``).
"""

from __future__ import annotations

import importlib.metadata
import re
from typing import Annotated, Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import BeforeValidator, Field
from scipy.spatial.transform import Rotation

from ...clock import Clock, WallClock
from ...config import BackendConfig
from ...errors import BackendUnavailableError, ConfigError, DeviceError, DeviceNotFoundError, DeviceTimeoutError
from ...lifecycle import SensorBase
from ...registry import BackendURL, config_from_url, url_form_of
from ...types import DeviceInfo, Pose

__all__ = ["T265PoseTracker", "T265Config", "T265_TO_WORLD", "t265_to_world", "check_pyrealsense2_version"]

LAST_T265_VERSION = (2, 53, 1)
INSTALL_HINT = ("pip install 'pyrealsense2==2.53.1.4623' (wheels for CPython 3.6-3.10 on x86-64 Linux and "
                "Windows; ARM needs a source build of librealsense v2.53.1)")

#: rotation taking T265 axes to handctl world axes: x = -Z (forward), y = -X (left), z = Y (up)
T265_TO_WORLD: NDArray[np.float64] = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
T265_TO_WORLD.flags.writeable = False


def t265_to_world(translation: ArrayLike, rotation_xyzw: ArrayLike, velocity: ArrayLike = (0, 0, 0),
                  angular_velocity: ArrayLike = (0, 0, 0)) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                                  NDArray[np.float64], NDArray[np.float64]]:
    """Express a T265 pose in handctl's frames: the world frame for positions and rates,
    and the device body frame re-axed the same way (body x forward, y left, z up).

    :returns: position_m, orientation_xyzw (unit, w >= 0), velocity_m_s, angular_velocity_rad_s.
    :raises ValueError: for a zero quaternion.
    """
    c = T265_TO_WORLD
    rot = Rotation.from_quat(np.asarray(rotation_xyzw, dtype=np.float64))
    q = Rotation.from_matrix(c @ rot.as_matrix() @ c.T).as_quat()
    if q[3] < 0:
        q = -q  # one of the two equal quaternions, so equal poses compare equal
    return (c @ np.asarray(translation, dtype=np.float64), q,
            c @ np.asarray(velocity, dtype=np.float64), c @ np.asarray(angular_velocity, dtype=np.float64))


def _version_tuple(text: str) -> tuple[int, ...]:
    return tuple(int(p) for p in re.findall(r"\d+", text)[:3])


def check_pyrealsense2_version(rs: Any) -> str:
    """The pyrealsense2 version string, after checking it still knows the T265.

    :raises BackendUnavailableError: for 2.54 or newer, naming 2.53.1.
    """
    version = getattr(rs, "__version__", None)
    if not version:
        try:
            version = importlib.metadata.version("pyrealsense2")
        except importlib.metadata.PackageNotFoundError:
            version = "unknown"
    parsed = _version_tuple(str(version))
    if parsed and parsed[:2] >= (2, 54):
        raise BackendUnavailableError(
            f"pyrealsense2 {version} has no T265 support (librealsense removed it in 2.54); the last release "
            f"that drives a T265 is 2.53.1: {INSTALL_HINT}", extra="realsense", name="pyrealsense2")
    return str(version)


def _floats(value: Any) -> Any:
    """``"0,0,0.05"`` (a query string) -> a tuple of floats; other values unchanged."""
    if isinstance(value, str):
        try:
            return tuple(float(v) for v in value.split(","))
        except ValueError:
            return value
    return value


class T265Config(BackendConfig):
    serial: str | None = Field(default=None, description="serial number; None takes the first T265")
    min_confidence: int = Field(2, ge=0, le=3, description="tracker confidence below this flags a pose not confident")
    frame_timeout_s: float = Field(1.0, gt=0, le=60, description="one wait_for_frames call, s")
    mount_position_m: Annotated[tuple[float, float, float], BeforeValidator(_floats)] | None = Field(
        default=None, description="palm origin in the device body frame (handctl axes), m")
    mount_orientation_xyzw: Annotated[tuple[float, float, float, float], BeforeValidator(_floats)] | None = Field(
        default=None, description="palm orientation in the device body frame")


class T265PoseTracker(SensorBase[Pose]):
    """A T265 pose stream (~200 Hz). Poses below ``min_confidence`` are delivered with
    ``confident=False``, never dropped.

    :param clock: stamps each pose on arrival (``WallClock`` by default).
    """

    interface: ClassVar[str] = "PoseTracker"
    url_form: ClassVar[str] = url_form_of("t265")
    description: ClassVar[str] = "Intel RealSense T265 over pyrealsense2 <= 2.53.1"

    def __init__(self, config: T265Config | None = None, *, clock: Clock | None = None, **options: Any) -> None:
        super().__init__(clock=clock if clock is not None else WallClock())
        self.config = config if config is not None else T265Config(**options)
        c = self.config
        self._mount: tuple[NDArray[np.float64], Rotation] | None = None
        if c.mount_position_m is not None or c.mount_orientation_xyzw is not None:
            q = c.mount_orientation_xyzw or (0.0, 0.0, 0.0, 1.0)
            if not np.linalg.norm(q) > 1e-9:
                raise ConfigError("mount_orientation_xyzw must be a non-zero quaternion (x, y, z, w)")
            self._mount = (np.asarray(c.mount_position_m or (0.0, 0.0, 0.0)), Rotation.from_quat(q))
        self._pipe: Any = None
        self._info = self._make_info(None)

    def _make_info(self, serial: str | None) -> DeviceInfo:
        return DeviceInfo(
            interface="PoseTracker", backend=f"t265://{self.config.serial or ''}", model="Intel RealSense T265",
            channels=("x", "y", "z", "qx", "qy", "qz", "qw"), units="m", sample_rate_hz=200.0,
            limits={"tracker_confidence": (0, 3)}, serial_number=serial,
            extra={"frame": "world x forward, y left, z up (converted from T265 X right, Y up, Z back)",
                   "min_confidence": self.config.min_confidence},
        )

    @classmethod
    def from_url(cls, url: BackendURL, **kwargs: Any) -> T265PoseTracker:
        if url.path not in ("", "/"):
            raise ConfigError(f"{url.raw!r}: the T265 takes a serial number as host, no path; expected {cls.url_form}")
        fixed = {"serial": url.host} if url.host else {}
        return cls(config_from_url(T265Config, url, cls.url_form, **fixed), **kwargs)

    def _open(self) -> None:
        try:
            import pyrealsense2 as rs
        except ImportError as exc:
            raise BackendUnavailableError(
                f"the t265 backend needs pyrealsense2, which is not installed: pip install 'handctl[realsense]', i.e. {INSTALL_HINT}",
                extra="realsense", name="pyrealsense2") from exc
        self._version = check_pyrealsense2_version(rs)
        serial = self._find_device(rs)
        pipe = rs.pipeline()
        cfg = rs.config()
        cfg.enable_device(serial)
        cfg.enable_stream(rs.stream.pose)
        try:
            pipe.start(cfg)
        except RuntimeError as exc:
            raise DeviceError(f"T265 {serial}: could not start the pose stream: {exc}") from exc
        self._rs, self._pipe = rs, pipe
        self._info = self._make_info(serial)

    def _find_device(self, rs: Any) -> str:
        found = []
        for dev in rs.context().query_devices():
            name = str(dev.get_info(rs.camera_info.name))
            serial = str(dev.get_info(rs.camera_info.serial_number))
            found.append(f"{name} ({serial})")
            if "T265" in name and self.config.serial in (None, serial):
                return serial
        want = f"T265 with serial {self.config.serial}" if self.config.serial else "T265"
        raise DeviceNotFoundError(f"no {want} found (pyrealsense2 {self._version} sees: {', '.join(found) or 'nothing'})")

    def _close(self) -> None:
        pipe, self._pipe = self._pipe, None
        if pipe is not None:
            try:
                pipe.stop()
            except RuntimeError:
                pass  # already stopped or unplugged

    def _read(self, timeout: float | None) -> Pose:
        assert self._pipe is not None
        # timeout=None waits as long as it takes, in calls of frame_timeout_s.
        per_call = self.config.frame_timeout_s if timeout is None else timeout
        while True:
            try:
                frames = self._pipe.wait_for_frames(max(1, int(round(per_call * 1000))))
            except RuntimeError as exc:  # librealsense reports a timeout as RuntimeError
                if timeout is None:
                    continue
                raise DeviceTimeoutError(f"T265: no pose within {timeout:g} s ({exc})") from exc
            frame = frames.get_pose_frame()
            if frame:
                return self._pose(frame.get_pose_data())
            if timeout is not None:
                raise DeviceTimeoutError(f"T265: a frame set without a pose frame arrived within {timeout:g} s")

    def _pose(self, data: Any) -> Pose:
        t = data.translation
        v = data.velocity
        r = data.rotation
        w = data.angular_velocity
        pos, quat, vel, ang = t265_to_world((t.x, t.y, t.z), (r.x, r.y, r.z, r.w), (v.x, v.y, v.z), (w.x, w.y, w.z))
        if self._mount is not None:
            # Report the palm: rigidly attached, so it moves with v + omega x (R p_mount).
            p_mount, r_mount = self._mount
            body = Rotation.from_quat(quat)
            lever = body.apply(p_mount)
            pos, vel = pos + lever, vel + np.cross(ang, lever)
            quat = (body * r_mount).as_quat()
            if quat[3] < 0:
                quat = -quat
        tracker = int(data.tracker_confidence)
        return Pose(timestamp=self.clock.now(), position_m=pos, orientation_xyzw=quat, velocity_m_s=vel,
                    angular_velocity_rad_s=ang, tracker_confidence=tracker,
                    mapper_confidence=int(data.mapper_confidence), confident=tracker >= self.config.min_confidence)
