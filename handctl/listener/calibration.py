"""Per-digit full-travel times for the current listener, and the routine that measures them.

The thesis (section 3.4.3) calibrates by sending commands 1.5 times longer than the
makers' full-travel time: the digit reaches its end stop, the current rises as if it had
hit an obstacle, and the unobstructed motion time the listener reports is the full
open-to-close (or close-to-open) time. :func:`calibrate_hand` does exactly that through the
:class:`~handctl.interfaces.Hand` interface, one digit at a time, and returns a
:class:`ListenerCalibration` that is saved as versioned JSON.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ..clock import Clock
from ..config import VersionedModel
from ..errors import DeviceTimeoutError
from ..interfaces import Hand
from ..robolimb_table import RANGE_DEG, TRAVEL_S
from ..types import DigitMotion
from .segmentation import MotionSegment, MotionSegmenter

__all__ = ["DigitTiming", "ListenerCalibration", "calibrate_hand", "NOMINAL_TIMING"]

#: thesis Table 3.2 at velocity 297: (open_s, close_s, range_deg)
NOMINAL_TIMING: dict[str, tuple[float, float, float]] = {
    d: (*TRAVEL_S[d], RANGE_DEG[d]) for d in TRAVEL_S
}


class DigitTiming(BaseModel):
    """Full-travel times (s, at the calibration velocity) and range of motion (degrees)."""

    model_config = ConfigDict(extra="forbid")

    open_s: float = Field(gt=0, le=30)
    close_s: float = Field(gt=0, le=30)
    range_deg: float = Field(gt=0, le=360)


class ListenerCalibration(VersionedModel):
    """What the current listener needs to turn motion times into closure and angle."""

    SCHEMA = "robolimb-listener-calibration"
    SCHEMA_VERSION = 1

    velocity: int = Field(default=297, ge=10, le=297, description="command velocity the times hold for")
    activity_threshold_a: float = Field(default=0.002, gt=0, description="current above this: motor driven, A")
    contact_threshold_a: float = Field(default=0.11, gt=0, description="current above this: digit blocked, A")
    rest_s: float = Field(default=0.06, gt=0, le=1.0, description="zero current this long ends a motion, s")
    digits: dict[str, DigitTiming]
    source: str = Field(default="thesis Table 3.2 (nominal)", description="how the times were obtained")

    @classmethod
    def nominal(cls) -> ListenerCalibration:
        """The thesis's Table 3.2 values, before any measurement on the user's hand."""
        return cls(digits={d: DigitTiming(open_s=o, close_s=c, range_deg=r) for d, (o, c, r) in NOMINAL_TIMING.items()})

    def segmenter(self, digit: str) -> MotionSegmenter:
        return MotionSegmenter(digit, activity_a=self.activity_threshold_a, contact_a=self.contact_threshold_a,
                               rest_s=self.rest_s)


def _sample_stream(hand: Hand, clock: Clock, digit: str, until_s: float, period_s: float) -> list[MotionSegment]:
    """Poll ``hand`` until ``until_s`` (clock time), segmenting ``digit``'s current."""
    seg = MotionSegmenter(digit)
    found: list[MotionSegment] = []
    last_sample = -math.inf
    while clock.now() < until_s:
        clock.sleep(period_s)
        hand.heartbeat()
        state = hand.read()
        i = state.digit(digit)
        age = state.feedback_age_s[i] if state.feedback_age_s is not None else 0.0
        sample_t = state.timestamp - float(age)
        if not math.isfinite(sample_t) or sample_t <= last_sample + 1e-9:
            continue
        last_sample = sample_t
        done = seg.update(sample_t, int(state.status[i]), float(state.current_a[i]))
        if done is not None:
            found.append(done)
    return found


def calibrate_hand(hand: Hand, *, clock: Clock | None = None, digits: Sequence[str] | None = None,
                   nominal: ListenerCalibration | None = None, factor: float = 1.5, rest_s: float = 0.6,
                   poll_s: float = 0.01, repeats: int = 1) -> ListenerCalibration:
    """Measure each digit's full open and close times on an enabled hand (thesis section 3.4.3).

    Per digit: open for ``factor`` x the nominal open time (to start from the end stop),
    then close and open again for ``factor`` x the nominal times, each followed by
    ``rest_s`` of rest; the unobstructed time of each motion is the full-travel time.
    With ``repeats`` > 1 the close/open pair is repeated and the median time kept.
    The digit ends fully open. Needs ``state.current_a`` and ``feedback_age_s`` from the hand.

    :param clock: the hand's clock (``hand.clock`` when ``None``); a SimClock is advanced.
    :raises DeviceTimeoutError: when a motion shows no current (no feedback, or the digit did not move).
    """
    base = nominal if nominal is not None else ListenerCalibration.nominal()
    clk: Any = clock if clock is not None else getattr(hand, "clock", None)
    if clk is None:
        raise TypeError("calibrate_hand needs clock= for a hand without a .clock attribute")
    names = list(digits) if digits is not None else [d for d in hand.info.digits if d in base.digits]
    measured = dict(base.digits)
    for digit in names:
        nom = base.digits[digit]
        times: dict[DigitMotion, list[float]] = {DigitMotion.OPEN: [], DigitMotion.CLOSE: []}
        plan = [(DigitMotion.OPEN, nom.open_s)] + [(DigitMotion.CLOSE, nom.close_s), (DigitMotion.OPEN, nom.open_s)] * repeats
        # The first open drives the digit into its open stop on purpose, and after open_all()
        # it already rests there: a driver that latches stalls (the Robo-Limb's clear_stall(),
        # not part of the Hand interface) would refuse it. Only this digit is acknowledged.
        clear = getattr(hand, "clear_stall", None)
        if callable(clear):
            clear([digit])
        for k, (motion, full) in enumerate(plan):
            hand.move_digit(digit, motion, base.velocity, factor * full)
            segments = _sample_stream(hand, clk, digit, clk.now() + factor * full + rest_s, poll_s)
            if k == 0:
                continue  # the first open only brings the digit to its end stop (it may be there already)
            moves = [s for s in segments if s.command_s > 0.1 * full]
            if not moves:
                raise DeviceTimeoutError(f"calibration: no current seen while {digit} was commanded to {motion.name.lower()}")
            times[motion].append(moves[-1].unobstructed_s)
        measured[digit] = DigitTiming(open_s=float(np.median(times[DigitMotion.OPEN])),
                                      close_s=float(np.median(times[DigitMotion.CLOSE])), range_deg=nom.range_deg)
    return base.model_copy(update={"digits": measured, "source": f"measured with {factor:g}x commands, {repeats} repeat(s)"})
