"""Grasp assistance by proportional control of MCI force (SEM Glove paper, sections 2.5, 3.5).

Two modes. In **classify** mode the assistant only watches the classifier. When it reports
grasp at window ``i`` the assistant switches to **assist** mode and records the baseline

    LBe = mean(SBe_i, SBe_{i-1})                       (Eq. 12)

with ``SBe`` the net RMS of the elbow band (sum over its sensors, V). From then on, every
window commands

    u = (SBe - LBe) * K                                  (Eq. 11)

as the assistance level of an assist-force :class:`~handctl.interfaces.Hand` (e.g. the SEM
Glove), ``K`` in level per volt. Open hands control back to classification and releases
the assistance (level = the hand's lower limit); rest, close and grasp keep assisting.

Limits are never exceeded and never silently clamped. ``u`` is computed, then checked
against ``hand.info.limits["assist_level"]``:

* ``out_of_range="saturate"`` (default): a ``u`` outside the range is **explicitly**
  saturated to the nearest limit (a negative ``u``, the arm relaxing below the baseline,
  gives no assistance; above the maximum, the maximum); every such step is reported with
  ``saturated=True`` and the requested value, and counted in ``saturated_steps``;
* ``out_of_range="refuse"``: the assistance is released and
  :class:`~handctl.errors.CommandRangeError` is raised, naming ``u`` and the range.

A non-finite ``u`` (a broken sensor) is always refused that way.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from ..errors import CommandRangeError, ConfigError, NotEnabledError, UnsupportedCommandError
from ..interfaces import Hand
from ..types import CommandMode
from .classifier import GRASP, OPEN

__all__ = ["AssistStep", "GraspAssistant"]


@dataclass(frozen=True)
class AssistStep:
    """What one window did.

    :ivar timestamp: s. :ivar mode: ``"classify"`` or ``"assist"`` after this window.
    :ivar sbe_v: net SBe RMS, V. :ivar baseline_v: LBe (``nan`` in classify mode), V.
    :ivar requested: ``u`` before the limit check (``nan`` when nothing was computed).
    :ivar commanded: level sent to the hand (``None``: no assist command this window).
    :ivar saturated: ``requested`` was outside the limits and was saturated.
    """

    timestamp: float
    mode: str
    sbe_v: float
    baseline_v: float
    requested: float
    commanded: float | None
    saturated: bool


class GraspAssistant:
    """Drives ``hand`` from classifier labels and elbow-band RMS rows.

    :param hand: an open, enabled :class:`Hand` with :attr:`CommandMode.ASSIST_FORCE`.
    :raises UnsupportedCommandError: the hand has no assist-force mode.
    :raises NotEnabledError: the hand is not enabled.
    :param elbow_channels: columns of the SBe sensors in the RMS rows.
    :param gain_per_v: K of Eq. 11, assistance level per volt of net SBe RMS (> 0).
    :param out_of_range: ``"saturate"`` or ``"refuse"`` (module docstring).
    """

    def __init__(self, hand: Hand, *, elbow_channels: Sequence[int], gain_per_v: float = 0.1,
                 out_of_range: Literal["saturate", "refuse"] = "saturate") -> None:
        if CommandMode.ASSIST_FORCE not in hand.info.command_modes:
            raise UnsupportedCommandError(f"{hand.info.backend} has no assist-force mode; it supports "
                                          f"{sorted(m.value for m in hand.info.command_modes)}")
        if not hand.is_enabled:
            raise NotEnabledError(f"{hand.info.backend} is not enabled: enable() it before assisting")
        if not (math.isfinite(gain_per_v) and gain_per_v > 0):
            raise ConfigError(f"gain_per_v must be a positive number, got {gain_per_v!r}")
        if out_of_range not in ("saturate", "refuse"):
            raise ConfigError(f"out_of_range must be 'saturate' or 'refuse', got {out_of_range!r}")
        if not elbow_channels:
            raise ConfigError("elbow_channels must name at least one channel")
        self.hand = hand
        self.elbow_channels = list(elbow_channels)
        self.gain_per_v = float(gain_per_v)
        self.out_of_range = out_of_range
        self.low, self.high = hand.info.limit("assist_level")
        self.mode = "classify"
        self.baseline_v = math.nan
        self.saturated_steps = 0
        self._previous_v = math.nan

    def _release(self) -> None:
        self.hand.set_assist_level(self.low)

    def update(self, rms_row: ArrayLike, label: int, timestamp: float) -> AssistStep:
        """Take one window's RMS row and classifier label; command the hand.

        :raises CommandRangeError: ``u`` out of range with ``out_of_range="refuse"``, or not
            finite (the assistance is released first).
        """
        row = np.asarray(rms_row, dtype=np.float64)
        sbe = float(row[self.elbow_channels].sum())
        previous, self._previous_v = self._previous_v, sbe
        if self.mode == "classify":
            if label != GRASP:
                self.hand.heartbeat()
                return AssistStep(timestamp, "classify", sbe, math.nan, math.nan, None, False)
            # Eq. 12; on the very first window there is no predecessor: use this one twice.
            self.baseline_v = 0.5 * (sbe + (previous if math.isfinite(previous) else sbe))
            self.mode = "assist"
        elif label == OPEN:
            self.mode, self.baseline_v = "classify", math.nan
            self._release()
            return AssistStep(timestamp, "classify", sbe, math.nan, math.nan, self.low, False)
        u = (sbe - self.baseline_v) * self.gain_per_v
        if not math.isfinite(u):
            self._release()
            # back to classification, as a refused u: a new grasp takes a fresh baseline
            # rather than every later window failing on a broken one
            self.mode, self.baseline_v = "classify", math.nan
            raise CommandRangeError(f"assistance u = {u!r} is not finite (SBe {sbe!r} V): released the assistance")
        level, saturated = u, False
        if not (self.low <= u <= self.high):
            if self.out_of_range == "refuse":
                self._release()
                self.mode, self.baseline_v = "classify", math.nan
                raise CommandRangeError(f"assistance u = {u:.4f} is outside the hand's range [{self.low:g}, {self.high:g}]; "
                                        "released the assistance (out_of_range='refuse')")
            level, saturated = (self.low if u < self.low else self.high), True
            self.saturated_steps += 1
        self.hand.set_assist_level(level)
        return AssistStep(timestamp, "assist", sbe, self.baseline_v, u, level, saturated)
