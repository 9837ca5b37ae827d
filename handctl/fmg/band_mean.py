"""The ``mean`` aggregation of :class:`~handctl.fmg.classifier.ThresholdClassifier`, window by window on floats.

With ``aggregation="mean"`` (both rule sets of :data:`handctl.fmg.session.RULE_SETS`) a
window's rules only read two numbers, its band-mean wrist and elbow slopes, and compare each
with a band-mean limit that depends on the gains alone. A live loop classifies one window
at a time, and there the whole-array form of the rules (a dozen numpy calls per rule set,
four rule sets per window with the improved rules) costs far more than the arithmetic.

Here the band means are numpy's ``mean`` over the same rows and columns as the whole-array
rules take (so the same bits), the limits are computed once per gain pair exactly as those
rules build them (``gain * xi`` per sensor, then the band's mean), and each comparison of two
floats is the one numpy makes elementwise: every decision equals the straightforward
version's (kept in ``tests/fmg/classifier_reference.py`` and compared on random windows,
parameters and states), while a one-window call costs a few numpy calls.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .decision import CLOSE, LABELS, OPEN, REST, UNDECIDED, DecisionState, carry, settle

if TYPE_CHECKING:
    from .classifier import ThresholdClassifier

__all__ = ["BandMeans"]


class BandMeans:
    """The rules of one classifier on band means: its channels, thresholds and parameters as they
    are now (:meth:`ThresholdClassifier._prepared` builds a new one when any of them changes)."""

    def __init__(self, clf: ThresholdClassifier) -> None:
        self.w, self.e = list(clf.wrist_channels), list(clf.elbow_channels)
        self.n_w, self.n_e = len(self.w), len(self.e)
        self._wi, self._ei = np.asarray(self.w, dtype=np.intp), np.asarray(self.e, dtype=np.intp)  # fancy indexing
        self.xi_max, self.xi_min = clf.xi_max_, clf.xi_min_
        self.two_sided = clf.rest_band == "two_sided"
        self.order = tuple(LABELS.index(name) for name in clf.priority)
        self._limits: dict[tuple[float, float], tuple[float, float, float, float]] = {}
        k = float(clf.k)
        hk = float(clf.stay_fraction) * k
        self.base = self.limits(k, k)
        self.plain = clf._plain()
        self.hold = clf.undecided == "hold"
        self.undecided_rest = clf.undecided == "rest"
        self.low = self.limits(hk, hk)
        self.either = clf.onset == "either"
        self.wrist_k, self.elbow_k = (self.limits(k, hk), self.limits(hk, k)) if self.either else (self.base, self.base)
        self.onset = None if clf.elbow_onset is None else self.elbow_limits(float(clf.elbow_onset) * k)
        self.keep = None if clf.elbow_stay is None else self.elbow_limits(float(clf.elbow_stay) * k)
        self.turn = bool(clf.grasp_turn)
        self.regrasp_after_motion = clf.regrasp == "after_motion"
        self.grasp_exit = float(clf.grasp_exit)

    def of(self, x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(n,) band-mean wrist and elbow slopes of the rows of ``x``.

        numpy's ``mean`` is this sum and this division (``np.add.reduce`` over the axis, then
        ``true_divide`` by the count), without its Python-level bookkeeping.
        """
        return np.add.reduce(x[:, self._wi], axis=1) / self.n_w, np.add.reduce(x[:, self._ei], axis=1) / self.n_e

    def limits(self, g: float, ge: float) -> tuple[float, float, float, float]:
        """Band-mean limits ``(hi_w, hi_e, lo_w, lo_e)`` of the rules with gain ``g`` (wrist) and ``ge`` (elbow)."""
        hit = self._limits.get((g, ge))
        if hit is None:
            scale = np.full(self.xi_max.shape, g)
            scale[self.e] = ge
            hi, lo = scale * self.xi_max, scale * self.xi_min
            hit = self._limits[(g, ge)] = (float(hi[self.w].mean()), float(hi[self.e].mean()),
                                           float(lo[self.w].mean()), float(lo[self.e].mean()))
        return hit

    def elbow_limits(self, g: float) -> tuple[float, float]:
        """Band-mean elbow limits ``(lo, hi)`` of the elbow-led rules at ``g`` xi (as ``(g * xi)[e].mean()``)."""
        return float((g * self.xi_min)[self.e].mean()), float((g * self.xi_max)[self.e].mean())

    def rules_arrays(self, wm: NDArray[np.float64], em: NDArray[np.float64], g: float,
                     ge: float) -> tuple[NDArray[np.bool_], ...]:
        """H_R, H_O, H_C, H_G of every row (the finite-row mask not applied)."""
        hw, he, lw, le = self.limits(g, ge)
        h_r = (wm <= hw) & (em <= he)
        if self.two_sided:
            h_r &= (wm >= lw) & (em >= le)
        return h_r, (wm > hw) & (em < le), (wm < lw) & (em > he), (wm > hw) & (em > he)

    def rules(self, wm: float, em: float, lim: tuple[float, float, float, float]) -> tuple[bool, bool, bool, bool]:
        """H_R, H_O, H_C, H_G of one window with finite slopes."""
        hw, he, lw, le = lim
        rest = wm <= hw and em <= he and (not self.two_sided or (wm >= lw and em >= le))
        return rest, wm > hw and em < le, wm < lw and em > he, wm > hw and em > he

    def first(self, h: Sequence[bool]) -> int:
        """The first label by priority whose rule holds (:data:`UNDECIDED`: none)."""
        for code in self.order:
            if h[code]:
                return code
        return UNDECIDED

    def predict(self, x: NDArray[np.float64], previous: int, last_motion: int | None,
                state: DecisionState | None) -> NDArray[np.int64]:
        """:meth:`ThresholdClassifier.predict` of the rows of ``x`` ((n, C), finite or not)."""
        wm_a, em_a = self.of(x)
        wms, ems = wm_a.tolist(), em_a.tolist()
        if x.shape[0] == 1:  # a live window: a sum of finite values is finite (an overflow gets the exact check)
            total = sum(x[0].tolist())
            finite = [total - total == 0.0 or bool(np.isfinite(x).all())]
        else:
            finite = np.isfinite(x).all(axis=1).tolist()  # type: ignore[assignment]
        base, rules, first = self.base, self.rules, self.first
        if self.plain:
            hold = self.hold
            out, last = [], previous
            for wm, em, ok in zip(wms, ems, finite):
                d = first(rules(wm, em, base)) if ok else UNDECIDED
                if d != UNDECIDED:
                    last = d
                out.append(last if hold else (REST if d == UNDECIDED else d))
            settle(state, out)
            return np.asarray(out, dtype=np.int64)
        low, either, wrist_k, elbow_k = self.low, self.either, self.wrist_k, self.elbow_k
        onset, keep, turn = self.onset, self.keep, self.turn
        never = (False, False, False, False)
        ds: list[int] = []
        stays: list[Sequence[bool]] = []
        turned: list[bool] = []
        for wm, em, ok in zip(wms, ems, finite):
            d = first(rules(wm, em, base)) if ok else UNDECIDED
            stay: Sequence[bool] = rules(wm, em, low) if ok else never
            if either and ok and (d == UNDECIDED or d == REST):  # one band past k xi, the other past h k xi
                a, b = rules(wm, em, wrist_k), rules(wm, em, elbow_k)
                if a[1] or b[1] or a[2] or b[2] or a[3] or b[3]:
                    d = first((False, a[1] or b[1], a[2] or b[2], a[3] or b[3]))
            # the elbow-led rules read the band means alone (no finite-row mask, as the array rules)
            if onset is not None and (d == UNDECIDED or d == REST):
                if em < onset[0] and wm > 0.0:
                    d = OPEN
                elif em > onset[1] and wm < 0.0:
                    d = CLOSE
            if keep is not None:
                stay = (stay[0], stay[1] or (em < keep[0] and wm > 0.0), stay[2] or (em > keep[1] and wm < 0.0), stay[3])
            ds.append(d)
            stays.append(stay)
            turned.append(turn and em > base[1] and wm > 0.0)
        return np.asarray(carry(ds, stays, turned, ems, previous=previous, last_motion=last_motion, state=state,
                                regrasp_after_motion=self.regrasp_after_motion, grasp_exit=self.grasp_exit,
                                undecided_rest=self.undecided_rest), dtype=np.int64)
