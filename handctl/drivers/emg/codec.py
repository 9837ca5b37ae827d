"""Message set of handctl's serial EMG bridge (device kind 3), version 1.

A bridge here is a microcontroller with a differential EMG front end (pre-amplifier, an
optional programmable-gain stage) and a signed ADC. It samples every channel on one timer
(1-4 kHz) and sends the samples in packets of ``samples_per_packet`` per channel. On top
of the common frames of :class:`~handctl.drivers.bridge.codec.BridgeProtocol`
(all integers little-endian; ``docs/backends/emg.md`` is the firmware-side specification):

======  ============  =========  ========================================================
type    name          direction  payload (little-endian)
======  ============  =========  ========================================================
0x30    EMG_SAMPLES   dev->host  tick u32 (bridge tick of the packet's first sample),
                                 first_sample u32 (index of that sample since
                                 START_STREAM, wraps), status u8 (flags below),
                                 n u8 (samples per channel), then n x channels i16
                                 ADC counts, sample-major (s0c0 s0c1 .. s1c0 ..)
0x31    CONFIGURE     host->dev  sample_period_us u16 (250..1000), samples_per_packet
                                 u8, pga_gain u8 -> ACK (value: the sample period
                                 applied, us); refused (OUT_OF_RANGE, nothing applied)
                                 outside the layout's limits
======  ============  =========  ========================================================

START_STREAM's period for this bridge is the **packet** period,
``samples_per_packet * sample_period_us``; any other value is refused (OUT_OF_RANGE).

Status flags: bit 0 ``CLIPPED`` (an ADC conversion in this packet hit a rail), bit 1
``LEAD_OFF`` (the front end's lead-off detector fired on some channel); bits 2-7 are 0.

HELLO's layout part (12 bytes + 1 per PGA gain): channels u8, adc_bits u8 (2..16),
vref_uv u32 (ADC input full scale: counts ``+-2**(adc_bits-1)`` are ``+-vref``, uV),
front_end_gain_x100 u16 (fixed pre-amplifier gain x100, e.g. 30000 for the Motion Lab
Y03's 300), min_sample_period_us u16, max_samples_per_packet u8, n_gains u8, then n_gains
PGA gains u8 (the values CONFIGURE accepts).

Electrode volts: ``counts * vref_uv * 1e-6 / 2**(adc_bits-1) / (front_end_gain * pga_gain)``.
"""

from __future__ import annotations

import enum
import struct
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from ...errors import ProtocolError
from ..bridge.codec import BridgeProtocol, pack, unpack

__all__ = ["EMGLayout", "EMGConfigure", "EMGPacket", "EMGStatus", "EMGProtocol", "MESSAGE_SET_VERSION",
           "MAX_SAMPLE_VALUES", "packets_to_counts"]

#: version of this message set (bumped when a payload changes; shown in ``NAME``)
MESSAGE_SET_VERSION = 1
#: i16 sample values that fit one EMG_SAMPLES payload beside its 10-byte header
MAX_SAMPLE_VALUES = (255 - 10) // 2
#: fastest and slowest sample timer the message set allows, us (4 kHz .. 1 kHz)
SAMPLE_PERIOD_US_RANGE = (250, 1000)
_HEADER = struct.Struct("<IIBB")


class EMGStatus(enum.IntFlag):
    """EMG_SAMPLES status bits."""

    CLIPPED = 0x01  # an ADC conversion in the packet hit a rail
    LEAD_OFF = 0x02  # the front end's lead-off detector fired


