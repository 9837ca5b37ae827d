"""Emulated FSR band bridge firmware, and ``sim://fsrband`` (the real driver on it).

The firmware samples every sensor at the streaming period: the force on each FSR comes
from a pluggable *force source* (``t -> (n_sensors,) N``; the forearm simulator plugs in
here), the FSR-402 curve gives its resistance, the band's amplifier gives
``Vout = (1 + Rref / Rfsr) * Vin`` clipped at the rail, and the 12-bit ADC quantises it
(:mod:`handctl.sim.fsr_physics`), so a band saturates at the force and Vin it would on
the bench. Vin comes from a DAC with its own resolution; SET_EXCITATION is refused
outside the DAC's range.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import Field

from ...clock import Clock
from ...drivers.bridge.codec import AckStatus
from ...drivers.bridge.framing import Frame
from ...drivers.fsrband.codec import FSRBandLayout, FSRBandProtocol
from ...drivers.fsrband.driver import FSRBandSerial
from ...errors import ConfigError
from ...registry import BackendURL, config_from_url, url_form_of
from ..bridge.firmware import BridgeFirmware
from ..bridge.serial_port import EmulatedSerial, WireFaults
from ..fakes.base import SimConfig, counter_rng
from ..fsr_physics import FSR402, Amplifier
from ..world import SimWorld

__all__ = ["FSRBandFirmware", "SubjectForceSource", "ForceSource", "SimFSRBandBridge", "SimFSRBandBridgeConfig",
           "make_fsrband_port"]

#: t (s) -> force on every sensor (N), in band order (SBe sensors, then SBw sensors)
ForceSource = Callable[[float], ArrayLike]


class SubjectForceSource:
    """Default force source: each sensor's strap pre-load plus a seeded share of the world
    subject's muscle activation, with a little per-sample noise.

    :param world: supplies the subject and the random streams. :param n_sensors: sensors.
    :param name: random stream name.
    """

    def __init__(self, world: SimWorld, n_sensors: int, name: str = "fsrband") -> None:
        rng = world.rng(f"{name}/forces")
        self.world = world
        self.preload_n = rng.uniform(0.5, 1.5, n_sensors)
        self.gain_n = rng.uniform(2.0, 8.0, n_sensors)
        self._key = int(rng.integers(2**63))

    def __call__(self, t: float) -> NDArray[np.float64]:
        act = float(self.world.subject.activation(t)[0])
        noise = counter_rng(self._key, round(t * 1e6)).normal(0.0, 0.02, self.preload_n.size)
        return np.asarray(np.maximum(self.preload_n + self.gain_n * act + noise, 0.0))


class FSRBandFirmware(BridgeFirmware):
    """The FSR band bridge: bands of FSR-402 in amplifiers, a Vin DAC per band, an ADC.

    :param force_source: forces per sensor at time t, N.
    :param sensors: sensors per band (SBe, SBw).
    :param amplifier: Rref, rail and ADC resolution. :param fsr: the sensors' curve.
    :param dac_bits: Vin DAC resolution. :param dac_full_scale_v: highest Vin, V.
    :param vin_v: Vin of every band after boot, V.
    """

    def __init__(self, force_source: ForceSource, *, sensors: tuple[int, ...] = (8, 4), amplifier: Amplifier | None = None,
                 fsr: FSR402 | None = None, dac_bits: int = 12, dac_full_scale_v: float = 5.0, vin_v: float = 0.0,
                 protocol: FSRBandProtocol | None = None, **kwargs: Any) -> None:
        self.fsr_protocol = protocol or FSRBandProtocol()
        super().__init__(self.fsr_protocol, **kwargs)
        self.force_source = force_source
        self.sensors = tuple(sensors)
        self.amp = amplifier or Amplifier()
        self.fsr = fsr or FSR402()
        self.dac_bits, self.dac_full_scale_v = dac_bits, dac_full_scale_v
        self.boot_vin_v = vin_v
        self._band_of = np.repeat(np.arange(len(self.sensors)), self.sensors)
        self.vin_v = np.full(len(self.sensors), vin_v)

    @property
    def layout(self) -> FSRBandLayout:
        return FSRBandLayout(self.sensors, self.amp.bits, round(self.amp.full_scale_v * 1000), self.dac_bits,
                             round(self.dac_full_scale_v * 1000), round(self.amp.r_ref_ohm))

    def _on_boot(self, now: float) -> None:
        self.vin_v = np.full(len(self.sensors), self._dac(self.boot_vin_v))

    def _dac(self, volts: float) -> float:
        levels = (1 << self.dac_bits) - 1
        return round(volts / self.dac_full_scale_v * levels) * self.dac_full_scale_v / levels

    def _layout(self) -> bytes:
        return self.fsr_protocol.encode_layout(self.layout)

    def _stream_type(self) -> int:
        return self.fsr_protocol.SAMPLES

    def counts_at(self, t: float) -> NDArray[np.int64]:
        """ADC counts of every sensor at time ``t`` with the current Vin."""
        force = np.asarray(self.force_source(t), dtype=np.float64)
        if force.shape != self._band_of.shape:
            raise ConfigError(f"force source returned shape {force.shape}, expected ({self._band_of.size},)")
        vout = self.amp.vout(self.fsr.resistance_ohm(force), self.vin_v[self._band_of])
        return self.amp.counts(vout)

    def _sample(self, t: float) -> bytes:
        vin_mv = np.rint(self.vin_v * 1000).astype(np.int64)
        return self.fsr_protocol.encode_samples(self.tick(t), vin_mv, self.counts_at(t))

    def _command(self, frame: Frame, now: float) -> tuple[AckStatus, int]:
        if frame.type != self.fsr_protocol.SET_EXCITATION:
            return AckStatus.UNKNOWN_COMMAND, 0
        band, mv = self.fsr_protocol.decode_set_excitation(frame.payload)
        if band >= len(self.sensors) or mv > round(self.dac_full_scale_v * 1000):
            return AckStatus.OUT_OF_RANGE, 0
        self.vin_v[band] = self._dac(mv / 1000)
        return AckStatus.OK, round(self.vin_v[band] * 1000)


def make_fsrband_port(world: SimWorld, *, sensors: tuple[int, ...] = (8, 4), force_source: ForceSource | None = None,
                      faults: WireFaults | None = None, seed: int = 0, rx_buffer_bytes: int = 1 << 16,
                      **firmware_options: Any) -> EmulatedSerial:
    """An emulated port with an FSR band bridge behind it, on ``world``'s clock.

    The force source is, in order: ``force_source``; ``world.extensions["fsr_force_source"]``
    (where a forearm model registers itself); a :class:`SubjectForceSource`.
    """
    source = force_source if force_source is not None else world.extensions.get("fsr_force_source")
    if source is None:
        source = SubjectForceSource(world, int(sum(sensors)), f"fsrband/{seed}")
    firmware = FSRBandFirmware(source, sensors=sensors, serial_number=f"FSR{seed:05d}", **firmware_options)
    return EmulatedSerial(firmware, world.clock, faults=faults, seed=seed, rx_buffer_bytes=rx_buffer_bytes,
                          name=f"emulated-fsrband-{seed}")


class SimFSRBandBridgeConfig(SimConfig):
    sample_rate_hz: float = Field(1000.0, gt=0, le=2000)
    elbow_sensors: int = Field(8, ge=1, le=32)
    wrist_sensors: int = Field(4, ge=1, le=32)
    excitation_v: float = Field(0.1, ge=0, le=5.0)
    corrupt_p: float = Field(0.0, ge=0, le=1, description="per-frame probability of a replaced byte")
    drop_p: float = Field(0.0, ge=0, le=1, description="per-frame probability of a dropped byte")
    block_samples: int = Field(1, ge=1, le=10000, description="the driver's block_samples: read() waits for this many")


class SimFSRBandBridge:
    """``sim://fsrband``: the real :class:`~handctl.drivers.fsrband.driver.FSRBandSerial` driver
    on an emulated bridge (``port.firmware``) behind an :class:`EmulatedSerial`."""

    interface: ClassVar[str] = "FSRBand"
    url_form: ClassVar[str] = url_form_of("sim://fsrband")
    description: ClassVar[str] = "real FSR band driver on an emulated serial bridge"

    @classmethod
    def from_url(cls, url: BackendURL, *, world: SimWorld | None = None, clock: Clock | None = None,
                 force_source: ForceSource | None = None, **kwargs: Any) -> FSRBandSerial:
        c = config_from_url(SimFSRBandBridgeConfig, url, cls.url_form)
        if world is None:
            world = SimWorld(seed=c.seed, clock=clock)
        faults = WireFaults(corrupt_p=c.corrupt_p, drop_p=c.drop_p)
        port = make_fsrband_port(world, sensors=(c.elbow_sensors, c.wrist_sensors), force_source=force_source,
                                 faults=faults, seed=c.seed)
        return FSRBandSerial(port=port, clock=world.clock, backend="sim://fsrband", sample_rate_hz=c.sample_rate_hz,
                             elbow_sensors=c.elbow_sensors, wrist_sensors=c.wrist_sensors, excitation_v=c.excitation_v,
                             block_samples=c.block_samples, **kwargs)
