"""Force-sensing-resistor physics shared by the FSR fakes and the band emulator.

* FSR-402 (Interlink): open circuit below its ~0.2 N actuation force; above it the
  conductance rises almost linearly with force, so ``R ~ R_1N / F**alpha`` (about 10 kOhm
  at 1 N and 1 kOhm at 10 N on the datasheet's typical curve; the part is rated 0.1-10 N).
* The bands' non-inverting amplifier (SEM Glove paper, Eq. 1):
  ``Vout = (1 + Rref / Rfsr) * Vin`` with ``Rref = 100 kOhm``; ``Vin`` comes from a DAC,
  which is what calibration adjusts.
* The ADC clips at its full scale and quantises to ``bits``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["FSR402", "Amplifier", "fsr402_resistance_ohm"]


@dataclass(frozen=True)
class FSR402:
    """Force-to-resistance curve of an FSR-402.

    :ivar r_at_1n_ohm: resistance at 1 N, Ohm.
    :ivar alpha: power-law exponent of ``R = r_at_1n / F**alpha``.
    :ivar actuation_n: force below which the sensor is open, N.
    :ivar r_open_ohm: resistance of the unloaded sensor, Ohm (datasheet: > 10 MOhm).
    """

    r_at_1n_ohm: float = 10e3
    alpha: float = 1.0
    actuation_n: float = 0.2
    r_open_ohm: float = 10e6

    def resistance_ohm(self, force_n: ArrayLike) -> NDArray[np.float64]:
        f = np.asarray(force_n, dtype=np.float64)
        loaded = self.r_at_1n_ohm / np.maximum(f, 1e-12) ** self.alpha
        return np.where(f >= self.actuation_n, np.minimum(loaded, self.r_open_ohm), self.r_open_ohm)


@dataclass(frozen=True)
class Amplifier:
    """Non-inverting FSR amplifier followed by an ADC.

    :ivar r_ref_ohm: reference (feedback) resistor, Ohm.
    :ivar full_scale_v: ADC full scale (and amplifier rail), V.
    :ivar bits: ADC resolution.
    """

    r_ref_ohm: float = 100e3
    full_scale_v: float = 5.0
    bits: int = 12

    @property
    def lsb_v(self) -> float:
        return self.full_scale_v / (2**self.bits - 1)

    def vout(self, r_fsr_ohm: ArrayLike, vin_v: ArrayLike) -> NDArray[np.float64]:
        """Amplifier output before the ADC, V, clipped at the rail."""
        r = np.asarray(r_fsr_ohm, dtype=np.float64)
        return np.minimum((1.0 + self.r_ref_ohm / r) * np.asarray(vin_v, dtype=np.float64), self.full_scale_v)

    def counts(self, volts: ArrayLike) -> NDArray[np.int64]:
        """ADC counts for ``volts`` (0 .. 2**bits - 1)."""
        v = np.clip(np.asarray(volts, dtype=np.float64), 0.0, self.full_scale_v)
        return np.rint(v / self.lsb_v).astype(np.int64)

    def volts(self, counts: ArrayLike) -> NDArray[np.float64]:
        """Volts for ADC ``counts``."""
        return np.asarray(counts, dtype=np.float64) * self.lsb_v


_DEFAULT_FSR = FSR402()


def fsr402_resistance_ohm(force_n: ArrayLike) -> NDArray[np.float64]:
    """Resistance of a typical FSR-402 at ``force_n``, Ohm."""
    return _DEFAULT_FSR.resistance_ohm(force_n)
