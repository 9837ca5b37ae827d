"""QR decoders: ZBar through pyzbar, or OpenCV's ``QRCodeDetector`` when libzbar is missing.

Both libraries are imported only when a decoder is built. :func:`available_decoders`
says which ones work on this machine (pyzbar is installed with ``handctl[vision]`` but
also needs the system library ``libzbar0``); :func:`make_decoder` builds one by name and
``"auto"`` prefers ZBar, the library the thesis used, and falls back to OpenCV.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from ..errors import BackendUnavailableError, ConfigError

__all__ = ["QRDetection", "QRDecoder", "PyzbarDecoder", "OpenCVDecoder", "available_decoders", "make_decoder",
           "DECODER_NAMES"]

log = logging.getLogger(__name__)
DECODER_NAMES = ("pyzbar", "opencv")


@dataclass(frozen=True)
class QRDetection:
    """A decoded QR code.

    :ivar payload: the decoded text (untrusted: use it only as a lookup key).
    :ivar corners_px: (4, 2) corner points in the image, px (``nan`` when not reported).
    """

    payload: str
    corners_px: NDArray[np.float64]


@runtime_checkable
class QRDecoder(Protocol):
    name: str

    def decode(self, image: NDArray[np.uint8]) -> list[QRDetection]:
        """Every QR code found in a grey (H, W) or BGR (H, W, 3) uint8 image."""
        ...


def _grey(image: NDArray[np.uint8]) -> NDArray[np.uint8]:
    img = np.asarray(image, dtype=np.uint8)
    if img.ndim == 3:
        # BGR -> luma (ITU-R 601 weights), without needing cv2 for the pyzbar path
        img = np.round(img[..., 0] * 0.114 + img[..., 1] * 0.587 + img[..., 2] * 0.299).astype(np.uint8)
    return np.ascontiguousarray(img)


def _text(data: bytes) -> str | None:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


class PyzbarDecoder:
    """ZBar via pyzbar. :raises BackendUnavailableError: without pyzbar or libzbar."""

    name = "pyzbar"

    def __init__(self) -> None:
        try:
            from pyzbar import pyzbar
        except ImportError as exc:  # pyzbar missing, or its ctypes load of libzbar failed
            raise BackendUnavailableError(
                f"the pyzbar decoder needs pyzbar and the ZBar library ({exc}): pip install 'handctl[vision]' "
                "and install libzbar0 (apt-get install libzbar0; brew install zbar)", extra="vision", name="pyzbar"
            ) from exc
        self._pyzbar = pyzbar

    def decode(self, image: NDArray[np.uint8]) -> list[QRDetection]:
        grey = _grey(image)
        h, w = grey.shape
        found = self._pyzbar.decode((grey.tobytes(), w, h), symbols=[self._pyzbar.ZBarSymbol.QRCODE])
        out = []
        for sym in found:
            text = _text(sym.data)
            if text is None:
                log.warning("ignoring a QR code whose payload is not UTF-8 text")
                continue
            pts = np.array([(p.x, p.y) for p in sym.polygon], dtype=np.float64)
            out.append(QRDetection(text, pts if pts.shape == (4, 2) else np.full((4, 2), np.nan)))
        return out


class OpenCVDecoder:
    """OpenCV's ``QRCodeDetector``. :raises BackendUnavailableError: without opencv."""

    name = "opencv"

    def __init__(self) -> None:
        try:
            import cv2
        except ImportError as exc:
            raise BackendUnavailableError(f"the opencv decoder needs OpenCV ({exc}): pip install 'handctl[vision]'",
                                          extra="vision", name="cv2") from exc
        self._cv2 = cv2
        self._detector = cv2.QRCodeDetector()

    def decode(self, image: NDArray[np.uint8]) -> list[QRDetection]:
        grey = _grey(image)
        try:
            text, points, _ = self._detector.detectAndDecode(grey)
        except self._cv2.error as exc:
            # OpenCV asserts on some degenerate candidate regions; that is "nothing found"
            log.debug("QRCodeDetector failed on a frame: %s", exc)
            return []
        if not text:
            return []
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2) if points is not None else np.full((4, 2), np.nan)
        return [QRDetection(str(text), pts[:4] if pts.shape[0] >= 4 else np.full((4, 2), np.nan))]


def available_decoders() -> list[str]:
    """Names of the decoders that can be built here, preferred first."""
    out = []
    for name in DECODER_NAMES:
        try:
            make_decoder(name)
        except BackendUnavailableError:
            continue
        out.append(name)
    return out


def make_decoder(name: str = "auto") -> QRDecoder:
    """A decoder by name: ``"pyzbar"``, ``"opencv"`` or ``"auto"`` (pyzbar, else opencv).

    :raises BackendUnavailableError: when the chosen decoder (or, for auto, both) is missing.
    :raises ConfigError: for an unknown name.
    """
    if name == "pyzbar":
        return PyzbarDecoder()
    if name == "opencv":
        return OpenCVDecoder()
    if name == "auto":
        try:
            return PyzbarDecoder()
        except BackendUnavailableError as exc:
            log.info("ZBar unavailable (%s); falling back to OpenCV's QR detector", exc)
            return OpenCVDecoder()
    raise ConfigError(f"unknown QR decoder {name!r}; expected one of auto, {', '.join(DECODER_NAMES)}")
