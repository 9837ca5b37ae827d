"""Pre-grasp selection: read camera frames until a known QR code names a grip."""

from __future__ import annotations

import logging
from dataclasses import dataclass

from ..clock import Clock
from ..errors import ConfigError, DeviceTimeoutError
from ..interfaces import Camera
from .decoders import QRDecoder
from .mapping import GripMapping

__all__ = ["PregraspSelector", "Selection"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Selection:
    """A recognised grip.

    :ivar grip: grip name. :ivar payload: the QR payload that selected it.
    :ivar timestamp: s, time of the frame it was recognised in (camera clock).
    :ivar frames: frames examined for this selection.
    """

    grip: str
    payload: str
    timestamp: float
    frames: int


class PregraspSelector:
    """Turns camera frames into grip selections.

    :param camera: an open camera.
    :param decoder: a QR decoder (see :func:`~handctl.vision.decoders.make_decoder`).
    :param mapping: payload -> grip table; unknown payloads are logged and ignored.
    :param confirm_frames: consecutive frames that must agree before a grip is selected
        (1 = the first decode; 2 rejects a single misread frame).
    """

    def __init__(self, camera: Camera, decoder: QRDecoder, mapping: GripMapping, *, confirm_frames: int = 1) -> None:
        if confirm_frames < 1:
            raise ConfigError(f"confirm_frames must be >= 1, got {confirm_frames}")
        self.camera, self.decoder, self.mapping, self.confirm_frames = camera, decoder, mapping, confirm_frames
        self._streak: tuple[str | None, int] = (None, 0)
        self._frames = 0

    def reset(self) -> None:
        self._streak, self._frames = (None, 0), 0

    def poll(self, timeout: float | None = 0.0) -> Selection | None:
        """Examine the next frame (waiting at most ``timeout`` s); a :class:`Selection`
        once a known payload has been seen ``confirm_frames`` times in a row."""
        try:
            frame = self.camera.read(timeout=timeout)
        except DeviceTimeoutError:
            return None
        self._frames += 1
        grip = payload = None
        for det in self.decoder.decode(frame.image):
            found = self.mapping.lookup(det.payload)
            if found is not None:
                grip, payload = found, det.payload
                break
        prev, n = self._streak
        self._streak = (grip, n + 1 if grip is not None and grip == prev else (1 if grip is not None else 0))
        if grip is not None and payload is not None and self._streak[1] >= self.confirm_frames:
            sel = Selection(grip, payload, frame.timestamp, self._frames)
            self.reset()
            return sel
        return None

    def wait(self, clock: Clock, timeout_s: float) -> Selection | None:
        """Poll frames until a selection or until ``timeout_s`` passed on ``clock``."""
        end = clock.now() + timeout_s
        while clock.now() < end:
            sel = self.poll(timeout=max(0.0, end - clock.now()))
            if sel is not None:
                return sel
        return None
