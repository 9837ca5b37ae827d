"""The routine that measures the current listener's full-travel times on a hand.

The thesis (section 3.4.3) calibrates by sending commands 1.5 times longer than the
makers' full-travel time: the digit reaches its end stop, the current rises as if it had
hit an obstacle, and the unobstructed motion time the listener reports is the full
open-to-close (or close-to-open) time. :func:`calibrate_hand` does exactly that through the
:class:`~handctl.interfaces.Hand` interface, one digit at a time, and returns a
:class:`~handctl.robolimb_listener.ListenerCalibration` that is saved as versioned JSON.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..clock import Clock
from ..errors import ConfigError, DeviceTimeoutError
from ..interfaces import Hand
from ..robolimb_listener import NOMINAL_TIMING, DigitTiming, ListenerCalibration, MotionSegment, MotionSegmenter
from ..types import DigitMotion

__all__ = ["DigitTiming", "ListenerCalibration", "calibrate_hand", "NOMINAL_TIMING"]


def _sample_stream(hand: Hand, clock: Clock, digit: str, until_s: float, period_s: float,
                   gate_stopped: bool = True) -> list[MotionSegment]:
    """Poll ``hand`` until ``until_s`` (clock time), segmenting ``digit``'s current."""
    seg = MotionSegmenter(digit, gate_stopped=gate_stopped)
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


def _average(values: list[float], how: str) -> float:
    if how == "median":
        return float(np.median(values))
    v = np.sort(np.asarray(values, dtype=float))
    k = len(v) // 4  # drop the lowest and highest quarter (a dropped frame, a missed stop)
    return float(v[k:len(v) - k].mean())


def calibrate_hand(hand: Hand, *, clock: Clock, digits: Sequence[str] | None = None,
                   nominal: ListenerCalibration | None = None, factor: float = 1.5, rest_s: float = 0.6,
                   poll_s: float = 0.01, repeats: int = 1, average: str = "median") -> ListenerCalibration:
    """Measure each digit's full open and close times on an enabled hand (thesis section 3.4.3).

    Per digit: open for ``factor`` x the nominal open time (to start from the end stop),
    then close and open again for ``factor`` x the nominal times, each followed by
    ``rest_s`` of rest; the unobstructed time of each motion is the full-travel time.
    With ``repeats`` > 1 the close/open pair is repeated and the times are combined by
    ``average``: ``"median"``, or ``"trimmed"`` (the mean of the middle half: the lowest and
    highest quarter dropped, so a dropped frame or a missed stop cannot pull it, while it
    averages per-motion speed variation better than the median does).
    The digit ends fully open. Needs ``state.current_a`` and ``feedback_age_s`` from the hand.
    Current in a sample whose status byte says STOPPED is not taken for motion (as
    :class:`~handctl.robolimb_listener.MotionSegmenter` ``gate_stopped``): the thumb's sporadic
    bursts at rest (thesis section 4) would otherwise lengthen a calibration motion or keep it
    from ending inside its window.

    :param clock: the clock the hand runs on (a SimClock is advanced while waiting).
    :raises ConfigError: for an unknown ``average``.
    :raises DeviceTimeoutError: when a motion shows no current (no feedback, or the digit did not move).
    :raises SafetyFaultError: when the hand refuses a motion (a digit without feedback).
    """
    if average not in ("median", "trimmed"):
        raise ConfigError(f"average must be 'median' or 'trimmed', got {average!r}")
    base = nominal if nominal is not None else ListenerCalibration.nominal()
    clk = clock
    names = list(digits) if digits is not None else [d for d in hand.info.digits if d in base.digits]
    measured = dict(base.digits)
    for digit in names:
        nom = base.digits[digit]
        times: dict[DigitMotion, list[float]] = {DigitMotion.OPEN: [], DigitMotion.CLOSE: []}
        plan = [(DigitMotion.OPEN, nom.open_s)] + [(DigitMotion.CLOSE, nom.close_s), (DigitMotion.OPEN, nom.open_s)] * repeats
        # The first open drives the digit into its open stop on purpose, and after open_all()
        # it already rests there with the stall latched (the latch rule of every Hand):
        # acknowledge this digit's stall only.
        hand.clear_faults([digit])
        for k, (motion, full) in enumerate(plan):
            hand.move_digit(digit, motion, base.velocity, factor * full)
            segments = _sample_stream(hand, clk, digit, clk.now() + factor * full + rest_s, poll_s)
            if k == 0:
                continue  # the first open only brings the digit to its end stop (it may be there already)
            moves = [s for s in segments if s.command_s > 0.1 * full]
            if not moves:
                raise DeviceTimeoutError(f"calibration: no current seen while {digit} was commanded to {motion.name.lower()}")
            times[motion].append(moves[-1].unobstructed_s)
        measured[digit] = DigitTiming(open_s=_average(times[DigitMotion.OPEN], average),
                                      close_s=_average(times[DigitMotion.CLOSE], average), range_deg=nom.range_deg)
    how = "" if average == "median" else ", trimmed mean"
    return base.model_copy(update={"digits": measured,
                                   "source": f"measured with {factor:g}x commands, {repeats} repeat(s){how}"})
