"""Gain calibration: each band's power at the subject's comfortable maximum.

Seed 002 sets the gains "after a short calibration procedure, as described in [3], to
establish the subject's comfort level maintaining a large enough voluntary muscle
contraction to move the cursor to any part of the screen". Here: the subject holds a
comfortable contraction aimed at band 1, then one aimed at band 2; each band's gain is
the mean power that band reaches during its own hold (after the chain's notches and
band-pass, over the hold's settled part). Dividing by it maps the comfortable maximum to
1, so Equation 1 reaches 1.75 on its own axis and the screen is covered without strain.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ConfigError
from .dsp import BandGains, BandPowerChain, ChainConfig

__all__ = ["calibrate_gains", "hold_power_v2"]


def hold_power_v2(samples_v: ArrayLike, config: ChainConfig, *, settle_s: float = 1.0) -> np.ndarray:
    """Mean band powers (2,) V^2 of one hold, skipping its first ``settle_s`` (the filters'
    start-up and the subject's ramp).

    :raises ConfigError: when the hold is not longer than ``settle_s`` plus one update.
    """
    x = np.asarray(samples_v, dtype=np.float64)
    chain = BandPowerChain(config)
    out = chain.process(x)
    t_end = out.end_sample / config.sample_rate_hz
    keep = t_end - 1.0 / config.update_hz >= settle_s
    if not keep.any():
        raise ConfigError(f"a calibration hold must last more than {settle_s + 1 / config.update_hz:g} s, "
                          f"got {x.shape[0] / config.sample_rate_hz:g} s")
    return np.asarray(out.powers_v2[keep].mean(axis=0))


def calibrate_gains(band1_hold_v: ArrayLike, band2_hold_v: ArrayLike, config: ChainConfig | None = None, *,
                    settle_s: float = 1.0, margin: float = 1.0) -> BandGains:
    """Gains from two comfortable-maximum holds (samples in V, one site).

    :param margin: divides the measured power; above 1 the comfortable maximum lands
        beyond 1 on its axis (less effort to reach far targets).
    :raises ConfigError: when a hold is too short or a band shows no power at all.
    """
    c = config or ChainConfig()
    p1 = hold_power_v2(band1_hold_v, c, settle_s=settle_s)[0]
    p2 = hold_power_v2(band2_hold_v, c, settle_s=settle_s)[1]
    if not (p1 > 0 and p2 > 0):
        raise ConfigError(f"calibration measured no band power ({p1:g}, {p2:g} V^2): is the electrode on?")
    return BandGains(float(p1 / margin), float(p2 / margin))
