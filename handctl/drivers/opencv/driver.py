"""``opencv://``: a camera (webcam, video file or stream) through OpenCV's ``VideoCapture``.

URL forms::

    opencv://0                          # camera index 0 (/dev/video0 on Linux)
    opencv://0?width=640&height=480&fps=30
    opencv:///dev/video2                # a device path
    opencv:///home/me/approach.avi      # a recorded video (frames at the file's pace)

``read()`` returns the next frame as BGR uint8. OpenCV's ``read`` blocks inside the driver
(up to one frame period on a live camera) and cannot be interrupted, so ``timeout`` is
advisory: a frame that arrives late is still returned (a poll loop with ``timeout=0``
would otherwise never see one); a failed read raises
:class:`~handctl.errors.DeviceTimeoutError` when it took longer than ``timeout``, else
:class:`~handctl.errors.DeviceError` (a stream that ended or a camera that stopped).
"""

from __future__ import annotations

import logging
from typing import Any, ClassVar

from pydantic import Field

from ...clock import Clock
from ...config import BackendConfig
from ...errors import ConfigError, DeviceError, DeviceNotFoundError, DeviceTimeoutError
from ...lifecycle import SensorBase
from ...registry import BackendURL, config_from_url, url_form_of
from ...types import DeviceInfo, ImageFrame

__all__ = ["OpenCVCamera", "OpenCVCameraConfig"]

log = logging.getLogger(__name__)


class OpenCVCameraConfig(BackendConfig):
    source: str = Field(min_length=1, description="camera index, device path or video file")
    width: int | None = Field(None, ge=16, le=8192, description="requested frame width, px")
    height: int | None = Field(None, ge=16, le=8192, description="requested frame height, px")
    fps: float | None = Field(None, gt=0, le=1000, description="requested frame rate")


class OpenCVCamera(SensorBase[ImageFrame]):
    """A :class:`~handctl.interfaces.Camera` over ``cv2.VideoCapture``."""

    interface: ClassVar[str] = "Camera"
    url_form: ClassVar[str] = url_form_of("opencv")
    description: ClassVar[str] = "camera, video file or stream through OpenCV VideoCapture"

    def __init__(self, config: OpenCVCameraConfig, *, clock: Clock | None = None) -> None:
        super().__init__(clock=clock)
        self.config = config
        self._cap: Any = None
        self._info = self._make_info(None, None, None)

    @classmethod
    def from_url(cls, url: BackendURL, *, clock: Clock | None = None) -> OpenCVCamera:
        source = url.host or url.path
        if not source:
            raise ConfigError(f"{url.raw!r}: name a camera index or a path; expected {cls.url_form}")
        return cls(config_from_url(OpenCVCameraConfig, url, cls.url_form, source=source), clock=clock)

    def _make_info(self, w: int | None, h: int | None, fps: float | None) -> DeviceInfo:
        return DeviceInfo(interface="Camera", backend="opencv://", model="OpenCV VideoCapture", channels=("b", "g", "r"),
                          units="uint8", sample_rate_hz=fps, extra={"source": self.config.source, "width": w, "height": h})

    def _open(self) -> None:
        import cv2

        src: int | str = int(self.config.source) if self.config.source.isdigit() else self.config.source
        cap = cv2.VideoCapture(src)
        if not cap.isOpened():
            cap.release()
            raise DeviceNotFoundError(f"opencv://{self.config.source}: cannot open this camera or file")
        c = self.config
        if c.width is not None:
            cap.set(cv2.CAP_PROP_FRAME_WIDTH, c.width)
        if c.height is not None:
            cap.set(cv2.CAP_PROP_FRAME_HEIGHT, c.height)
        if c.fps is not None:
            cap.set(cv2.CAP_PROP_FPS, c.fps)
        w, h = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        fps = float(cap.get(cv2.CAP_PROP_FPS)) or None
        self._cap = cap
        self._info = self._make_info(w or None, h or None, fps)

    def _close(self) -> None:
        if self._cap is not None:
            try:
                self._cap.release()
            finally:
                self._cap = None

    def _read(self, timeout: float | None) -> ImageFrame:
        t0 = self.clock.now()
        ok, image = self._cap.read()
        t1 = self.clock.now()
        if not ok or image is None:
            if timeout is not None and t1 - t0 > timeout:
                raise DeviceTimeoutError(f"opencv://{self.config.source}: no frame within {timeout:g} s "
                                         f"(waited {t1 - t0:.3f} s)")
            raise DeviceError(f"opencv://{self.config.source}: no frame (camera stopped or end of stream)")
        if timeout is not None and t1 - t0 > timeout:
            # The frame exists; dropping it would only make a poll loop (timeout=0) blind.
            log.debug("opencv://%s: frame took %.3f s (timeout %g s)", self.config.source, t1 - t0, timeout)
        if image.ndim == 3 and image.shape[2] == 4:
            image = image[:, :, :3]
        return ImageFrame(timestamp=t1, image=image)
