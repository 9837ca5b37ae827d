"""The classifier equals its straightforward version bit for bit (``classifier_reference.py``).

The library judges ``aggregation="mean"`` windows on two band means as Python floats
(:mod:`handctl.fmg.band_mean`) and walks the state on lists (:mod:`handctl.fmg.decision`);
the reference evaluates every rule set as whole-array numpy comparisons, as the classifier
did before its speed work. Windows are drawn around the thresholds, including rows that sit
exactly on a limit (a tie decides between ``<=`` and ``<``) and non-finite values, also in a
column no band reads.
"""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.fmg.classifier import DecisionState, ThresholdClassifier

from . import classifier_reference as ref

LAYOUTS = {"session": ((8, 9, 10, 11), tuple(range(8)), 12),
           "shuffled": ((0, 5, 11), (1, 2, 3, 4, 6, 7, 8, 9, 12), 13)}  # column 10 unused


@st.composite
def cases(draw: st.DrawFn) -> dict:  # type: ignore[type-arg]
    wrist, elbow, n_cols = LAYOUTS[draw(st.sampled_from(sorted(LAYOUTS)))]
    params = {"wrist_channels": wrist, "elbow_channels": elbow,
              "k": draw(st.sampled_from([0.5, 1.0, 1.3])),
              "aggregation": draw(st.sampled_from(["mean", "mean", "mean", "all", "any", "majority"])),
              "undecided": draw(st.sampled_from(["hold", "rest"])),
              "priority": tuple(draw(st.permutations(["grasp", "open", "close", "rest"]))),
              "rest_band": draw(st.sampled_from(["one_sided", "two_sided"])),
              "stay_fraction": draw(st.sampled_from([1.0, 0.6, 0.35])),
              "regrasp": draw(st.sampled_from(["any", "after_motion"])),
              "onset": draw(st.sampled_from(["both", "either"])),
              "grasp_exit": draw(st.sampled_from([0.0, 0.15, 0.5])),
              "elbow_stay": draw(st.sampled_from([None, 0.8, 1.5])),
              "elbow_onset": draw(st.sampled_from([None, 1.0, 2.0])),
              "grasp_turn": draw(st.booleans())}
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    rest = rng.normal(0.0, 0.1, (6, n_cols))
    xi_max, xi_min = rest.max(axis=0), rest.min(axis=0)
    k, h = params["k"], params["stay_fraction"]
    gains = [k, h * k, 2.0 * k, 0.8 * k, 1.5 * k]
    n = draw(st.integers(0, 24))
    x = rng.normal(0.0, 0.25, (n, n_cols)) * rng.choice([0.2, 1.0, 3.0], (n, 1))
    for i in range(n):
        kind = rng.integers(0, 8)
        if kind == 0:  # exactly on a limit: the band means tie
            x[i] = rng.choice(gains) * (xi_max if rng.random() < 0.5 else xi_min)
        elif kind == 1:  # one band on a limit, the other anywhere
            cols = list(wrist if rng.random() < 0.5 else elbow)
            x[i, cols] = (rng.choice(gains) * (xi_max if rng.random() < 0.5 else xi_min))[cols]
        elif kind == 2:
            x[i, rng.integers(0, n_cols)] = rng.choice([np.nan, np.inf, -np.inf])
        elif kind == 3 and n_cols == 13:  # only the unused column: the rules decide nothing, the elbow-led ones read on
            x[i, 10] = np.nan
    state = (int(draw(st.integers(0, 3))), draw(st.sampled_from([None, 0, 1, 2, 3])),
             draw(st.sampled_from([math.nan, 0.05, 0.5])))
    return {"params": params, "rest": rest, "x": x, "state": state}


def _pair(case: dict) -> tuple[ThresholdClassifier, ref.ThresholdClassifier]:  # type: ignore[type-arg]
    fast = ThresholdClassifier(**case["params"]).fit(case["rest"])
    slow = ref.ThresholdClassifier(**case["params"]).fit(case["rest"])
    return fast, slow