@dataclass(frozen=True)
class EMGLayout:
    """What an EMG bridge reports about its hardware in HELLO.

    :ivar channels: differential channels, 1..16.
    :ivar adc_bits: ADC resolution, 2..16 bits (samples travel as i16).
    :ivar vref_uv: ADC full scale: count ``2**(adc_bits-1)`` is ``vref_uv``, uV.
    :ivar front_end_gain_x100: fixed pre-amplifier gain times 100.
    :ivar min_sample_period_us: fastest sample timer the bridge runs, us (>= 250).
    :ivar max_samples_per_packet: longest packet it sends, samples per channel.
    :ivar pga_gains: gains of the programmable stage CONFIGURE accepts (1 when fixed).
    """

    channels: int = 1
    adc_bits: int = 16
    vref_uv: int = 2_500_000
    front_end_gain_x100: int = 30_000
    min_sample_period_us: int = 250
    max_samples_per_packet: int = 64
    pga_gains: tuple[int, ...] = (1, 2, 4, 8)

    @property
    def front_end_gain(self) -> float:
        return self.front_end_gain_x100 / 100.0

    def volts_per_count(self, pga_gain: int) -> float:
        """Electrode volts of one ADC count at ``pga_gain``."""
        return self.vref_uv * 1e-6 / (1 << (self.adc_bits - 1)) / (self.front_end_gain * pga_gain)

    @property
    def count_range(self) -> tuple[int, int]:
        """Lowest and highest count the ADC produces (the rails)."""
        half = 1 << (self.adc_bits - 1)
        return -half, half - 1


@dataclass(frozen=True)
class EMGConfigure:
    """CONFIGURE: :ivar sample_period_us: sample timer, us. :ivar samples_per_packet:
    samples per channel per EMG_SAMPLES. :ivar pga_gain: programmable gain."""

    sample_period_us: int
    samples_per_packet: int
    pga_gain: int = 1

    @property
    def packet_period_us(self) -> int:
        return self.sample_period_us * self.samples_per_packet


@dataclass(frozen=True, eq=False)
class EMGPacket:
    """One EMG_SAMPLES frame. :ivar tick: bridge tick of the first sample.
    :ivar first_sample: index of the first sample since START_STREAM (u32, wraps).
    :ivar status: :class:`EMGStatus` flags. :ivar counts: (n, channels) ADC counts."""

    tick: int
    first_sample: int
    status: int
    counts: NDArray[np.int16]


