"""Vision pre-grasp selection: QR codes on objects select the grip (thesis section 3.3).

Depends only on :mod:`handctl.types` and :mod:`handctl.interfaces`; zxing-cpp, pyzbar and
OpenCV are imported when a decoder is built.
"""

from .decoders import (
    DECODER_NAMES,
    CascadeDecoder,
    OpenCVDecoder,
    PyzbarDecoder,
    QRDecoder,
    QRDetection,
    ZXingDecoder,
    available_decoders,
    make_decoder,
)
from .mapping import GripMapping
from .selector import PregraspSelector, Selection

__all__ = ["DECODER_NAMES", "CascadeDecoder", "ZXingDecoder", "OpenCVDecoder", "PyzbarDecoder", "QRDecoder", "QRDetection", "available_decoders",
           "make_decoder", "GripMapping", "PregraspSelector", "Selection"]
