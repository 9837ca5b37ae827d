"""``sim://fsr``: fake force-myography bands driven by the world's subject.

Two bands as in the SEM Glove study: SBe (8 sensors near the elbow) and SBw (4 near the
wrist). Muscle activation presses each sensor with its own weight on top of the strap's
pre-load; an FSR-402-like power law turns force into resistance, and the non-inverting
amplifier gives ``Vout = (1 + Rref / Rfsr) * Vin`` (Rref = 100 kOhm), saturating at the
ADC's full scale (:mod:`handctl.sim.fsr_physics`). The serial-port emulator of the real bands is a separate, fuller model.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from pydantic import Field

from ..clock import Clock
from ..errors import CommandRangeError
from ..types import DeviceInfo, FSRFrame
from .base import SampledSensor, SimBackend, SimConfig, counter_rng
from .fsr_physics import Amplifier, fsr402_resistance_ohm
from .world import SimWorld

__all__ = ["SimFSRBand", "SimFSRConfig"]

_AMP = Amplifier()
ADC_FULL_SCALE_V = _AMP.full_scale_v


class SimFSRConfig(SimConfig):
    sample_rate_hz: float = Field(1000.0, gt=0, le=10000)
    elbow_sensors: int = Field(8, ge=1, le=32, description="sensors on band SBe")
    wrist_sensors: int = Field(4, ge=1, le=32, description="sensors on band SBw")
    excitation_v: float = Field(0.1, gt=0, le=ADC_FULL_SCALE_V, description="initial Vin of both bands, V")


class SimFSRBand(SimBackend, SampledSensor[FSRFrame]):
    """Fake SBe + SBw bands; ``set_excitation("SBe", volts)`` sets a band's Vin."""

    interface: ClassVar[str] = "FSRBand"
    url_form: ClassVar[str] = "sim://fsr?sample_rate_hz=1000&seed=0"
    description: ClassVar[str] = "fake FSR bands"
    Config = SimFSRConfig

    def __init__(self, config: SimFSRConfig | None = None, *, world: SimWorld | None = None,
                 clock: Clock | None = None, **options: Any) -> None:
        self.config = config if config is not None else SimFSRConfig(**options)
        self.world = self._world(self.config, world, clock)
        super().__init__(clock=self.world.clock)
        c = self.config
        names = tuple(f"SBe{i}" for i in range(c.elbow_sensors)) + tuple(f"SBw{i}" for i in range(c.wrist_sensors))
        self._band_of = np.array([0] * c.elbow_sensors + [1] * c.wrist_sensors)
        self._info = DeviceInfo(
            interface="FSRBand", backend="sim://fsr", model="simulated FSR-402 bands",
            channels=names, units="V", sample_rate_hz=c.sample_rate_hz,
            limits={"excitation_v": (0.0, ADC_FULL_SCALE_V), "voltage_v": (0.0, ADC_FULL_SCALE_V)},
            extra={"bands": ("SBe", "SBw"), "band_of_channel": tuple(int(b) for b in self._band_of),
                   "r_ref_ohm": _AMP.r_ref_ohm},
        )
        self.period_s = 1.0 / c.sample_rate_hz
        rng = self.world.rng(f"sim://fsr/{c.seed}")
        self._key = int(rng.integers(2**63))
        n = len(names)
        self._preload_n = rng.uniform(0.5, 1.5, n)
        self._gain_n = rng.uniform(2.0, 8.0, n)
        self._vin = np.array([c.excitation_v, c.excitation_v])

    def set_excitation(self, band: str, volts: float) -> None:
        self._require_open()
        bands = self._info.extra["bands"]
        if band not in bands:
            raise CommandRangeError(f"unknown band {band!r}; bands are {list(bands)}")
        lo, hi = self._info.limit("excitation_v")
        if not (lo <= float(volts) <= hi):
            raise CommandRangeError(f"excitation {volts!r} V is outside [{lo}, {hi}] V")
        self._vin[bands.index(band)] = float(volts)

    def _frame(self, k: int, t: float) -> FSRFrame:
        act = float(self.world.subject.activation(t)[0])
        rng = counter_rng(self._key, k)
        force = np.maximum(self._preload_n + self._gain_n * act + rng.normal(0.0, 0.02, self._preload_n.size), 0.0)
        vin = self._vin[self._band_of]
        vout = _AMP.volts(_AMP.counts(_AMP.vout(fsr402_resistance_ohm(force), vin)))
        return FSRFrame(timestamp=t, voltage_v=vout, excitation_v=vin)
