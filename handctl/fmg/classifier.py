"""The threshold classifier of hand motion (SEM Glove paper, sections 3.4, Eq. 4-10).

Thresholds come from slopes recorded while the subject rests for 5 s: per sensor, the
largest and smallest rest slope (Eq. 4-6). A live slope row is then judged by four rules
with the gain ``k`` (Eq. 7-10), ``w`` the wrist band SBw and ``e`` the elbow band SBe::

    rest   H_R:  w <= k xi_w_max  and  e <= k xi_e_max
    open   H_O:  w >  k xi_w_max  and  e <  k xi_e_min
    close  H_C:  w <  k xi_w_min  and  e >  k xi_e_max
    grasp  H_G:  w >  k xi_w_max  and  e >  k xi_e_max

The paper writes each comparison on a per-sensor row vector and does not say how the
per-sensor results combine into one truth value per band. ``aggregation`` makes that
explicit:

* ``"all"``: every sensor of the band satisfies the comparison (the literal reading of a
  vector inequality);
* ``"any"``: at least one sensor does;
* ``"majority"``: more than half of the band's sensors do;
* ``"mean"``: the band-mean slope is compared with the band-mean threshold.

With ``all``, ``majority`` and ``mean`` at most one rule can hold (their comparisons are
complementary or disjoint, given ``k > 0`` and ``xi_min <= xi_max``). With ``any`` two can
(e.g. grasp and rest); ties are broken by ``priority`` (grasp, open, close, rest by default:
a motion the sensors do show beats the absence of one). When **no** rule holds (e.g. only
the wrist band moves), ``undecided`` says what to report: ``"hold"`` repeats the previous
decision (a controller keeps its mode), ``"rest"`` reports rest.

The further parameters are **not** in the paper; with their defaults the classifier is the
paper's (``rules`` ``"paper"`` of :data:`handctl.fmg.session.RULE_SETS`):

* ``rest_band="two_sided"`` reads "the slopes stay within what rest produced" literally,
  ``k xi_min <= slope <= k xi_max`` on both bands, instead of Eq. 7's one-sided
  ``slope <= k xi_max`` (under which both bands *falling*, e.g. the end of an opening or a
  grip being loosened, reads as rest);
* ``stay_fraction`` ``h`` in (0, 1] is hysteresis: a motion (open, close, grasp) is entered
  when its rule holds with gain ``k`` and kept while the same rule holds with the smaller
  gain ``h k``, so the decelerating last part of a movement, whose slopes shrink towards
  the rest band, is not cut off by noise around one threshold (a Schmitt trigger).
  ``h = 1`` is no hysteresis;
* ``regrasp="after_motion"``: a grasp is not entered again before an open or a close has
  been decided since the last one. Once an object is held the hand is static (rest, as the
  paper defines it), but the held grip's force wobble (force fluctuation grows with the
  force produced) moves both bands together, up and down, which the grasp rule alone
  takes for new grasps; a new grasp needs the hand to let go or to move first;
* ``grasp_exit`` r in [0, 1): a grasp ends once the elbow band's mean slope has fallen below
  r times its largest value since the grasp began. An isometric rise ends as smoothly as
  it starts, and a strong grip's slope stays above the rest extremes well into the hold
  that follows; judged against the grasp's own peak, its end is found where the force
  stops rising, whatever the object's weight (0: off, the paper);
* ``elbow_stay`` s: an opening or a closing is also kept while the elbow band alone is still
  past ``s k xi`` in the movement's direction and the wrist band does not move against it
  (open: wrist slope > 0; close: < 0). SBe over the muscle bellies carries most of the
  movement, so the last part of a movement is still plain on it when SBw's share has sunk
  into its noise (``None``: off, the paper);
* ``elbow_onset`` g: an opening or a closing is also entered on the elbow band alone when it
  is past ``g k xi`` (g > 1: well outside its rest extremes) and the wrist band does not move
  against it, for the same reason: the first windows of a movement show on SBe first;
* ``grasp_turn``: from a closing, a grasp is entered as soon as the wrist band stops falling
  while the elbow band still rises past ``k xi_max``: the fingers have met the object
  (isotonic flexion, which pulls SBw down, is over) and the grip force is building (section
  2.1), before the wrist has risen past its own rest extreme.

Decisions are made window by window from the current slopes and a small state (the
previous decision, the last motion, the grasp's peak elbow slope: :class:`DecisionState`),
so :meth:`predict` on a batch equals calling it row by row with one ``state``.
"""