class EMGProtocol(BridgeProtocol):
    """Frame types and payloads of the EMG bridge (message set version 1)."""

    NAME: ClassVar[str] = f"handctl-emg/{MESSAGE_SET_VERSION}"
    DEVICE_KIND: ClassVar[int] = 3
    EMG_SAMPLES: ClassVar[int] = 0x30
    CONFIGURE: ClassVar[int] = 0x31

    # -- HELLO layout ----------------------------------------------------------------------
    def encode_layout(self, layout: EMGLayout) -> bytes:
        return pack("<BBIHHBB", layout.channels, layout.adc_bits, layout.vref_uv, layout.front_end_gain_x100,
                    layout.min_sample_period_us, layout.max_samples_per_packet, len(layout.pga_gains),
                    what="EMG layout") + pack(f"<{len(layout.pga_gains)}B", *layout.pga_gains, what="EMG layout")

    def decode_layout(self, data: bytes) -> EMGLayout:
        """:raises ProtocolError: for a malformed or impossible layout."""
        if len(data) < 12:
            raise ProtocolError(f"EMG HELLO layout must be at least 12 bytes, got {len(data)}")
        ch, bits, vref, fe, min_period, max_spp, n_gains = struct.unpack("<BBIHHBB", data[:12])
        if len(data) != 12 + n_gains:
            raise ProtocolError(f"EMG layout with {n_gains} PGA gains must be {12 + n_gains} bytes, got {len(data)}")
        gains = tuple(data[12:])
        if not (1 <= ch <= 16 and 2 <= bits <= 16 and vref and fe and n_gains and all(gains)
                and SAMPLE_PERIOD_US_RANGE[0] <= min_period <= SAMPLE_PERIOD_US_RANGE[1] and max_spp):
            raise ProtocolError(f"EMG layout has an impossible value: {ch} channels, {bits}-bit ADC, vref {vref} uV, "
                                f"front-end gain x100 {fe}, fastest period {min_period} us, {max_spp} samples/packet, "
                                f"PGA gains {gains}")
        return EMGLayout(ch, bits, vref, fe, min_period, max_spp, gains)

    # -- CONFIGURE -------------------------------------------------------------------------
    def encode_configure(self, cfg: EMGConfigure) -> bytes:
        return pack("<HBB", cfg.sample_period_us, cfg.samples_per_packet, cfg.pga_gain, what="CONFIGURE")

    def decode_configure(self, payload: bytes) -> EMGConfigure:
        period, spp, gain = unpack("<HBB", payload, "CONFIGURE")
        return EMGConfigure(int(period), int(spp), int(gain))

    # -- EMG_SAMPLES -----------------------------------------------------------------------
    def encode_samples(self, tick: int, first_sample: int, status: int, counts: NDArray[np.integer]) -> bytes:
        """``counts``: (n, channels) ADC counts (i16 range)."""
        c = np.asarray(counts)
        if c.ndim != 2 or c.size > MAX_SAMPLE_VALUES:
            raise ProtocolError(f"EMG_SAMPLES counts must be (n, channels) with at most {MAX_SAMPLE_VALUES} values, "
                                f"got shape {c.shape}")
        if c.size and (int(c.min()) < -32768 or int(c.max()) > 32767):
            raise ProtocolError("EMG_SAMPLES counts must fit i16")
        return pack("<IIBB", tick, first_sample & 0xFFFFFFFF, status, c.shape[0], what="EMG_SAMPLES") + c.astype("<i2").tobytes()

    def decode_samples(self, payload: bytes, layout: EMGLayout) -> EMGPacket:
        """:raises ProtocolError: for a payload that does not fit ``layout``."""
        if len(payload) < _HEADER.size:
            raise ProtocolError(f"EMG_SAMPLES payload must be at least {_HEADER.size} bytes, got {len(payload)}")
        tick, first, status, n = _HEADER.unpack_from(payload)
        size = _HEADER.size + 2 * n * layout.channels
        if n == 0 or len(payload) != size:
            raise ProtocolError(f"EMG_SAMPLES with {n} samples x {layout.channels} channels must be {size} bytes "
                                f"(n >= 1), got {len(payload)}")
        if status & ~int(EMGStatus.CLIPPED | EMGStatus.LEAD_OFF):
            raise ProtocolError(f"EMG_SAMPLES status 0x{status:02X} sets reserved bits")
        counts = np.frombuffer(payload, "<i2", offset=_HEADER.size).reshape(n, layout.channels)
        lo, hi = layout.count_range
        if layout.adc_bits < 16 and counts.size and (int(counts.min()) < lo or int(counts.max()) > hi):
            raise ProtocolError(f"EMG_SAMPLES count outside the {layout.adc_bits}-bit ADC range [{lo}, {hi}]")
        return EMGPacket(int(tick), int(first), int(status), counts)


def packets_to_counts(payloads: list[bytes], channels: int) -> tuple[NDArray[np.int64], NDArray[np.int16]]:
    """Decode many well-formed EMG_SAMPLES payloads of one layout at once (vectorised).

    Every payload must already have passed :meth:`EMGProtocol.decode_samples`' checks or
    come from the same bridge configuration (equal length).

    :returns: ``(headers, counts)``: (packets, 4) int64 of tick, first_sample, status, n;
        (packets, n, channels) int16 counts.
    :raises ProtocolError: when the payloads differ in length.
    """
    if not payloads:
        return np.zeros((0, 4), np.int64), np.zeros((0, 0, channels), np.int16)
    size = len(payloads[0])
    if any(len(p) != size for p in payloads):
        raise ProtocolError("packets_to_counts needs payloads of one length")
    raw = np.frombuffer(b"".join(payloads), np.uint8).reshape(len(payloads), size)
    head = np.empty((len(payloads), 4), np.int64)
    head[:, 0] = raw[:, 0:4].copy().view("<u4")[:, 0]
    head[:, 1] = raw[:, 4:8].copy().view("<u4")[:, 0]
    head[:, 2] = raw[:, 8]
    head[:, 3] = raw[:, 9]
    n = (size - _HEADER.size) // (2 * channels)
    counts = raw[:, _HEADER.size:].copy().view("<i2").reshape(len(payloads), n, channels)
    return head, counts
