"""``t265://[SERIAL]``: the Intel RealSense T265 tracking camera as a :class:`PoseTracker`.

Needs ``pyrealsense2 <= 2.53.1`` (extra ``realsense``, wheels for Python <= 3.10): librealsense
dropped the T265 in 2.54, and a newer pyrealsense2 imports fine but never finds one, so the
backend checks the library first and names the one to install. Poses are converted from the
T265's frame (X right, Y up, Z backwards, origin where tracking started) to handctl's world
frame (x forward, y left, z up; see ``docs/frames.md``). The pitfalls of driving a T265 and
what this backend does about each are in ``docs/backends/t265.md``.
"""

from __future__ import annotations

import enum
import logging
import math
from collections.abc import Callable
from functools import partial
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
from .library import (
    INSTALL_HINT,
    LAST_T265_VERSION,
    ContextFactory,
    PipelineFactory,
    PipelineStream,
    PoseStream,
    StartHung,
    call_within,
    check_pyrealsense2_version,
    is_frame_timeout,
)
from .stamps import CameraClockMap, FrameCounter

__all__ = ["T265PoseTracker", "T265Config", "T265Fault", "T265_TO_WORLD", "t265_to_world",
           "check_pyrealsense2_version", "INSTALL_HINT", "LAST_T265_VERSION", "DEVICE_CHECKS"]

log = logging.getLogger(__name__)

#: what to check when no T265 is found, in the order that finds the usual causes first
DEVICE_CHECKS = ("plugged into a USB 3 port with its own cable (the T265 needs USB 3 bandwidth and power)",
                 "`rs-enumerate-devices` or realsense-viewer lists it",
                 "on Linux, librealsense's udev rules (99-realsense-libusb.rules) are installed, or you run as root",
                 "no other program (realsense-viewer, a ROS node, another script) has it open")

#: rotation taking T265 axes to handctl world axes: x = -Z (forward), y = -X (left), z = Y (up)
T265_TO_WORLD: NDArray[np.float64] = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
T265_TO_WORLD.flags.writeable = False


class T265Fault(str, enum.Enum):
    """Why the last ``read()`` failed, as :attr:`T265PoseTracker.fault` reports it."""

    STALLED = "stalled"  # the stream runs but no pose came for stall_timeout_s (cleared by the next pose)
    DISCONNECTED = "disconnected"  # the library lost the device or dropped the stream (latched until open())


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


def _floats(value: Any) -> Any:
    """``"0,0,0.05"`` (a query string) -> a tuple of floats; other values unchanged."""
    if isinstance(value, str):
        try:
            return tuple(float(v) for v in value.split(","))
        except ValueError:
            return value
    return value


def _same_serial(listed: str, wanted: str) -> bool:
    # some librealsense versions pad T265 serials with zeros (#5614): 0000905312110116 == 905312110116
    return listed == wanted or listed.lstrip("0") == wanted.lstrip("0")


class T265Config(BackendConfig):
    serial: str | None = Field(default=None, description="serial number; None takes the first T265")
    min_confidence: int = Field(2, ge=0, le=3, description="tracker confidence below this flags a pose not confident")
    frame_timeout_s: float = Field(1.0, gt=0, le=60, description="one wait_for_frames call, s")
    stall_timeout_s: float = Field(5.0, gt=0, le=600, description=(
        "read(timeout=None) gives up after this long without a pose (first pose included), s"))
    start_attempts: int = Field(3, ge=1, le=20, description="pipeline starts tried before open() fails")
    retry_delay_s: float = Field(0.5, ge=0, le=30, description="wait between start attempts, s")
    reopen_delay_s: float = Field(0.2, ge=0, le=30, description=(
        "least time between this tracker's stop and its next start, s (librealsense #4642)"))
    start_timeout_s: float = Field(30.0, gt=0, le=120, description=(
        "bound on one pipeline start (wall time; librealsense itself waits up to 15 s for a device), s"))
    stop_timeout_s: float = Field(5.0, gt=0, le=120, description="bound on the pipeline stop in close() (wall time), s")
    mount_position_m: Annotated[tuple[float, float, float], BeforeValidator(_floats)] | None = Field(
        default=None, description="palm origin in the device body frame (handctl axes), m")
    mount_orientation_xyzw: Annotated[tuple[float, float, float, float], BeforeValidator(_floats)] | None = Field(
        default=None, description="palm orientation in the device body frame")


