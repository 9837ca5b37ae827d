"""Emulated EMG bridge firmware, and ``sim://emgbridge`` (the real ``emg+serial`` driver on it).

The firmware runs :mod:`handctl.sim.bridge`'s common core: it samples every channel on a
timer of ``sample_period_us``, converts the electrode voltage through the front end
(fixed gain x PGA gain) with a signed ``adc_bits`` ADC clipped at its rails (setting the
packet's CLIPPED flag), and sends a packet every ``samples_per_packet`` samples. Its
signal comes from a *signal source*, ``n -> (n, channels) V`` taken strictly in order: by
default the band-power subject of ``sim://emg`` (:class:`~handctl.sim.fakes.emg.BandPowerSubject`),
published as ``world.extensions["emg_band_subject"]`` so a simulated user can steer it.

Faults: the port's :class:`~handctl.sim.bridge.serial_port.WireFaults` (dropped,
corrupt, duplicated bytes), ``port.firmware.stall()``, ``port.unplug()`` / ``replug()``,
and the subject's own electrode-off and saturation (``subject.set_fault``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from ...clock import Clock
from ...drivers.bridge.codec import AckStatus
from ...drivers.bridge.framing import Frame
from ...drivers.emg.codec import MAX_SAMPLE_VALUES, SAMPLE_PERIOD_US_RANGE, EMGLayout, EMGProtocol, EMGStatus
from ...drivers.emg.driver import EMGSerial
from ...registry import BackendURL, config_from_url, url_form_of
from ..bridge.firmware import BridgeFirmware
from ..bridge.serial_port import EmulatedSerial, WireFaults
from ..fakes.base import SimConfig
from ..fakes.emg import BandPowerSubject
from ..world import SimWorld

__all__ = ["EMGBridgeFirmware", "SignalSource", "make_emg_port", "SimEMGBridge", "SimEMGBridgeConfig"]

#: n -> (n, channels) electrode volts, the next n samples in order
SignalSource = Callable[[int], NDArray[np.float64]]


class EMGBridgeFirmware(BridgeFirmware):
    """The EMG bridge: a front end, an ADC and a sample timer.

    :param source: the electrode signal. :param layout: what HELLO reports (channels,
        ADC, gains, limits). :param sample_rate_hz: rate of ``source`` the firmware assumes
        at boot (the host's CONFIGURE sets the real one).
    """

    def __init__(self, source: SignalSource, *, layout: EMGLayout | None = None, protocol: EMGProtocol | None = None,
                 **kwargs: Any) -> None:
        self.emg_protocol = protocol or EMGProtocol()
        kwargs.setdefault("min_period_us", SAMPLE_PERIOD_US_RANGE[0])
        super().__init__(self.emg_protocol, **kwargs)
        self.source = source
        self.layout = layout or EMGLayout()
        self._on_boot(0.0)

    def _on_boot(self, now: float) -> None:
        self.sample_period_us, self.samples_per_packet, self.pga_gain = 500, 16, 1
        self.next_sample = 0

    def _layout(self) -> bytes:
        return self.emg_protocol.encode_layout(self.layout)

    def _stream_type(self) -> int:
        return self.emg_protocol.EMG_SAMPLES

    def _handle(self, frame: Frame, now: float) -> None:
        p = self.emg_protocol
        if frame.type == p.START_STREAM:
            try:
                period = p.decode_start_stream(frame.payload)
            except ValueError:
                self._ack(frame, AckStatus.BAD_PAYLOAD)
                return
            if period != self.sample_period_us * self.samples_per_packet:
                self._ack(frame, AckStatus.OUT_OF_RANGE)
                return
            self.next_sample = 0
        super()._handle(frame, now)

    def _command(self, frame: Frame, now: float) -> tuple[AckStatus, int]:
        p = self.emg_protocol
        if frame.type != p.CONFIGURE:
            return AckStatus.UNKNOWN_COMMAND, 0
        cfg = p.decode_configure(frame.payload)
        lay = self.layout
        if not (max(SAMPLE_PERIOD_US_RANGE[0], lay.min_sample_period_us) <= cfg.sample_period_us <= SAMPLE_PERIOD_US_RANGE[1]
                and 1 <= cfg.samples_per_packet <= lay.max_samples_per_packet
                and cfg.samples_per_packet * lay.channels <= MAX_SAMPLE_VALUES and cfg.pga_gain in lay.pga_gains):
            return AckStatus.OUT_OF_RANGE, 0
        self.sample_period_us, self.samples_per_packet, self.pga_gain = (cfg.sample_period_us, cfg.samples_per_packet,
                                                                         cfg.pga_gain)
        # a new configuration stops the stream; the host starts it again
        self._period_s, self._next_t = None, math.inf
        return AckStatus.OK, cfg.sample_period_us

    def counts_of(self, volts: NDArray[np.float64]) -> NDArray[np.int64]:
        """ADC counts of electrode ``volts`` (front end, PGA, rounding, rails)."""
        lay = self.layout
        lo, hi = lay.count_range
        return np.clip(np.rint(volts / lay.volts_per_count(self.pga_gain)), lo, hi).astype(np.int64)

    def _sample(self, t: float) -> bytes:
        n = self.samples_per_packet
        volts = np.asarray(self.source(n), dtype=np.float64).reshape(n, self.layout.channels)
        counts = self.counts_of(volts)
        lo, hi = self.layout.count_range
        status = int(EMGStatus.CLIPPED) if bool(np.any((counts <= lo) | (counts >= hi))) else 0
        first_t = t - (n - 1) * self.sample_period_us * 1e-6
        payload = self.emg_protocol.encode_samples(self.tick(first_t), self.next_sample, status, counts)
        self.next_sample = (self.next_sample + n) % (1 << 32)
        return payload


def make_emg_port(world: SimWorld, *, channels: int = 1, source: SignalSource | None = None,
                  faults: WireFaults | None = None, seed: int = 0, sample_rate_hz: float = 2000.0, mains_hz: float = 60.0,
                  layout: EMGLayout | None = None, rx_buffer_bytes: int = 1 << 16, **firmware_options: Any) -> EmulatedSerial:
    """An emulated port with an EMG bridge behind it, on ``world``'s clock.

    The signal is, in order: ``source``; ``world.extensions["emg_signal_source"]``; a new
    :class:`BandPowerSubject` (at ``sample_rate_hz``, published as
    ``world.extensions["emg_band_subject"]``).
    """
    src = source if source is not None else world.extensions.get("emg_signal_source")
    if src is None:
        key = int(world.rng(f"emgbridge/{seed}/subject").integers(2**63))
        # no clipping in the subject: the bridge's ADC clips at its own rails
        subject = BandPowerSubject(key, sample_rate_hz, channels=channels, mains_hz=mains_hz, range_v=math.inf)
        world.extensions["emg_band_subject"] = subject
        src = subject.generate
    firmware = EMGBridgeFirmware(src, layout=layout or EMGLayout(channels=channels), serial_number=f"EMG{seed:05d}",
                                 **firmware_options)
    return EmulatedSerial(firmware, world.clock, faults=faults, seed=seed, rx_buffer_bytes=rx_buffer_bytes,
                          name=f"emulated-emgbridge-{seed}")


class SimEMGBridgeConfig(SimConfig):
    channels: int = Field(1, ge=1, le=16)
    sample_rate_hz: float = Field(2000.0, ge=1000, le=4000)
    samples_per_packet: int = Field(16, ge=1, le=64)
    pga_gain: int = Field(1, ge=1)
    mains_hz: float = Field(60.0, description="the subject's mains hum, 50 or 60 Hz")
    corrupt_p: float = Field(0.0, ge=0, le=1, description="per-frame probability of a replaced byte")
    drop_p: float = Field(0.0, ge=0, le=1, description="per-frame probability of a dropped byte")
    duplicate_p: float = Field(0.0, ge=0, le=1, description="per-frame probability of a repeated frame")


class SimEMGBridge:
    """``sim://emgbridge``: the real :class:`~handctl.drivers.emg.driver.EMGSerial` driver on
    an emulated bridge (``driver.link``'s port has ``.firmware``) behind an :class:`EmulatedSerial`."""

    interface: ClassVar[str] = "EMGChannel"
    url_form: ClassVar[str] = url_form_of("sim://emgbridge")
    description: ClassVar[str] = "real emg+serial driver on an emulated bridge"

    @classmethod
    def from_url(cls, url: BackendURL, *, world: SimWorld | None = None, clock: Clock | None = None,
                 source: SignalSource | None = None, **kwargs: Any) -> EMGSerial:
        c = config_from_url(SimEMGBridgeConfig, url, cls.url_form)
        if world is None:
            world = SimWorld(seed=c.seed, clock=clock)
        faults = WireFaults(corrupt_p=c.corrupt_p, drop_p=c.drop_p, duplicate_p=c.duplicate_p)
        port = make_emg_port(world, channels=c.channels, source=source, faults=faults, seed=c.seed,
                             sample_rate_hz=c.sample_rate_hz, mains_hz=c.mains_hz)
        return EMGSerial(port=port, clock=world.clock, backend="sim://emgbridge", channels=c.channels,
                         sample_rate_hz=c.sample_rate_hz, samples_per_packet=c.samples_per_packet, pga_gain=c.pga_gain,
                         **kwargs)
