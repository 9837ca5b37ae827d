"""Message set of handctl's FSR sensor-band bridge (device kind 1).

On top of the common frames of :class:`~handctl.drivers.bridge.codec.BridgeProtocol`:

======  ==============  =========  ========================================================
type    name            direction  payload (little-endian)
======  ==============  =========  ========================================================
0x20    SAMPLES         dev->host  tick u32, Vin mV u16 per band, ADC counts u16 per sensor
                                   (band order, then sensor order)
0x21    SET_EXCITATION  host->dev  band index u8, Vin mV u16 -> ACK (value: applied mV
                                   after the DAC's quantisation)
======  ==============  =========  ========================================================

HELLO's layout part: bands u8, sensors u8 per band, ADC bits u8, ADC full scale mV u16,
DAC bits u8, DAC full scale mV u16, Rref Ohm u32.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from functools import lru_cache
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from ...errors import ProtocolError
from ..bridge.codec import BridgeProtocol, pack, unpack

__all__ = ["FSRBandLayout", "FSRSamples", "FSRBandProtocol"]


@dataclass(frozen=True)
class FSRBandLayout:
    """What an FSR bridge reports about its hardware in HELLO.

    :ivar sensors: sensors per band, in band order.
    :ivar adc_bits: ADC resolution. :ivar adc_full_scale_mv: ADC full scale (and amplifier
        rail), mV. :ivar dac_bits: Vin DAC resolution. :ivar dac_full_scale_mv: highest Vin,
        mV. :ivar r_ref_ohm: amplifier reference resistor, Ohm.
    """

    sensors: tuple[int, ...]
    adc_bits: int = 12
    adc_full_scale_mv: int = 5000
    dac_bits: int = 12
    dac_full_scale_mv: int = 5000
    r_ref_ohm: int = 100_000

    @property
    def n_sensors(self) -> int:
        return int(sum(self.sensors))


@dataclass(frozen=True, eq=False)
class FSRSamples:
    """One SAMPLES frame: :ivar tick: bridge timestamp counter. :ivar vin_mv: (bands,)
    applied Vin, mV. :ivar counts: (sensors,) ADC counts."""

    tick: int
    vin_mv: NDArray[np.int64]
    counts: NDArray[np.int64]


@lru_cache(maxsize=16)
def _samples_dtype(bands: int, sensors: int) -> np.dtype[np.void]:
    """One SAMPLES payload as a numpy record (built once per layout: ~3 us each time)."""
    return np.dtype([("tick", "<u4"), ("vin", "<u2", (bands,)), ("counts", "<u2", (sensors,))])


class FSRBandProtocol(BridgeProtocol):
    """Frame types and payloads of the FSR band bridge."""

    NAME: ClassVar[str] = "handctl-fsrband/1"
    DEVICE_KIND: ClassVar[int] = 1
    SAMPLES: ClassVar[int] = 0x20
    SET_EXCITATION: ClassVar[int] = 0x21

    def encode_layout(self, layout: FSRBandLayout) -> bytes:
        return (pack("<B", len(layout.sensors), what="FSR band layout") + bytes(layout.sensors)
                + pack("<BHBHI", layout.adc_bits, layout.adc_full_scale_mv, layout.dac_bits,
                       layout.dac_full_scale_mv, layout.r_ref_ohm, what="FSR band layout"))

    def decode_layout(self, data: bytes) -> FSRBandLayout:
        """:raises ProtocolError: for a malformed layout."""
        if not data:
            raise ProtocolError("FSR band HELLO has no layout")
        n = data[0]
        if n == 0 or len(data) != 1 + n + 10:
            raise ProtocolError(f"FSR band layout for {n} bands must be {1 + n + 10} bytes, got {len(data)}")
        sensors = tuple(data[1:1 + n])
        adc_bits, adc_mv, dac_bits, dac_mv, r_ref = struct.unpack("<BHBHI", data[1 + n:])
        if not (1 <= adc_bits <= 16 and 1 <= dac_bits <= 16 and adc_mv and dac_mv and r_ref and all(sensors)):
            raise ProtocolError(f"FSR band layout has an impossible value: sensors {sensors}, ADC {adc_bits} bit "
                                f"{adc_mv} mV, DAC {dac_bits} bit {dac_mv} mV, Rref {r_ref} Ohm")
        return FSRBandLayout(sensors, adc_bits, adc_mv, dac_bits, dac_mv, r_ref)

    def encode_samples(self, tick: int, vin_mv: NDArray[np.int64], counts: NDArray[np.int64]) -> bytes:
        return pack("<I", tick, what="SAMPLES") + np.asarray(vin_mv, "<u2").tobytes() + np.asarray(counts, "<u2").tobytes()

    def decode_samples(self, payload: bytes, layout: FSRBandLayout) -> FSRSamples:
        """:raises ProtocolError: for a payload that does not fit ``layout``."""
        bands, n = len(layout.sensors), layout.n_sensors
        size = 4 + 2 * bands + 2 * n
        if len(payload) != size:
            raise ProtocolError(f"SAMPLES payload for {bands} bands / {n} sensors must be {size} bytes, got {len(payload)}")
        (tick,) = struct.unpack("<I", payload[:4])
        words = np.frombuffer(payload, "<u2", offset=4).astype(np.int64)
        counts = words[bands:]
        if counts.size and int(counts.max()) >= 1 << layout.adc_bits:
            raise ProtocolError(f"SAMPLES count {int(counts.max())} exceeds the {layout.adc_bits}-bit ADC range")
        return FSRSamples(int(tick), words[:bands], counts)

    def decode_samples_batch(self, payloads: bytes, layout: FSRBandLayout
                             ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
        """Many SAMPLES payloads of ``layout``, joined end to end, decoded in one numpy pass.

        The same numbers as :meth:`decode_samples` frame by frame; the ADC range is left to
        the caller to check (a batch may hold one bad sample among good ones).

        :returns: ``(tick (m,), vin_mv (m, bands), counts (m, sensors))``.
        :raises ProtocolError: for a length that is not a whole number of payloads.
        """
        tick, vin_mv, counts = self.sample_columns(payloads, layout)
        return tick.astype(np.int64), vin_mv.astype(np.int64), counts.astype(np.int64)

    def sample_columns(self, payloads: bytes, layout: FSRBandLayout
                       ) -> tuple[NDArray[np.uint32], NDArray[np.uint16], NDArray[np.uint16]]:
        """:meth:`decode_samples_batch` without the conversion to int64: read-only views
        of ``payloads`` as the wire's own unsigned integers (the same values, no copy).

        :returns: ``(tick (m,) u32, vin_mv (m, bands) u16, counts (m, sensors) u16)``.
        :raises ProtocolError: for a length that is not a whole number of payloads.
        """
        rows_dtype = _samples_dtype(len(layout.sensors), layout.n_sensors)
        if len(payloads) % rows_dtype.itemsize:
            raise ProtocolError(f"{len(payloads)} bytes are not whole {rows_dtype.itemsize}-byte SAMPLES payloads")
        rows = np.frombuffer(payloads, rows_dtype)
        return rows["tick"], rows["vin"], rows["counts"]

    def encode_set_excitation(self, band: int, vin_mv: int) -> bytes:
        return pack("<BH", band, vin_mv, what="SET_EXCITATION")

    def decode_set_excitation(self, payload: bytes) -> tuple[int, int]:
        band, mv = unpack("<BH", payload, "SET_EXCITATION")
        return int(band), int(mv)