class T265PoseTracker(SensorBase[Pose]):
    """A T265 pose stream (~200 Hz). Poses below ``min_confidence`` are delivered with
    ``confident=False``, never dropped. ``Pose.timestamp`` is the camera's own timestamp
    mapped onto ``clock`` (see :class:`~handctl.drivers.t265.stamps.CameraClockMap`).

    :param clock: the clock poses are stamped on (``WallClock`` by default); retry and
        re-open delays are slept on it.
    :param context_factory: ``() -> rs.context``; one context per ``open()`` serves listing and
        streaming (default ``rs.context``).
    :param pipeline_factory: ``(context, serial) -> PoseStream`` (default: an ``rs.pipeline``
        on that context, see :class:`~handctl.drivers.t265.library.PipelineStream`).
    """

    interface: ClassVar[str] = "PoseTracker"
    url_form: ClassVar[str] = url_form_of("t265")
    description: ClassVar[str] = "Intel RealSense T265 over pyrealsense2 <= 2.53.1"

    def __init__(self, config: T265Config | None = None, *, clock: Clock | None = None,
                 context_factory: ContextFactory | None = None, pipeline_factory: PipelineFactory | None = None,
                 **options: Any) -> None:
        super().__init__(clock=clock if clock is not None else WallClock())
        self.config = config if config is not None else T265Config(**options)
        c = self.config
        self._mount: tuple[NDArray[np.float64], Rotation] | None = None
        if c.mount_position_m is not None or c.mount_orientation_xyzw is not None:
            q = c.mount_orientation_xyzw or (0.0, 0.0, 0.0, 1.0)
            if not np.linalg.norm(q) > 1e-9:
                raise ConfigError("mount_orientation_xyzw must be a non-zero quaternion (x, y, z, w)")
            self._mount = (np.asarray(c.mount_position_m or (0.0, 0.0, 0.0)), Rotation.from_quat(q))
        self._context_factory = context_factory
        self._pipeline_factory = pipeline_factory
        self._stream: PoseStream | None = None
        self._context: Any = None
        self._serial: str | None = None
        self._version = "unknown"
        self._stopped_at = -math.inf
        self._stamps = CameraClockMap()
        self._counter = FrameCounter()
        self._fault: T265Fault | None = None
        self._fault_detail = ""
        self._last_pose_at = -math.inf
        self._new_origin = True
        self._info = self._make_info(None)

    # -- state a caller may inspect ----------------------------------------------------------
    @property
    def fault(self) -> T265Fault | None:
        """Why the last ``read()`` failed (``None`` while poses arrive)."""
        return self._fault

    @property
    def frames_missed(self) -> int:
        """Poses the camera produced that this reader never saw, since ``open()`` (from frame numbers)."""
        return self._counter.missed

    @property
    def frames_read(self) -> int:
        """Poses delivered since ``open()``."""
        return self._counter.read

    def _make_info(self, serial: str | None) -> DeviceInfo:
        return DeviceInfo(
            interface="PoseTracker", backend=f"t265://{self.config.serial or ''}", model="Intel RealSense T265",
            channels=("x", "y", "z", "qx", "qy", "qz", "qw"), units="m", sample_rate_hz=200.0,
            limits={"tracker_confidence": (0, 3)}, serial_number=serial,
            extra={"frame": "world x forward, y left, z up (converted from T265 X right, Y up, Z back)",
                   "min_confidence": self.config.min_confidence, "pyrealsense2": self._version,
                   "timestamp": "camera timestamp mapped to the backend clock"},
        )

    @classmethod
    def from_url(cls, url: BackendURL, **kwargs: Any) -> T265PoseTracker:
        if url.path not in ("", "/"):
            raise ConfigError(f"{url.raw!r}: the T265 takes a serial number as host, no path; expected {cls.url_form}")
        fixed = {"serial": url.host} if url.host else {}
        return cls(config_from_url(T265Config, url, cls.url_form, **fixed), **kwargs)

    # -- lifecycle ---------------------------------------------------------------------------
    def _open(self) -> None:
        try:
            import pyrealsense2 as rs
        except ImportError as exc:
            if "libusb" in str(exc):  # installed, but its binary needs the system's libusb
                raise BackendUnavailableError(
                    f"pyrealsense2 is installed but does not load ({exc}): install libusb 1.0 "
                    "(Debian/Ubuntu: apt-get install libusb-1.0-0)", extra="realsense", name="pyrealsense2") from exc
            raise BackendUnavailableError(
                f"the t265 backend needs pyrealsense2, which is not installed: {INSTALL_HINT}",
                extra="realsense", name="pyrealsense2") from exc
        self._version = check_pyrealsense2_version(rs)
        try:
            context = self._context_factory() if self._context_factory is not None else rs.context()
        except RuntimeError as exc:
            raise DeviceError(f"pyrealsense2 {self._version} could not create a context ({exc}); "
                              "check that libusb works and no other process has the USB devices locked") from exc
        serial = self._find_device(rs, context)  # the listing's device objects die when it returns (#4048)
        custom = self._pipeline_factory
        make: Callable[[str], PoseStream] = (partial(custom, context) if custom is not None
                                             else partial(PipelineStream, rs, context))
        self._stream = self._start(make, serial)
        self._context, self._serial = context, serial
        self._stamps.reset()
        self._counter.reset()
        self._fault, self._fault_detail = None, ""
        self._new_origin = True
        self._last_pose_at = self.clock.now()
        self._info = self._make_info(serial)

    def _find_device(self, rs: Any, context: Any) -> str:
        want = self.config.serial
        seen: list[str] = []
        try:
            for dev in context.query_devices():
                name = " ".join(str(dev.get_info(rs.camera_info.name)).split()) if dev.supports(
                    rs.camera_info.name) else "unnamed device"  # one line: software devices' names hold a newline
                # a camera in recovery or firmware-update mode has no serial number, and asking
                # for it raises: check first
                if not dev.supports(rs.camera_info.serial_number):
                    seen.append(f"{name} without a serial number (recovery or firmware-update mode?)")
                    continue
                serial = str(dev.get_info(rs.camera_info.serial_number))
                seen.append(f"{name} ({serial})")
                if "T265" in name and (want is None or _same_serial(serial, want)):
                    return serial
        except RuntimeError as exc:
            raise DeviceError(f"pyrealsense2 {self._version} could not list devices ({exc}); "
                              "replug the camera and try again") from exc
        what = f"T265 with serial {want}" if want else "T265"
        recovery = any("T265" in s and "without a serial" in s for s in seen)
        hint = ("a T265 without a serial number is in recovery or firmware-update mode: replug it, or update "
                "its firmware with realsense-viewer" if recovery else "check: " + "; ".join(DEVICE_CHECKS))
        raise DeviceNotFoundError(
            f"no {what} found (pyrealsense2 {self._version} sees: {', '.join(seen) or 'nothing'}); {hint}")

    def _start(self, make: Callable[[str], PoseStream], serial: str) -> PoseStream:
        c = self.config
        # a T265 restarted too soon after a stop fails to start (#4642 measured ~200 ms)
        wait = self._stopped_at + c.reopen_delay_s - self.clock.now()
        if wait > 0:
            self.clock.sleep(wait)
        last: RuntimeError | None = None
        for attempt in range(1, c.start_attempts + 1):
            stream = make(serial)
            try:
                call_within(stream.start, c.start_timeout_s, "pipeline.start")
                return stream
            except StartHung as exc:
                raise DeviceTimeoutError(
                    f"T265 {serial}: the pipeline start did not return within {c.start_timeout_s:g} s (librealsense "
                    "#6272, #7750: start and stop can hang); unplug and replug the camera, then open it again "
                    "(a new process may be needed if the library stays blocked)") from exc
            except RuntimeError as exc:
                last = exc
                log.debug("T265 %s: start attempt %d of %d failed: %s", serial, attempt, c.start_attempts, exc)
                if attempt < c.start_attempts:
                    self.clock.sleep(c.retry_delay_s)
        raise DeviceError(
            f"T265 {serial} is listed but its pose stream did not start in {c.start_attempts} attempt(s) "
            f"{c.retry_delay_s:g} s apart (last error: {last}). The T265 stays claimed while another pipeline or "
            "program holds it (librealsense #4048, #5719, #5883, #6445, #8232): close realsense-viewer, ROS nodes "
            "or other scripts using it, then open again; if it persists, unplug and replug it") from last

    def _close(self) -> None:
        stream, self._stream = self._stream, None
        self._context = None
        if stream is None:
            return
        try:
            call_within(stream.stop, self.config.stop_timeout_s, "pipeline.stop")
        except StartHung:
            log.warning("T265 %s: pipeline stop did not return within %g s (librealsense #6272, #7750); "
                        "left it on a background thread; replug the camera before opening it again",
                        self._serial, self.config.stop_timeout_s)
        except RuntimeError:
            pass  # already stopped or unplugged
        finally:
            self._stopped_at = self.clock.now()

    # -- reading -----------------------------------------------------------------------------
    def _read(self, timeout: float | None) -> Pose:
        assert self._stream is not None
        c = self.config
        if self._fault is T265Fault.DISCONNECTED:
            raise DeviceError(self._fault_detail)
        budget = c.stall_timeout_s if timeout is None else timeout
        start = self.clock.now()
        # each call waits up to frame_timeout_s; the call count is bounded too, so a library that
        # fails at once, or a clock that does not move, cannot turn this into a busy loop
        for _ in range(max(1, math.ceil(budget / c.frame_timeout_s)) + 1):
            remaining = budget - (self.clock.now() - start)
            per_call_ms = max(1, int(round(min(c.frame_timeout_s, max(remaining, 0.0)) * 1000)))
            try:
                frames = self._stream.wait_for_frames(per_call_ms)
            except RuntimeError as exc:
                if not is_frame_timeout(exc):
                    raise self._disconnected(exc) from exc
            else:
                frame = frames.get_pose_frame()
                if frame:
                    return self._pose(frame)
            if self.clock.now() - start >= budget:
                break
        raise self._timed_out(timeout)

    def _disconnected(self, exc: BaseException) -> DeviceError:
        self._fault = T265Fault.DISCONNECTED
        self._fault_detail = (
            f"T265 {self._serial} disconnected: the library lost the device or dropped the stream ({exc}). After a "
            "failed reconnect librealsense stops the pipeline and every later wait fails at once, so this tracker "
            "stops reading: check the cable and port, then close() and open() it (tracking restarts at a new origin)")
        return DeviceError(self._fault_detail)

    def _timed_out(self, timeout: float | None) -> DeviceTimeoutError:
        quiet = self.clock.now() - self._last_pose_at
        if timeout is not None and quiet < self.config.stall_timeout_s:
            return DeviceTimeoutError(f"T265 {self._serial}: no pose within {timeout:g} s")
        self._fault = T265Fault.STALLED
        return DeviceTimeoutError(
            f"T265 {self._serial} stalled: no pose for {quiet:.3g} s although its stream is running (the T265 can "
            "stop sending poses, librealsense #6362, #5084); close() and open() restarts it; if it recurs, use a "
            "powered USB 3 port and keep other cameras off the same controller")

    def _pose(self, frame: Any) -> Pose:
        data = frame.get_pose_data()
        arrival = self.clock.now()
        _, restarted = self._counter.update(int(frame.get_frame_number()))
        new_origin = self._new_origin or restarted
        if restarted:
            self._stamps.restart()  # a restarted stream may restart the camera clock too
        stamp = self._stamps.stamp(float(frame.get_timestamp()), arrival)
        self._new_origin = False
        self._last_pose_at = arrival
        if self._fault is T265Fault.STALLED:
            self._fault = None
        t, v, r, w = data.translation, data.velocity, data.rotation, data.angular_velocity
        quat_raw = np.array([r.x, r.y, r.z, r.w], dtype=np.float64)
        # a zero quaternion (rs.quaternion()'s default, sent before tracking starts) or NaNs has no
        # orientation: deliver the pose with the identity, never confident
        has_orientation = bool(np.all(np.isfinite(quat_raw)) and np.linalg.norm(quat_raw) > 1e-6)
        pos, quat, vel, ang = t265_to_world((t.x, t.y, t.z), quat_raw if has_orientation else (0.0, 0.0, 0.0, 1.0),
                                            (v.x, v.y, v.z), (w.x, w.y, w.z))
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
        return Pose(timestamp=stamp, position_m=pos, orientation_xyzw=quat, velocity_m_s=vel,
                    angular_velocity_rad_s=ang, tracker_confidence=tracker,
                    mapper_confidence=int(data.mapper_confidence),
                    confident=has_orientation and tracker >= self.config.min_confidence, origin_reset=new_origin)