def _same_state(a: DecisionState, b: ref.DecisionState) -> bool:
    peaks = (a.grasp_peak == b.grasp_peak) or (math.isnan(a.grasp_peak) and math.isnan(b.grasp_peak))
    return a.previous == b.previous and a.last_motion == b.last_motion and peaks


@settings(max_examples=400, deadline=None)
@given(case=cases())
def test_predict_rules_and_decide_equal_the_reference(case: dict) -> None:  # type: ignore[type-arg]
    fast, slow = _pair(case)
    x = case["x"]
    previous, last_motion, peak = case["state"]
    got = fast.predict(x, previous=previous, last_motion=last_motion)
    want = slow.predict(x, previous=previous, last_motion=last_motion)
    assert got.dtype == want.dtype and got.shape == want.shape and np.array_equal(got, want)
    assert np.array_equal(fast.decide(x), slow.decide(x))
    for gain, elbow_gain in ((None, None), (0.6, None), (1.0, 0.6), (0.6, 1.3)):
        assert np.array_equal(fast.rules(x, gain, elbow_gain), slow.rules(x, gain, elbow_gain))
    # a live loop: one window per call, the state carried (peak included)
    s_fast, s_slow = DecisionState(previous, last_motion, peak), ref.DecisionState(previous, last_motion, peak)
    for r in x:
        a, b = fast.predict(r, state=s_fast), slow.predict(r, state=s_slow)
        assert np.array_equal(a, b) and a.dtype == b.dtype
        assert _same_state(s_fast, s_slow)
    assert np.array_equal(fast.predict(x[:0], state=s_fast), slow.predict(x[:0], state=s_slow))
    assert _same_state(s_fast, s_slow)


@settings(max_examples=60, deadline=None)
@given(case=cases(), scale=st.sampled_from([0.5, 2.0]))
def test_changed_parameters_and_thresholds_are_not_served_from_the_cache(case: dict, scale: float) -> None:  # type: ignore[type-arg]
    fast, slow = _pair(case)
    x = case["x"]
    assert np.array_equal(fast.predict(x), slow.predict(x))
    fast.k = slow.k = scale * case["params"]["k"]
    assert np.array_equal(fast.predict(x), slow.predict(x))
    fast.xi_max_ *= scale  # in place: the same array object
    slow.xi_max_ *= scale
    assert np.array_equal(fast.predict(x), slow.predict(x))
    fast.grasp_turn = slow.grasp_turn = not case["params"]["grasp_turn"]
    fast.priority = slow.priority = tuple(reversed(case["params"]["priority"]))
    assert np.array_equal(fast.predict(x), slow.predict(x))


def test_a_window_with_a_gap_outside_both_bands_is_judged_as_the_reference_judges_it() -> None:
    # the rules of such a window decide nothing (its row is not finite), while the elbow-led
    # rules read only the band means, which are finite: the opening is kept, and entered
    wrist, elbow, n_cols = LAYOUTS["shuffled"]
    params = {"wrist_channels": wrist, "elbow_channels": elbow, "undecided": "rest", "stay_fraction": 0.6,
              "regrasp": "after_motion", "onset": "either", "grasp_exit": 0.15, "elbow_stay": 0.8, "elbow_onset": 2.0,
              "grasp_turn": True}
    rest = np.random.default_rng(3).normal(0.0, 0.1, (6, n_cols))
    fast = ThresholdClassifier(**params).fit(rest)  # type: ignore[arg-type]
    slow = ref.ThresholdClassifier(**params).fit(rest)  # type: ignore[arg-type]
    opening = np.zeros(n_cols)
    opening[list(elbow)], opening[list(wrist)] = -1.0, 1.0
    gap = opening.copy()
    gap[10] = np.nan
    x = np.array([opening, gap, gap * 0.2, gap * 0.2])
    assert np.array_equal(fast.predict(x), slow.predict(x))
    assert np.array_equal(fast.predict(x[1:], previous=1), slow.predict(x[1:], previous=1))
    assert list(slow.predict(x[2:], previous=1)) == [1, 1]  # kept by elbow_stay alone
