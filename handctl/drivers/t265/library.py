"""What the T265 backend needs of pyrealsense2: the version check, the stream seam, bounded calls.

The seam is small on purpose. The backend lists devices on a context and reads pose frame
sets from a started stream; both come from factories a caller may replace:

- a context factory, ``() -> rs.context`` (default: ``rs.context``), called once per ``open()``,
  so listing and streaming share one context (librealsense #4048, #6445: a T265 listed on one
  context cannot be started from a pipeline on another while the listing's device lives);
- a pipeline factory, ``(context, serial) -> PoseStream`` (default: :class:`PipelineStream`,
  an ``rs.pipeline`` on that context with the pose stream of that serial).

The real ``rs.pipeline`` cannot see an ``rs.software_device``, so the tests feed real
software-device frames through a real ``rs.syncer`` behind the same :class:`PoseStream` shape.
"""

from __future__ import annotations

import importlib.metadata
import re
import threading
from collections.abc import Callable
from typing import Any, Protocol

from ...errors import BackendUnavailableError, DeviceStateError

__all__ = ["PoseStream", "PipelineStream", "ContextFactory", "PipelineFactory", "StartHung",
           "check_pyrealsense2_version", "pyrealsense2_version", "is_frame_timeout", "call_within",
           "INSTALL_HINT", "LAST_T265_VERSION"]

LAST_T265_VERSION = (2, 53, 1)
INSTALL_HINT = ("pip install 'pyrealsense2==2.53.1.4623' (wheels for CPython 3.6-3.10 on x86-64 Linux and "
                "Windows only; on Python 3.11+ use a Python 3.10 environment or build librealsense v2.53.1 "
                "with its Python bindings from source, also the only route on ARM)")


class PoseStream(Protocol):
    """A T265 pose stream as the backend uses it (the shape of ``rs.pipeline``)."""

    def start(self) -> None:
        """Start streaming poses; raises ``RuntimeError`` as librealsense does."""
        ...

    def wait_for_frames(self, timeout_ms: int) -> Any:
        """The next frame set (with ``get_pose_frame()``); ``RuntimeError`` on a timeout or a lost device."""
        ...

    def stop(self) -> None:
        """Stop streaming; ``RuntimeError`` if it was not started."""
        ...


ContextFactory = Callable[[], Any]
PipelineFactory = Callable[[Any, str], PoseStream]


class PipelineStream:
    """The default :class:`PoseStream`: an ``rs.pipeline`` on the shared context, streaming
    the pose of one T265. A new ``rs.pipeline`` is made on each ``start()``.

    :param rs: the imported ``pyrealsense2`` module.
    :param context: the ``rs.context`` the device was listed on.
    :param serial: the serial number as the library reports it.
    """

    def __init__(self, rs: Any, context: Any, serial: str) -> None:
        self._rs, self._context, self._serial = rs, context, serial
        self._pipe: Any = None

    def start(self) -> None:
        rs = self._rs
        pipe = rs.pipeline(self._context)
        cfg = rs.config()
        cfg.enable_device(self._serial)
        cfg.enable_stream(rs.stream.pose)
        # rs.pipeline.start waits up to 15 s for a device it cannot resolve before raising
        # "No device connected"; resolving first fails in ~0.1 s, so the driver's bounded
        # retries are quick. start() resolves again (and can still fail: #5554).
        cfg.resolve(rs.pipeline_wrapper(pipe))
        pipe.start(cfg)
        self._pipe = pipe

    def wait_for_frames(self, timeout_ms: int) -> Any:
        if self._pipe is None:
            raise DeviceStateError("wait_for_frames cannot be called before start()")
        return self._pipe.wait_for_frames(timeout_ms)

    def stop(self) -> None:
        pipe, self._pipe = self._pipe, None
        if pipe is None:
            raise DeviceStateError("stop() cannot be called before start()")
        pipe.stop()


def _version_tuple(text: str) -> tuple[int, ...]:
    return tuple(int(p) for p in re.findall(r"\d+", text)[:3])


def pyrealsense2_version(rs: Any) -> str | None:
    """The version of the pyrealsense2 binary that is loaded, or ``None`` if nothing says.

    The compiled module's own ``rs.pyrealsense2.__version__`` comes first (the 2.53.1 wheel has
    no top-level ``rs.__version__``), then ``rs.__version__``, then the installed package's
    metadata (which a source build or a renamed package does not have).
    """
    for holder in (getattr(rs, "pyrealsense2", None), rs):
        version = getattr(holder, "__version__", None)
        if isinstance(version, str) and version:
            return version
    try:
        return importlib.metadata.version("pyrealsense2")
    except importlib.metadata.PackageNotFoundError:
        return None


def check_pyrealsense2_version(rs: Any) -> str:
    """The pyrealsense2 version string, after checking that the library still drives a T265.

    Two independent checks: the version (2.54 removed the T265) and the presence of the
    T265's device extension ``rs.tm2`` (gone from 2.54 on), so a build whose version
    cannot be read is still judged by what it contains.

    :raises BackendUnavailableError: for 2.54 or newer, or a library without ``rs.tm2``.
    """
    version = pyrealsense2_version(rs)
    shown = version or "of unknown version"
    parsed = _version_tuple(version) if version else ()
    if parsed and parsed[:2] >= (2, 54):
        raise BackendUnavailableError(
            f"pyrealsense2 {shown} has no T265 support (librealsense removed it in 2.54); the last release "
            f"that drives a T265 is 2.53.1: {INSTALL_HINT}", extra="realsense", name="pyrealsense2")
    if not hasattr(rs, "tm2"):
        raise BackendUnavailableError(
            f"pyrealsense2 {shown} has no T265 support (its module lacks rs.tm2, the T265 device extension "
            f"that 2.54 removed); install 2.53.1: {INSTALL_HINT}", extra="realsense", name="pyrealsense2")
    return version or "unknown"


def is_frame_timeout(exc: BaseException) -> bool:
    """Whether a librealsense ``RuntimeError`` is a plain frame timeout.

    ``rs.pipeline`` says "Frame didn't arrive within N", ``rs.syncer`` "Frame did not arrive
    in time!"; anything else (a failed reconnect, a pipeline that dropped its active state:
    "wait_for_frames cannot be called before start()") is not a timeout and must not be retried.
    """
    return "arrive" in str(exc)


class StartHung(Exception):
    """A library call did not return within its bound (internal; the driver turns it into a
    :class:`~handctl.errors.DeviceTimeoutError`)."""


def call_within(fn: Callable[[], Any], seconds: float, name: str) -> Any:
    """Run ``fn()`` on a daemon thread and wait at most ``seconds`` (wall time) for it.

    librealsense's start/stop can block for ever (#6272, #7750); a thread is the only way to
    bound a call into C++ that does not return. A call that overruns is left running on its
    daemon thread (it cannot be cancelled) and :class:`StartHung` is raised.

    :raises StartHung: when ``fn`` has not returned in time.
    :raises BaseException: whatever ``fn`` raised.
    """
    outcome: dict[str, Any] = {}

    def run() -> None:
        try:
            outcome["value"] = fn()
        except BaseException as exc:  # handed to the caller below
            outcome["error"] = exc

    worker = threading.Thread(target=run, name=f"handctl-t265-{name}", daemon=True)
    worker.start()
    worker.join(seconds)
    if worker.is_alive():
        raise StartHung(f"{name}() did not return within {seconds:g} s")
    if "error" in outcome:
        raise outcome["error"]
    return outcome.get("value")
