"""The straightforward FMG threshold classifier: the reference :mod:`handctl.fmg.classifier` must equal bit for bit.

This is ``handctl/fmg/classifier.py`` as it was before its speed work (main at f5ecc3b, without the
band-mean memo of fd2f5c3): every rule set evaluated as whole-array numpy comparisons, each band
mean recomputed for every comparison, :meth:`ThresholdClassifier.predict` evaluating the rules at
each gain it needs. Only the tests import it (the rules themselves are documented there).
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handctl.errors import ConfigError

__all__ = ["LABELS", "REST", "OPEN", "CLOSE", "GRASP", "UNDECIDED", "AGGREGATIONS", "REST_BANDS", "DecisionState",
           "ThresholdClassifier", "onset_lookback"]

#: decision labels, index = label code
LABELS = ("rest", "open", "close", "grasp")
REST, OPEN, CLOSE, GRASP = range(4)
#: code of a window where no rule holds (before ``undecided`` is applied)
UNDECIDED = -1
AGGREGATIONS = ("all", "any", "majority", "mean")
Aggregation = Literal["all", "any", "majority", "mean"]
REST_BANDS = ("one_sided", "two_sided")
#: the comparison of each rule's operator (elementwise on arrays, as ``x <= limit`` etc.)
_OPS = {"<=": operator.le, ">=": operator.ge, ">": operator.gt, "<": operator.lt}
RestBand = Literal["one_sided", "two_sided"]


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


class ThresholdClassifier:
    """Rest / open / close / grasp from FMG slopes.

    :param wrist_channels: column indices of the SBw sensors in the slope rows.
    :param elbow_channels: column indices of the SBe sensors.
    :param k: threshold gain of Eq. 7-10 (> 0); larger is more conservative.
    :param aggregation: how per-sensor comparisons combine (module docstring).
    :param undecided: ``"hold"`` or ``"rest"``: the output when no rule holds.
    :param priority: label order used when several rules hold (only possible with ``any``).
    :param rest_band: ``"one_sided"`` (Eq. 7) or ``"two_sided"`` (module docstring).
    :param stay_fraction: hysteresis ``h`` in (0, 1]: a motion is kept while its rule holds
        with gain ``h k`` (1: none, the paper).
    :param regrasp: ``"any"`` (the paper) or ``"after_motion"`` (module docstring).
    :param onset: ``"both"`` bands past ``k xi`` to enter a motion (the paper) or ``"either"``
        (module docstring).
    :param grasp_exit: in [0, 1): end a grasp when the elbow slope falls below this fraction of
        its peak in the grasp (0: off, the paper).
    :param elbow_stay: > 0 or ``None`` (off, the paper): keep an opening/closing while the elbow
        band alone is past ``elbow_stay k xi`` and the wrist band does not oppose it.
    :param elbow_onset: > 0 or ``None`` (off, the paper): enter an opening/closing on the elbow
        band alone past ``elbow_onset k xi``, the wrist band not opposing it.
    :param grasp_turn: from a closing, enter a grasp when the wrist stops falling while the
        elbow still rises past ``k xi_max`` (``False``: off, the paper).

    Learned by :meth:`fit`: ``xi_max_``, ``xi_min_`` ((C,) per-sensor rest slope extremes,
    signal unit / s) and ``n_rest_windows_``.
    """

    def __init__(self, *, wrist_channels: Sequence[int] = (8, 9, 10, 11), elbow_channels: Sequence[int] = tuple(range(8)),
                 k: float = 1.0, aggregation: Aggregation = "mean", undecided: Literal["hold", "rest"] = "hold",
                 priority: Sequence[str] = ("grasp", "open", "close", "rest"), rest_band: RestBand = "one_sided",
                 stay_fraction: float = 1.0, regrasp: Literal["any", "after_motion"] = "any",
                 onset: Literal["both", "either"] = "both", grasp_exit: float = 0.0,
                 elbow_stay: float | None = None, elbow_onset: float | None = None,
                 grasp_turn: bool = False) -> None:
        self.wrist_channels = wrist_channels
        self.elbow_channels = elbow_channels
        self.k = k
        self.aggregation = aggregation
        self.undecided = undecided
        self.priority = priority
        self.rest_band = rest_band
        self.stay_fraction = stay_fraction
        self.regrasp = regrasp
        self.onset = onset
        self.grasp_exit = grasp_exit
        self.elbow_stay = elbow_stay
        self.elbow_onset = elbow_onset
        self.grasp_turn = grasp_turn

    @classmethod
    def for_bands(cls, band_of_channel: Sequence[int], bands: Sequence[str] = ("SBe", "SBw"),
                  **params: object) -> ThresholdClassifier:
        """Build from a band layout (``DeviceInfo.extra["band_of_channel"]`` and ``["bands"]``)."""
        names = [bands[int(b)] for b in band_of_channel]
        wrist = tuple(i for i, n in enumerate(names) if n == "SBw")
        elbow = tuple(i for i, n in enumerate(names) if n == "SBe")
        return cls(wrist_channels=wrist, elbow_channels=elbow, **params)  # type: ignore[arg-type]

    def get_params(self) -> dict[str, object]:
        return {"wrist_channels": tuple(self.wrist_channels), "elbow_channels": tuple(self.elbow_channels), "k": self.k,
                "aggregation": self.aggregation, "undecided": self.undecided, "priority": tuple(self.priority),
                "rest_band": self.rest_band, "stay_fraction": self.stay_fraction, "regrasp": self.regrasp,
                "onset": self.onset, "grasp_exit": self.grasp_exit, "elbow_stay": self.elbow_stay,
                "elbow_onset": self.elbow_onset, "grasp_turn": self.grasp_turn}

    def _check(self) -> None:
        if self.aggregation not in AGGREGATIONS:
            raise ConfigError(f"aggregation must be one of {AGGREGATIONS}, got {self.aggregation!r}")
        if self.undecided not in ("hold", "rest"):
            raise ConfigError(f"undecided must be 'hold' or 'rest', got {self.undecided!r}")
        if not (float(self.k) > 0):
            raise ConfigError(f"k must be positive, got {self.k!r}")
        if self.rest_band not in REST_BANDS:
            raise ConfigError(f"rest_band must be one of {REST_BANDS}, got {self.rest_band!r}")
        if not (0 < float(self.stay_fraction) <= 1):
            raise ConfigError(f"stay_fraction must be in (0, 1], got {self.stay_fraction!r}")
        if self.regrasp not in ("any", "after_motion"):
            raise ConfigError(f"regrasp must be 'any' or 'after_motion', got {self.regrasp!r}")
        if self.onset not in ("both", "either"):
            raise ConfigError(f"onset must be 'both' or 'either', got {self.onset!r}")
        if not (0 <= float(self.grasp_exit) < 1):
            raise ConfigError(f"grasp_exit must be in [0, 1), got {self.grasp_exit!r}")
        if self.elbow_stay is not None and not (float(self.elbow_stay) > 0):
            raise ConfigError(f"elbow_stay must be positive or None, got {self.elbow_stay!r}")
        if self.elbow_onset is not None and not (float(self.elbow_onset) > 0):
            raise ConfigError(f"elbow_onset must be positive or None, got {self.elbow_onset!r}")
        if not isinstance(self.grasp_turn, bool):
            raise ConfigError(f"grasp_turn must be True or False, got {self.grasp_turn!r}")
        if sorted(self.priority) != sorted(LABELS):
            raise ConfigError(f"priority must order every label {LABELS}, got {tuple(self.priority)!r}")
        if not self.wrist_channels or not self.elbow_channels:
            raise ConfigError("both bands need at least one channel")
        if set(self.wrist_channels) & set(self.elbow_channels):
            raise ConfigError("a channel cannot belong to both bands")

    def _rows(self, slopes: ArrayLike) -> NDArray[np.float64]:
        x = np.asarray(slopes, dtype=np.float64)
        if x.ndim == 1:
            x = x[None, :]
        n = max(max(self.wrist_channels), max(self.elbow_channels)) + 1
        if x.ndim != 2 or x.shape[1] < n:
            raise ConfigError(f"slopes must be (n_windows, >= {n} channels), got shape {x.shape}")
        return x

    def fit(self, rest_slopes: ArrayLike, y: object = None) -> ThresholdClassifier:
        """Learn the rest thresholds (Eq. 4-6) from slope rows recorded at rest.

        Rows with ``nan`` (a stream's first window) are skipped.

        :raises ConfigError: bad parameters, or fewer than 2 usable rest windows.
        """
        self._check()
        x = self._rows(rest_slopes)
        x = x[np.all(np.isfinite(x), axis=1)]
        if x.shape[0] < 2:
            raise ConfigError(f"need at least 2 rest windows with a slope to set thresholds, got {x.shape[0]}")
        self.xi_max_ = x.max(axis=0)
        self.xi_min_ = x.min(axis=0)
        self.n_rest_windows_ = int(x.shape[0])
        return self

    def _band(self, passed: NDArray[np.bool_], slopes: NDArray[np.float64], limit: NDArray[np.float64],
              cols: list[int], op: str) -> NDArray[np.bool_]:
        if self.aggregation == "all":
            return np.asarray(passed[:, cols].all(axis=1), dtype=bool)
        if self.aggregation == "any":
            return np.asarray(passed[:, cols].any(axis=1), dtype=bool)
        if self.aggregation == "majority":
            return passed[:, cols].sum(axis=1) * 2 > len(cols)
        m, lim = slopes[:, cols].mean(axis=1), limit[cols].mean()
        return {"<=": m <= lim, ">=": m >= lim, ">": m > lim, "<": m < lim}[op]

    def rules(self, slopes: ArrayLike, gain: float | None = None, elbow_gain: float | None = None) -> NDArray[np.bool_]:
        """(n, 4) truth of H_R, H_O, H_C, H_G (columns in :data:`LABELS` order).

        :param gain: threshold gain (default ``k``; hysteresis evaluates ``stay_fraction * k``).
        :param elbow_gain: the elbow band's gain when it differs from the wrist band's (default ``gain``).
        :raises ConfigError: before :meth:`fit` or for a wrong shape.
        """
        if not hasattr(self, "xi_max_"):
            raise ConfigError("ThresholdClassifier is not fitted: call fit(rest_slopes) first")
        self._check()
        x = self._rows(slopes)
        g = float(self.k if gain is None else gain)
        ge = g if elbow_gain is None else float(elbow_gain)
        scale = np.full(self.xi_max_.shape, g)
        scale[list(self.elbow_channels)] = ge
        hi, lo = scale * self.xi_max_, scale * self.xi_min_
        w, e = list(self.wrist_channels), list(self.elbow_channels)

        def band(cols: list[int], op: str, limit: NDArray[np.float64]) -> NDArray[np.bool_]:
            return self._band(np.asarray(_OPS[op](x, limit)), x, limit, cols, op)

        h_r = band(w, "<=", hi) & band(e, "<=", hi)
        if self.rest_band == "two_sided":
            h_r &= band(w, ">=", lo) & band(e, ">=", lo)
        h_o = band(w, ">", hi) & band(e, "<", lo)
        h_c = band(w, "<", lo) & band(e, ">", hi)
        h_g = band(w, ">", hi) & band(e, ">", hi)
        out = np.column_stack([h_r, h_o, h_c, h_g])
        out &= np.all(np.isfinite(x), axis=1)[:, None]  # a window without a slope decides nothing
        return out

    def _first(self, h: NDArray[np.bool_]) -> NDArray[np.int64]:
        out = np.full(h.shape[0], UNDECIDED, dtype=np.int64)
        for name in reversed(tuple(self.priority)):  # highest priority written last
            code = LABELS.index(name)
            out[h[:, code]] = code
        return out

    def decide(self, slopes: ArrayLike) -> NDArray[np.int64]:
        """Label code per row from the rules alone (gain ``k``, no hysteresis): :data:`UNDECIDED` where none holds."""
        return self._first(self.rules(slopes))

    def predict(self, slopes: ArrayLike, previous: int = REST, last_motion: int | None = None,
                state: DecisionState | None = None) -> NDArray[np.int64]:
        """Label code per row (index into :data:`LABELS`), hysteresis and ``undecided`` applied.

        Per row, in order: a motion whose rule holds with gain ``k`` (or, with ``onset="either"``,
        with ``k`` on one band and ``stay_fraction * k`` on the other; by ``priority``; with
        ``regrasp="after_motion"`` a grasp only if the last motion decided was not a grasp);
        else the previous motion if its rule still holds with gain ``stay_fraction * k`` (or,
        for open/close, the ``elbow_stay`` rule holds); a grasp kept either way ends when the
        ``grasp_exit`` rule says so; else rest if the rest rule holds; else ``undecided``
        (the previous decision, or rest).

        :param previous: the decision before the first row.
        :param last_motion: the last open/close/grasp decision before the first row (``None``:
            none, or ``previous`` when that is a motion). Both follow from the decisions
            themselves.
        :param state: a live loop's :class:`DecisionState`, read instead of ``previous`` /
            ``last_motion`` and updated in place, so that row-by-row calls equal one batch
            call (``grasp_exit`` needs the grasp's peak, which the decisions do not show).
        """
        if state is not None:
            previous, last_motion = state.previous, state.last_motion
        d = self.decide(slopes)
        plain = (float(self.stay_fraction) >= 1.0 and self.regrasp == "any" and self.onset == "both"
                 and float(self.grasp_exit) == 0.0 and self.elbow_stay is None and self.elbow_onset is None
                 and not self.grasp_turn)
        if plain:
            if self.undecided == "rest":
                out = np.where(d == UNDECIDED, REST, d).astype(np.int64)
            else:
                # Forward-fill: each undecided row takes the last decided one before it.
                idx = np.where(d != UNDECIDED, np.arange(d.size), -1)
                last_idx = np.maximum.accumulate(idx) if d.size else idx
                out = np.where(last_idx >= 0, d[np.maximum(last_idx, 0)], int(previous)).astype(np.int64)
            if state is not None and out.size:
                state.previous = int(out[-1])
                motions = out[out != REST]
                state.last_motion = int(motions[-1]) if motions.size else state.last_motion
            return out
        x = self._rows(slopes)
        k, hk = float(self.k), float(self.stay_fraction) * float(self.k)
        stay = self.rules(x, gain=hk)
        if self.onset == "either":  # one band past k xi, the other past h k xi, same pattern
            h = self.rules(x, gain=k, elbow_gain=hk) | self.rules(x, gain=hk, elbow_gain=k)
            h[:, REST] = False
            d = np.where((d == UNDECIDED) | (d == REST), np.where(h.any(axis=1), self._first(h), d), d)
        w, e = list(self.wrist_channels), list(self.elbow_channels)
        zero = np.zeros(self.xi_max_.shape)

        def band(cols: list[int], op: str, limit: NDArray[np.float64]) -> NDArray[np.bool_]:
            return self._band(np.asarray(_OPS[op](x, limit)), x, limit, cols, op)

        def elbow_led(g: float) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:  # SBe past g xi, SBw not against
            return (band(e, "<", g * self.xi_min_) & band(w, ">", zero), band(e, ">", g * self.xi_max_) & band(w, "<", zero))

        if self.elbow_onset is not None:
            opening, closing = elbow_led(float(self.elbow_onset) * k)
            free = (d == UNDECIDED) | (d == REST)
            d = np.where(free & opening, OPEN, np.where(free & closing, CLOSE, d))
        if self.elbow_stay is not None:
            opening, closing = elbow_led(float(self.elbow_stay) * k)
            stay[:, OPEN] |= opening
            stay[:, CLOSE] |= closing
        turned = band(e, ">", k * self.xi_max_) & band(w, ">", zero) if self.grasp_turn else np.zeros(d.size, bool)
        elbow = x[:, list(self.elbow_channels)].mean(axis=1)
        exit_r = float(self.grasp_exit)
        motion = (d != UNDECIDED) & (d != REST)
        out = np.empty_like(d)
        last = int(previous)
        moved = last if last != REST else (UNDECIDED if last_motion is None else int(last_motion))
        peak = state.grasp_peak if state is not None else math.nan
        for i in range(d.size):  # the state is the previous decisions: a short sequential pass
            m = int(d[i])
            if last == CLOSE and turned[i]:  # the closing hand met the object: the grip builds
                m = GRASP
            entering = (bool(motion[i]) or m == GRASP) and not (m == GRASP and self.regrasp == "after_motion" and moved == GRASP
                                                and last != GRASP)
            if entering and m != last:
                last = m
                peak = float(elbow[i]) if m == GRASP else math.nan
            elif last != REST and (entering or stay[i, last]):
                if last == GRASP and exit_r > 0:
                    if not math.isfinite(peak):  # a grasp carried in from before: its peak starts here
                        peak = float(elbow[i])
                    if elbow[i] < exit_r * peak:  # the grip's rise is over: a hold (rest)
                        last, peak = REST, math.nan
                    else:
                        peak = max(peak, float(elbow[i]))
            elif m == REST or self.undecided == "rest":
                last, peak = REST, math.nan
            out[i] = last
            if last != REST:
                moved = last
            if last != GRASP:
                peak = math.nan
        if state is not None:
            state.previous = last
            state.last_motion = None if moved == UNDECIDED else moved
            state.grasp_peak = peak
        return out


def onset_lookback(labels: ArrayLike, windows: int = 1, confirm: NDArray[np.bool_] | None = None) -> NDArray[np.int64]:
    """Relabel the rest decisions just before each detected onset with the motion detected.

    Where the decision changes from rest to a motion at window ``i``, the up to ``windows``
    rest decisions immediately before ``i`` (back to the previous non-rest decision) take
    that motion: a movement's first windows change too little to cross the rest extremes,
    so they are called rest until the movement shows. **This uses the future**: window
    ``i - windows`` is only final once window ``i`` is seen, so a live loop applying it
    delays every decision by ``windows`` steps (100 ms each with the paper's windows).
    It is measured as an ablation, not used by any rule set.

    :param labels: (n,) label codes in time order (:data:`LABELS` indices).
    :param windows: how many windows to look back (>= 1).
    :param confirm: optional (n, 4) rule truth per window (e.g. :meth:`ThresholdClassifier.rules`
        at a low gain): a window is relabelled only where the motion's own rule holds on it
        (its slopes already show the movement's pattern), and a close just before a grasp
        onset takes the grasp where the grasp rule holds on it.
    :returns: (n,) relabelled codes (a new array).
    :raises ConfigError: ``windows`` < 1 or labels not 1-D.
    """
    if int(windows) < 1:
        raise ConfigError(f"windows must be >= 1, got {windows!r}")
    src = np.asarray(labels, dtype=np.int64)
    if src.ndim != 1:
        raise ConfigError(f"labels must be 1-D, got shape {src.shape}")
    out = src.copy()
    onsets = np.nonzero((src[1:] != REST) & (src[:-1] == REST))[0] + 1
    for i in onsets:
        j = i - 1
        while j >= max(0, i - int(windows)) and src[j] == REST and (confirm is None or confirm[j, src[i]]):
            out[j] = src[i]
            j -= 1
    if confirm is not None:
        for i in np.nonzero((src[1:] == GRASP) & (src[:-1] == CLOSE))[0] + 1:
            if confirm[i - 1, GRASP]:
                out[i - 1] = GRASP
    return out
