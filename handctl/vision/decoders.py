"""QR decoders: zxing-cpp (with a cascade of cheap image clean-ups), ZBar through pyzbar,
and OpenCV's ``QRCodeDetector``.

Every library is imported only when a decoder is built. :func:`available_decoders` says
which ones work on this machine; :func:`make_decoder` builds one by name. ``"auto"`` prefers
the zxing-cpp cascade (its wheel bundles its native library, so nothing else is needed; on
the ``vision evaluate`` sweep it decodes more frames than ZBar, in a fraction of the time),
then ZBar (the library the thesis used; pyzbar also needs the system library ``libzbar0``),
then OpenCV.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from ..errors import BackendUnavailableError, ConfigError

__all__ = ["QRDetection", "QRDecoder", "ZXingDecoder", "CascadeDecoder", "PyzbarDecoder", "OpenCVDecoder",
           "available_decoders", "make_decoder", "DECODER_NAMES", "unsharp_mask", "upscale2", "wiener_deblur",
           "shows_print_contrast", "GATE_RATIO", "GATE_WINDOW_PX"]

log = logging.getLogger(__name__)
#: every decoder :func:`make_decoder` can build, in the order ``"auto"`` prefers them
DECODER_NAMES = ("cascade", "zxing", "pyzbar", "opencv")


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
    if img.ndim == 3 and img.shape[2] == 3 and np.array_equal(img[..., 0], img[..., 1]) \
            and np.array_equal(img[..., 0], img[..., 2]):
        # a grey frame stored as BGR: the weights below sum to 1, and for every level 0..255 the
        # rounded weighted sum is the level itself (checked for all 256 in tests/vision)
        return np.ascontiguousarray(img[..., 0])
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


class ZXingDecoder:
    """zxing-cpp, restricted to QR codes, on the grey image.

    :raises BackendUnavailableError: without the ``zxing-cpp`` package (``handctl[vision]``).
    """

    name = "zxing"

    def __init__(self) -> None:
        try:
            import zxingcpp
        except ImportError as exc:
            raise BackendUnavailableError(f"the zxing decoder needs zxing-cpp ({exc}): pip install 'handctl[vision]'",
                                          extra="vision", name="zxingcpp") from exc
        self._zx = zxingcpp
        self._formats = zxingcpp.BarcodeFormats(zxingcpp.BarcodeFormat.QRCode)

    def decode(self, image: NDArray[np.uint8]) -> list[QRDetection]:
        img = np.ascontiguousarray(image, dtype=np.uint8)  # zxing converts BGR to luma itself, in C++
        out = []
        # dark modules on light paper: no inverted search; QR finder patterns are rotation-free already
        for code in self._zx.read_barcodes(img, formats=self._formats, try_rotate=False, try_invert=False):
            if not code.valid:
                continue
            p = code.position
            corners = np.array([(p.top_left.x, p.top_left.y), (p.top_right.x, p.top_right.y),
                                (p.bottom_right.x, p.bottom_right.y), (p.bottom_left.x, p.bottom_left.y)],
                               dtype=np.float64)
            out.append(QRDetection(str(code.text), corners))
        return out


def _cv2() -> Any:
    try:
        import cv2
    except ImportError as exc:
        raise BackendUnavailableError(f"the cascade's image stages need OpenCV ({exc}): pip install 'handctl[vision]'",
                                      extra="vision", name="cv2") from exc
    return cv2


def unsharp_mask(grey: NDArray[np.uint8], sigma_px: float = 1.5, amount: float = 1.5) -> NDArray[np.uint8]:
    """Sharpen: ``grey + amount * (grey - gaussian(grey, sigma_px))``, saturated to 0..255.

    Restores the module edges a slight defocus softens, so the binarizer sees square modules.

    :raises BackendUnavailableError: without OpenCV.
    """
    cv2 = _cv2()
    blurred = cv2.GaussianBlur(grey, (0, 0), sigma_px)
    return np.asarray(cv2.addWeighted(grey, 1.0 + amount, blurred, -amount, 0.0), dtype=np.uint8)


def upscale2(grey: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """Twice the size by bilinear interpolation: a distant code's 1-2 px modules become 2-4 px,
    enough for the finder-pattern ratio test (1:1:3:1:1) to pass.

    :raises BackendUnavailableError: without OpenCV.
    """
    cv2 = _cv2()
    return np.asarray(cv2.resize(grey, None, fx=2.0, fy=2.0, interpolation=cv2.INTER_LINEAR), dtype=np.uint8)


@lru_cache(maxsize=8)
def _wiener_filter(shape: tuple[int, int], sigma_px: float, snr: float) -> NDArray[np.float64]:
    h, w = shape
    fy = np.fft.fftfreq(h)[:, None]
    fx = np.fft.rfftfreq(w)[None, :]
    otf = np.exp(-2.0 * (np.pi * sigma_px) ** 2 * (fx * fx + fy * fy))  # the Gaussian's transfer function
    return otf / (otf * otf + 1.0 / snr)


def _centred_spectrum(grey: NDArray[np.uint8]) -> tuple[NDArray[np.complex128], float]:
    """The real FFT of ``grey`` minus its mean, and the mean (the part of :func:`wiener_deblur`
    that does not depend on the blur width, so the cascade computes it once per frame)."""
    from scipy import fft

    g = grey.astype(np.float64)
    mean = g.mean()
    g -= mean
    # SciPy's pocketfft gives numpy.fft.rfft2's bits here (checked in tests/vision against
    # numpy), faster
    return fft.rfft2(g), float(mean)


def _wiener_apply(spectrum: NDArray[np.complex128], mean: float, shape: tuple[int, int], sigma_px: float,
                  snr: float) -> NDArray[np.uint8]:
    from scipy import fft

    filtered = spectrum * _wiener_filter(shape, float(sigma_px), float(snr))
    # numpy.fft.irfft2 is an inverse FFT down the columns, then a real inverse FFT along the rows,
    # each scaled by 1 / its length: the same two SciPy transforms give its bits (tests/vision)
    restored = fft.irfft(fft.ifft(filtered, axis=0, overwrite_x=True), n=shape[1], axis=1)
    restored += mean
    np.round(restored, out=restored)
    np.clip(restored, 0, 255, out=restored)
    return restored.astype(np.uint8)


def wiener_deblur(grey: NDArray[np.uint8], sigma_px: float = 2.0, snr: float = 100.0) -> NDArray[np.uint8]:
    """Undo a Gaussian blur of ``sigma_px`` by Wiener deconvolution (FFT, noise-to-signal 1/``snr``).

    A defocused close-up is the common failure of a wrist camera; the blur's width is not
    known, so the cascade tries this at typical widths after the cheaper stages failed.
    """
    spectrum, mean = _centred_spectrum(grey)
    return _wiener_apply(spectrum, mean, grey.shape, sigma_px, snr)


#: the cascade's stages after the raw frame, cheapest first; each runs only when every earlier
#: one found nothing, on the grey frame or on the previous stage's output (``from``)
CASCADE_STAGES: tuple[tuple[str, str, Callable[[NDArray[np.uint8]], NDArray[np.uint8]]], ...] = (
    ("unsharp", "grey", unsharp_mask),
    ("upscale2", "unsharp", upscale2),
    ("deblur2", "grey", lambda g: wiener_deblur(g, 2.0, 100.0)),
    ("deblur3", "grey", lambda g: upscale2(wiener_deblur(g, 3.0, 3000.0))),
)
# The deblur widths and noise-to-signal ratios were chosen on frames of the vision sweep rendered
# with seeds 123 and 321, not on the evaluation's seed 0: for a 2 px blur snr 100 decodes 12 of 12,
# for 3 px, sigma 3 with snr 3000 and an upscale 14 of 24 (sigma 2.75: at most 8; snr 30000: 0).
_UPSCALED = {"upscale2", "deblur3"}
#: the deblur stages of CASCADE_STAGES as (sigma px, snr, upscaled afterwards), so the cascade can
#: share one FFT of the frame between them (tests check the result against CASCADE_STAGES' functions)
_DEBLURS: dict[str, tuple[float, float, bool]] = {"deblur2": (2.0, 100.0, False), "deblur3": (3.0, 3000.0, True)}


#: the gate's window, px: about one finder pattern (7 modules) at the module sizes the cascade
#: reads (2-4 px), so a window on it holds the dark centre and the light ring or quiet zone
GATE_WINDOW_PX = 16
#: the gate's brightness ratio: a window must hold a pixel at least this many times as bright as
#: another, counting grey levels from 1 (``(max + 1) >= GATE_RATIO * (min + 1)``)
GATE_RATIO = 2


def shows_print_contrast(grey: NDArray[np.uint8], window_px: int = GATE_WINDOW_PX) -> bool:
    """Whether any ``window_px`` x ``window_px`` window of ``grey`` holds a pixel at least
    :data:`GATE_RATIO` times as bright as another (grey levels counted from 1).

    The cascade's gate: a printed code is dark ink on light paper, ~10x apart in reflectance
    (0.08 and 0.9 in :mod:`handctl.sim.qr_scene`; laser print on office paper is similar), and a
    ratio of reflectances does not depend on how brightly the scene is lit. A plain surface's
    texture and the sensor's noise stay below 2x (up to 1.7x on the simulated table at noise
    sigma 3) except in very dim frames, where the gate simply lets the frame through; frames the
    clean-up stages decoded showed 5x or more (simulated, 16 px window; chosen on seeds 6-7 of
    ``demo preshape``, 123 and 321 of the ``vision evaluate`` sweep and 555 of a random
    condition mix, not on the evaluation seeds). A code blurred until no window shows 2x is
    rejected too: none of those was readable by any stage in those runs. Two cheap OpenCV passes
    (a grey dilation and erosion).

    :raises BackendUnavailableError: without OpenCV.
    """
    cv2 = _cv2()
    kernel = np.ones((window_px, window_px), np.uint8)
    brightest, darkest = cv2.dilate(grey, kernel), cv2.erode(grey, kernel)
    # (max + 1) >= 2 (min + 1)  <=>  max - min > min, in uint8 without overflow (max >= min)
    return bool(cv2.countNonZero(cv2.compare(cv2.subtract(brightest, darkest), darkest, cv2.CMP_GT)))


class CascadeDecoder:
    """zxing-cpp on the raw frame, then on cleaned-up versions of it until one decodes.

    Stages: the raw frame; an unsharp mask; a 2x upscale of the sharpened frame; Wiener
    deblurs for a ~2 px and a ~3 px defocus (the latter upscaled). A clear frame costs one
    zxing call (~1-2 ms); only frames the earlier stages cannot read pay for the later ones
    (~30-60 ms here for all of them). Corners found on an upscaled frame are mapped back to the
    original's pixels. :attr:`last_stage` names the stage that decoded the last frame (``None``:
    nothing found).

    A camera watching for labels mostly sees none, so after the raw stage a cheap **gate**
    (:func:`shows_print_contrast`) decides whether the clean-ups can have anything to work on:
    a frame without a window where one pixel is twice as bright as another (ink next to paper)
    skips them (:attr:`last_gated` is then true). On the ``vision evaluate`` sweep the gate
    passes every frame, and on ``demo preshape`` it stops only frames that show just the table;
    ``gate=False`` runs every stage on every frame.

    :param stages: how many stages after the raw one to try (0..4; fewer bounds the cost of an
        empty frame in a live loop).
    :param gate: skip the clean-up stages on frames without print contrast (default on).
    :raises BackendUnavailableError: without zxing-cpp or OpenCV.
    :raises ConfigError: for ``stages`` outside 0..4.
    """

    name = "cascade"

    def __init__(self, stages: int = len(CASCADE_STAGES), *, gate: bool = True) -> None:
        if not 0 <= stages <= len(CASCADE_STAGES):
            raise ConfigError(f"stages must be 0..{len(CASCADE_STAGES)}, got {stages}")
        self._zxing = ZXingDecoder()
        _cv2()
        self._stages = CASCADE_STAGES[:stages]
        self.gate = gate
        self.last_stage: str | None = None
        self.last_gated = False

    def decode(self, image: NDArray[np.uint8]) -> list[QRDetection]:
        self.last_gated = False
        found = self._zxing.decode(image)  # the raw stage reads the frame as it is
        if found:
            self.last_stage = "raw"
            return found
        grey = _grey(image)
        if self.gate and self._stages and not shows_print_contrast(grey):
            self.last_stage, self.last_gated = None, True
            return []
        frames = {"grey": grey}
        spectrum: tuple[NDArray[np.complex128], float] | None = None
        for stage, source, prepare in self._stages:
            deblur = _DEBLURS.get(stage)
            if deblur is not None and source == "grey":
                # the deblur stages share the frame's spectrum (same bits as wiener_deblur)
                if spectrum is None:
                    spectrum = _centred_spectrum(grey)
                sigma, snr, upscaled = deblur
                restored = _wiener_apply(spectrum[0], spectrum[1], grey.shape, sigma, snr)
                frames[stage] = upscale2(restored) if upscaled else restored
            else:
                frames[stage] = prepare(frames[source])
            found = self._zxing.decode(frames[stage])
            if found:
                self.last_stage = stage
                if stage in _UPSCALED:
                    found = [QRDetection(d.payload, d.corners_px / 2.0) for d in found]
                return found
        self.last_stage = None
        return []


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


_FACTORIES: dict[str, Callable[[], QRDecoder]] = {
    "cascade": CascadeDecoder, "zxing": ZXingDecoder, "pyzbar": PyzbarDecoder, "opencv": OpenCVDecoder,
}


def make_decoder(name: str = "auto") -> QRDecoder:
    """A decoder by name: ``"cascade"``, ``"zxing"``, ``"pyzbar"``, ``"opencv"``, or ``"auto"``
    (the first of those that can be built here, in that order).

    :raises BackendUnavailableError: when the chosen decoder (or, for auto, every one) is missing.
    :raises ConfigError: for an unknown name.
    """
    if name in _FACTORIES:
        return _FACTORIES[name]()
    if name == "auto":
        reasons = []
        for candidate in DECODER_NAMES:
            try:
                return _FACTORIES[candidate]()
            except BackendUnavailableError as exc:
                log.info("QR decoder %s unavailable (%s); trying the next", candidate, exc)
                reasons.append(str(exc))
        raise BackendUnavailableError("no QR decoder is installed: pip install 'handctl[vision]' (" + "; ".join(reasons) + ")",
                                      extra="vision", name="zxingcpp")
    raise ConfigError(f"unknown QR decoder {name!r}; expected one of auto, {', '.join(DECODER_NAMES)}")
