"""The classifier's state from window to window: hysteresis, re-grasping and the grasp's exit.

:class:`~handctl.fmg.classifier.ThresholdClassifier` first judges every window on its own
(which motion's rule holds with gain ``k``, which with the smaller staying gain); this pass
then walks the windows in time order and keeps or ends the current motion (module docstring
of :mod:`handctl.fmg.classifier`). Its state is :class:`DecisionState`, so a batch call and
row-by-row calls that carry one state give the same decisions. It works on Python lists and
floats: a live loop passes one window at a time, where numpy's per-call cost would dominate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["LABELS", "REST", "OPEN", "CLOSE", "GRASP", "UNDECIDED", "DecisionState", "carry", "settle"]

#: decision labels, index = label code
LABELS = ("rest", "open", "close", "grasp")
REST, OPEN, CLOSE, GRASP = range(4)
#: code of a window where no rule holds (before ``undecided`` is applied)
UNDECIDED = -1


@dataclass
class DecisionState:
    """What a live loop carries from one window to the next (:meth:`ThresholdClassifier.predict` updates it).

    :ivar previous: the last decision (label code).
    :ivar last_motion: the last open/close/grasp decided, ``None`` before any.
    :ivar grasp_peak: the largest band-mean elbow slope since the current grasp began
        (signal unit / s; ``nan`` outside a grasp).
    """

    previous: int = 0
    last_motion: int | None = None
    grasp_peak: float = math.nan


def settle(state: DecisionState | None, out: Sequence[int] | NDArray[np.int64]) -> None:
    """Update ``state`` after ``out``, decisions of the paper's rules alone (they carry only
    the last decision and the last motion; no grasp peak)."""
    if state is None or not len(out):
        return
    state.previous = int(out[-1])
    for m in reversed(out):
        if m != REST:
            state.last_motion = int(m)
            break


def carry(d: Sequence[int], stay: Sequence[Sequence[bool]], turned: Sequence[bool], elbow: Sequence[float], *,
          previous: int, last_motion: int | None, state: DecisionState | None, regrasp_after_motion: bool,
          grasp_exit: float, undecided_rest: bool) -> list[int]:
    """The decisions of windows judged one by one, in time order.

    :param d: per window, the motion or rest entered from its own slopes (:data:`UNDECIDED`: none).
    :param stay: per window, the truth of the four rules with the staying gain (+ ``elbow_stay``).
    :param turned: per window, the ``grasp_turn`` rule (a closing hand met the object).
    :param elbow: per window, the band-mean elbow slope (signal unit / s) the ``grasp_exit``
        rule compares with the grasp's peak.
    :param previous: / :param last_motion: the decision and the last motion before the first
        window (``state`` is read by the caller and updated here when given).
    :param grasp_exit: the fraction r of the grasp's peak elbow slope below which it ends (0: off).
    :returns: the label code of each window.
    """
    out: list[int] = []
    last = int(previous)
    moved = last if last != REST else (UNDECIDED if last_motion is None else int(last_motion))
    peak = state.grasp_peak if state is not None else math.nan
    for i, m in enumerate(d):
        if last == CLOSE and turned[i]:  # the closing hand met the object: the grip builds
            m = GRASP
        entering = ((d[i] != UNDECIDED and d[i] != REST) or m == GRASP) and not (
            m == GRASP and regrasp_after_motion and moved == GRASP and last != GRASP)
        if entering and m != last:
            last = m
            peak = float(elbow[i]) if m == GRASP else math.nan
        elif last != REST and (entering or stay[i][last]):
            if last == GRASP and grasp_exit > 0:
                if not math.isfinite(peak):  # a grasp carried in from before: its peak starts here
                    peak = float(elbow[i])
                if elbow[i] < grasp_exit * peak:  # the grip's rise is over: a hold (rest)
                    last, peak = REST, math.nan
                else:
                    peak = max(peak, float(elbow[i]))
        elif m == REST or undecided_rest:
            last, peak = REST, math.nan
        out.append(last)
        if last != REST:
            moved = last
        if last != GRASP:
            peak = math.nan
    if state is not None:
        state.previous = last
        state.last_motion = None if moved == UNDECIDED else moved
        state.grasp_peak = peak
    return out
