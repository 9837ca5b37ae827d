"""Motor-current model of one Robo-Limb digit (the four patterns of thesis figure 3.7).

* at rest: exactly zero;
* moving freely: a short inrush spike that decays into a low but non-zero running current,
  with a small ripple (the "oscillations" of figure 3.7b);
* blocked after moving (an obstacle or an end stop): a steep rise to a high level held for
  as long as the motor keeps pushing (figure 3.7c);
* blocked from the start: the same high level with a larger ripple (figure 3.7d).

Levels are amperes; the 12-bit A/D saturates at 4095 / 21825 = 0.1876 A. The numbers are
chosen to reproduce the shapes and ordering the thesis describes (inrush peak below the
blocked level, running current well above zero), not measured on a hand.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...types import DigitMotion, DigitStatus
from ..digits import DigitKinematics

__all__ = ["CurrentModel"]


@dataclass(frozen=True)
class CurrentModel:
    """Parameters of the current patterns (A, s, Hz)."""

    running_a: float = 0.030
    inrush_a: float = 0.055
    inrush_tau_s: float = 0.04
    ripple_a: float = 0.005
    ripple_hz: float = 11.0
    blocked_a: float = 0.150
    rise_tau_s: float = 0.012
    blocked_ripple_a: float = 0.012
    noise_a: float = 0.003
    #: the firmware cuts the drive after this long in a stall (status stays 3/4); ``inf``: never
    stall_cutoff_s: float = 1.0

    def mean_current(self, kin: DigitKinematics, t: float) -> float:
        """Noise-free current of ``kin`` at time ``t`` (s), A."""
        if kin.motion == DigitMotion.STOP or kin.status == DigitStatus.STOPPED:
            return 0.0
        stalled = kin.status in (DigitStatus.STALLED_CLOSED, DigitStatus.STALLED_OPEN)
        if stalled and kin.stalled_since_s is not None and t - kin.stalled_since_s > self.stall_cutoff_s:
            return 0.0
        since = max(0.0, t - kin.motion_start_s)
        free = self.running_a + self.inrush_a * math.exp(-since / self.inrush_tau_s)
        free += self.ripple_a * math.sin(2 * math.pi * self.ripple_hz * since)
        contact = kin.contact_s if kin.contact_s is not None else (kin.stalled_since_s if stalled else None)
        if contact is None or t < contact:
            return max(free, 0.004)
        if contact <= kin.motion_start_s + 1e-9:
            # blocked before it could move: high level, large ripple (figure 3.7d)
            return self.blocked_a + self.blocked_ripple_a * math.sin(2 * math.pi * self.ripple_hz * since)
        rise = 1.0 - math.exp(-(t - contact) / self.rise_tau_s)
        return free + (self.blocked_a - free) * rise