from __future__ import annotations

import operator
from collections.abc import Sequence
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError
from .band_mean import BandMeans
from .decision import CLOSE, GRASP, LABELS, OPEN, REST, UNDECIDED, DecisionState, carry, settle

__all__ = ["LABELS", "REST", "OPEN", "CLOSE", "GRASP", "UNDECIDED", "AGGREGATIONS", "REST_BANDS", "DecisionState",
           "ThresholdClassifier", "onset_lookback"]

AGGREGATIONS = ("all", "any", "majority", "mean")
Aggregation = Literal["all", "any", "majority", "mean"]
REST_BANDS = ("one_sided", "two_sided")
#: the comparison of each rule's operator (elementwise on arrays, as ``x <= limit`` etc.)
_OPS = {"<=": operator.le, ">=": operator.ge, ">": operator.gt, "<": operator.lt}
RestBand = Literal["one_sided", "two_sided"]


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

    def _band(self, passed: NDArray[np.bool_], cols: list[int]) -> NDArray[np.bool_]:
        """A band's truth from its per-sensor comparisons (``all``, ``any``, ``majority``)."""
        if self.aggregation == "all":
            return np.asarray(passed[:, cols].all(axis=1), dtype=bool)
        if self.aggregation == "any":
            return np.asarray(passed[:, cols].any(axis=1), dtype=bool)
        return passed[:, cols].sum(axis=1) * 2 > len(cols)

    def _compare(self, x: NDArray[np.float64], cols: list[int], op: str,
                 limit: NDArray[np.float64]) -> NDArray[np.bool_]:
        """A band's truth of ``x op limit`` (per sensor, then aggregated over ``cols``)."""
        return self._band(np.asarray(_OPS[op](x, limit)), cols)

    def _prepared(self) -> BandMeans | None:
        """Check the classifier once per parameter set; the ``mean`` aggregation's limits.

        :raises ConfigError: before :meth:`fit` or for bad parameters.
        """
        if not hasattr(self, "xi_max_"):
            raise ConfigError("ThresholdClassifier is not fitted: call fit(rest_slopes) first")
        key = (tuple(self.wrist_channels), tuple(self.elbow_channels), self.k, self.aggregation, self.undecided,
               tuple(self.priority), self.rest_band, self.stay_fraction, self.regrasp, self.onset, self.grasp_exit,
               self.elbow_stay, self.elbow_onset, self.grasp_turn, type(self.grasp_turn),
               np.asarray(self.xi_max_).tobytes(), np.asarray(self.xi_min_).tobytes())
        cached = self.__dict__.get("_prepared_for")
        if cached is None or cached[0] != key:
            self._check()
            means = BandMeans(self) if self.aggregation == "mean" else None
            cached = self._prepared_for = (key, means)
        return cached[1]

    def rules(self, slopes: ArrayLike, gain: float | None = None, elbow_gain: float | None = None) -> NDArray[np.bool_]:
        """(n, 4) truth of H_R, H_O, H_C, H_G (columns in :data:`LABELS` order).

        :param gain: threshold gain (default ``k``; hysteresis evaluates ``stay_fraction * k``).
        :param elbow_gain: the elbow band's gain when it differs from the wrist band's (default ``gain``).
        :raises ConfigError: before :meth:`fit` or for a wrong shape.
        """
        means = self._prepared()
        x = self._rows(slopes)
        g = float(self.k if gain is None else gain)
        ge = g if elbow_gain is None else float(elbow_gain)
        if means is not None:
            h_r, h_o, h_c, h_g = means.rules_arrays(*means.of(x), g, ge)
        else:
            scale = np.full(self.xi_max_.shape, g)
            scale[list(self.elbow_channels)] = ge
            hi, lo = scale * self.xi_max_, scale * self.xi_min_
            w, e = list(self.wrist_channels), list(self.elbow_channels)

            h_r = self._compare(x, w, "<=", hi) & self._compare(x, e, "<=", hi)
            if self.rest_band == "two_sided":
                h_r &= self._compare(x, w, ">=", lo) & self._compare(x, e, ">=", lo)
            h_o = self._compare(x, w, ">", hi) & self._compare(x, e, "<", lo)
            h_c = self._compare(x, w, "<", lo) & self._compare(x, e, ">", hi)
            h_g = self._compare(x, w, ">", hi) & self._compare(x, e, ">", hi)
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

    def _plain(self) -> bool:
        """Whether every parameter beyond the paper's is off (no state beyond the last decision)."""
        return (float(self.stay_fraction) >= 1.0 and self.regrasp == "any" and self.onset == "both"
                and float(self.grasp_exit) == 0.0 and self.elbow_stay is None and self.elbow_onset is None
                and not self.grasp_turn)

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
        :raises ConfigError: before :meth:`fit`, for bad parameters or a wrong shape.
        """
        means = self._prepared()
        if state is not None:
            previous, last_motion = state.previous, state.last_motion
        x = self._rows(slopes)
        if means is not None:
            return means.predict(x, int(previous), last_motion, state)
        d = self._first(self.rules(x))
        if self._plain():
            if self.undecided == "rest":
                out = np.where(d == UNDECIDED, REST, d).astype(np.int64)
            else:
                # Forward-fill: each undecided row takes the last decided one before it.
                idx = np.where(d != UNDECIDED, np.arange(d.size), -1)
                last_idx = np.maximum.accumulate(idx) if d.size else idx
                out = np.where(last_idx >= 0, d[np.maximum(last_idx, 0)], int(previous)).astype(np.int64)
            settle(state, out)
            return out
        k, hk = float(self.k), float(self.stay_fraction) * float(self.k)
        stay = self.rules(x, gain=hk)
        if self.onset == "either":  # one band past k xi, the other past h k xi, same pattern
            h = self.rules(x, gain=k, elbow_gain=hk) | self.rules(x, gain=hk, elbow_gain=k)
            h[:, REST] = False
            d = np.where((d == UNDECIDED) | (d == REST), np.where(h.any(axis=1), self._first(h), d), d)
        w, e = list(self.wrist_channels), list(self.elbow_channels)
        zero = np.zeros(self.xi_max_.shape)

        def elbow_led(g: float) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:  # SBe past g xi, SBw not against
            opening = self._compare(x, e, "<", g * self.xi_min_) & self._compare(x, w, ">", zero)
            closing = self._compare(x, e, ">", g * self.xi_max_) & self._compare(x, w, "<", zero)
            return opening, closing

        if self.elbow_onset is not None:
            opening, closing = elbow_led(float(self.elbow_onset) * k)
            free = (d == UNDECIDED) | (d == REST)
            d = np.where(free & opening, OPEN, np.where(free & closing, CLOSE, d))
        if self.elbow_stay is not None:
            opening, closing = elbow_led(float(self.elbow_stay) * k)
            stay[:, OPEN] |= opening
            stay[:, CLOSE] |= closing
        if self.grasp_turn:
            turned = self._compare(x, e, ">", k * self.xi_max_) & self._compare(x, w, ">", zero)
        else:
            turned = np.zeros(d.size, bool)
        elbow = x[:, e].mean(axis=1)
        return np.asarray(carry(d.tolist(), stay.tolist(), turned.tolist(), elbow.tolist(), previous=int(previous),
                                last_motion=last_motion, state=state, regrasp_after_motion=self.regrasp == "after_motion",
                                grasp_exit=float(self.grasp_exit), undecided_rest=self.undecided == "rest"),
                          dtype=np.int64)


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
