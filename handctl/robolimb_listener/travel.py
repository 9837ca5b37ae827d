"""Online estimate of the digits' full-travel times, the coast and the hand's speed."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["SPEED_TRACKING", "TravelTimeFilter"]


#: the :class:`TravelTimeFilter` settings of ``CurrentListener(track_speed=True)``: the
#: common walk covers a battery's sag (the thesis profile's 8 %/h is 0.08 in one hour, so
#: 0.1 per sqrt(hour) leaves it inside one s.d.), the load prior a few percent per digit,
#: and a step change is the median of the last 12 full runs (two minutes at most, two
#: digits at least) 7 % or more off their predictions (below that the walk follows it).
SPEED_TRACKING: dict[str, Any] = {"common_sd_per_h": 0.1, "load_sd": 0.02, "change_runs": 12,
                                    "change_window_s": 120.0, "change_min": 0.07}


class TravelTimeFilter:
    """Joint online estimate of every digit's full-travel times and the hand's coast.

    Each end-stop-to-end-stop run of one digit in one direction is one linear measurement:
    its summed unobstructed time = that full-travel time - (motions in it that ended on a
    stop command) x coast. A Kalman filter over the constant parameters (open and close
    time per digit, one coast for the hand) combines the runs: the calibration is the
    prior, runs of a single motion pin a travel time, runs of several motions the coast,
    and a small random walk on the times lets them follow battery droop.

    Optional, for a hand whose speed changes after calibration (all off by default):

    * **a hand-wide speed** (``common_sd_per_h``): the digits share one battery, so its sag
      slows all of them by the same factor. The times then also walk together: a random
      walk of relative s.d. ``common_sd_per_h`` per square-root hour of the run's clock,
      fully correlated across digits (process noise ``q T T^T``), so a full run of the thumb
      that reads slow lengthens the index's times too, even if the index never reaches an
      end stop (its covariance with the thumb carries the update).
    * **load** (``load_sd``): the same battery's internal resistance slows a digit while
      others draw current. The measurement model becomes: run = time x share - coasted x
      coast + k x (sum over the run's motions of unobstructed time x mean number of other
      digits moving during it), with the slowdown per other moving digit ``k`` a state of
      the filter (prior 0, s.d. ``load_sd``); the listener scales every motion's time by
      (1 - k x that number).
    * **a step change** (``change_runs``): one run far from its prediction is an obstacle or
      a missed stop, and one run is noisy (per-motion speed variation, load: single runs
      spread by 5-7 % on the thesis profile); but when the median ratio of measured to
      predicted time over the last ``change_runs`` full runs (every digit, fitting the gate
      or not, within ``change_window_s`` s, from at least two digits) is ``change_min`` or
      more from 1, the hand's speed has changed: every time is multiplied by that median
      and the times' covariance reset to the prior's relative s.d. (the median of 12 runs
      of 7 % s.d. has ~2.5 % s.d., so a 7 % threshold is ~3 s.d. from a false alarm).

    :param times: prior (open_s, close_s) per digit (the calibration), s.
    :param coast_s: prior coast, s.
    :param time_sd: relative s.d. of the prior times (calibration error).
    :param coast_sd: s.d. of the prior coast, s.
    :param drift: relative s.d. of the times' random walk per measurement.
    :param noise: relative s.d. of one run's summed time (per-motion speed variation).
    :param gate: measurements further than this many s.d. from the prediction are ignored.
    :param common_sd_per_h: relative s.d. of the common speed walk per sqrt(hour).
    :param load_sd: prior s.d. of the slowdown per other moving digit (0: not modelled).
    :param change_runs: full runs whose median ratio decides a step change (0: never).
    :param change_window_s: how far back those runs may be, s.
    :param change_min: the median ratio must differ from 1 by at least this (relative).
    """

    def __init__(self, times: dict[str, tuple[float, float]], coast_s: float = 0.0, *, time_sd: float = 0.03,
                 coast_sd: float = 0.02, drift: float = 0.002, noise: float = 0.04, gate: float = 3.0,
                 common_sd_per_h: float = 0.0, load_sd: float = 0.0, change_runs: int = 0,
                 change_window_s: float = 120.0, change_min: float = 0.07) -> None:
        self._index = {(d, k): 2 * i + k for i, d in enumerate(times) for k in (0, 1)}
        prior = [t for d in times for t in times[d]]
        self._n = len(prior)
        self._k = self._n + 1  # index of the load slowdown in the state
        self.state = np.array([*prior, coast_s, 0.0], dtype=float)
        self.cov = np.diag([(time_sd * t) ** 2 for t in prior] + [coast_sd ** 2, load_sd ** 2])
        self.time_sd = time_sd
        self.drift, self.noise, self.gate = drift, noise, gate
        self.common_sd_per_h = common_sd_per_h
        self.change_runs, self.change_window_s = int(change_runs), float(change_window_s)
        self.change_min = float(change_min)
        self._last_t: float | None = None
        #: recent full runs for the step-change test: (time s, digit, measured / predicted)
        self._recent: list[tuple[float, str, float]] = []
        #: step changes taken: (time s, ratio)
        self.changes: list[tuple[float, float]] = []

    @property
    def coast_s(self) -> float:
        return max(0.0, float(self.state[self._n]))

    @property
    def load_slowdown(self) -> float:
        """Learned relative slowdown per other moving digit, clipped to 0..0.2."""
        return min(0.2, max(0.0, float(self.state[self._k])))

    def times(self, digit: str) -> tuple[float, float]:
        return float(self.state[self._index[digit, 0]]), float(self.state[self._index[digit, 1]])

    def _predict(self, t: float | None) -> None:
        n = self._n
        self.cov[np.arange(n), np.arange(n)] += (self.drift * self.state[:n]) ** 2
        if t is not None and self.common_sd_per_h > 0:
            if self._last_t is not None and t > self._last_t:
                q = self.common_sd_per_h ** 2 * (t - self._last_t) / 3600.0
                times = self.state[:n]
                self.cov[:n, :n] += q * np.outer(times, times)
            self._last_t = t if self._last_t is None else max(self._last_t, t)

    def observe(self, digit: str, closing: bool, run_s: float, coasted: int, share: float = 1.0, *,
                t: float | None = None, load_s: float = 0.0) -> bool:
        """One run of ``digit`` (closing or opening) over ``share`` of its full travel (1:
        between the end stops): ``run_s`` summed unobstructed time, ``coasted`` motions in
        it ended on a stop, ``load_s`` the sum of its motions' unobstructed time x mean
        number of other digits moving, s; ``t`` the time it ended, s (for the common speed
        walk and the step-change test). False if gated out."""
        i = self._index[digit, int(closing)]
        self._predict(t)
        h = np.zeros(len(self.state))
        h[i], h[self._n], h[self._k] = float(share), -float(coasted), float(load_s)
        predicted = float(h @ self.state)
        s = float(h @ self.cov @ h) + (self.noise * run_s) ** 2 + 0.01 ** 2
        innovation = run_s - predicted
        if innovation * innovation > self.gate * self.gate * s:
            return False
        gain = self.cov @ h / s
        self.state = self.state + gain * innovation
        self.cov = self.cov - np.outer(gain, h @ self.cov)
        return True

    def note_run(self, digit: str, ratio: float, t: float | None) -> bool:
        """Keep one full run (its measured / predicted time ``ratio``) for the step-change
        test; True if it completed a step change (every time was rescaled)."""
        if self.change_runs <= 0 or t is None or not math.isfinite(ratio) or ratio <= 0:
            return False
        recent = [r for r in self._recent if t - r[0] <= self.change_window_s] + [(t, digit, ratio)]
        self._recent = recent[-self.change_runs:]
        med = float(np.median([r[2] for r in self._recent]))
        if (len(self._recent) < self.change_runs or len({r[1] for r in self._recent}) < 2
                or abs(med - 1.0) < self.change_min):
            return False
        n = self._n
        self.state[:n] *= med
        self.cov[:n, :] = 0.0
        self.cov[:, :n] = 0.0
        self.cov[np.arange(n), np.arange(n)] = (self.time_sd * self.state[:n]) ** 2
        self.changes.append((t, med))
        self._recent = []
        return True
