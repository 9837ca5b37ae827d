"""The four rules of Eq. 7-10, the aggregation of per-sensor comparisons, undecided windows."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from handctl.errors import ConfigError
from handctl.fmg.classifier import CLOSE, GRASP, OPEN, REST, UNDECIDED, DecisionState, ThresholdClassifier, onset_lookback

W, E = (4, 5), (0, 1, 2, 3)  # 4 elbow, 2 wrist sensors


def fitted(**kw: object) -> ThresholdClassifier:
    rest = np.array([[0.1] * 6, [-0.1] * 6, [0.05] * 6])
    return ThresholdClassifier(wrist_channels=W, elbow_channels=E, **kw).fit(rest)  # type: ignore[arg-type]


def row(elbow: list[float], wrist: list[float]) -> np.ndarray:
    return np.array([*elbow, *wrist])


def test_init_only_stores_parameters_and_fit_learns_the_rest_extremes() -> None:
    clf = ThresholdClassifier(wrist_channels=W, elbow_channels=E, k=2.0, aggregation="all")
    assert not hasattr(clf, "xi_max_") and clf.get_params()["k"] == 2.0
    rest = np.random.default_rng(0).normal(0, 1, (50, 6))
    assert clf.fit(np.vstack([np.full(6, np.nan), rest])) is clf
    np.testing.assert_array_equal(clf.xi_max_, rest.max(axis=0))
    np.testing.assert_array_equal(clf.xi_min_, rest.min(axis=0))
    assert clf.n_rest_windows_ == 50


@pytest.mark.parametrize("aggregation", ["all", "any", "majority", "mean"])
def test_each_rule_fires_on_its_pattern(aggregation: str) -> None:
    clf = fitted(aggregation=aggregation, undecided="rest")
    rows = np.array([row([0.0] * 4, [0.0] * 2),         # both quiet: rest
                     row([-1.0] * 4, [1.0] * 2),        # elbow falls, wrist rises: open
                     row([1.0] * 4, [-1.0] * 2),        # elbow rises, wrist falls: close
                     row([1.0] * 4, [1.0] * 2)])        # both rise: grasp
    assert list(clf.predict(rows)) == [REST, OPEN, CLOSE, GRASP]


def test_aggregation_decides_a_band_with_one_contrary_sensor() -> None:
    closing = row([1.0, 1.0, 1.0, -0.2], [-1.0, -1.0])  # one elbow sensor over the extensors drops
    got = {a: int(fitted(aggregation=a, undecided="rest").decide(closing[None])[0])
           for a in ("all", "any", "majority", "mean")}
    assert got["all"] == UNDECIDED  # the literal vector reading rejects it
    assert got["majority"] == got["mean"] == CLOSE
    assert got["any"] == CLOSE


def test_any_can_make_two_rules_hold_and_priority_breaks_the_tie() -> None:
    both = row([1.0, -1.0, 0.0, 0.0], [1.0, 0.0])  # elbow has a rise and a fall, wrist rises
    h = fitted(aggregation="any").rules(both[None])[0]
    assert h[OPEN] and h[GRASP] and h[REST]
    assert fitted(aggregation="any").decide(both[None])[0] == GRASP
    assert fitted(aggregation="any", priority=("open", "grasp", "close", "rest")).decide(both[None])[0] == OPEN
    for a in ("all", "majority", "mean"):  # mutually exclusive rules
        assert fitted(aggregation=a).rules(both[None]).sum() <= 1


def test_undecided_windows_hold_the_previous_decision_or_report_rest() -> None:
    only_wrist = row([0.0] * 4, [1.0, 1.0])  # no rule: wrist rises alone
    rows = np.array([row([1.0] * 4, [-1.0] * 2), only_wrist, only_wrist, row([0.0] * 4, [0.0] * 2)])
    assert list(fitted(undecided="hold").predict(rows)) == [CLOSE, CLOSE, CLOSE, REST]
    assert list(fitted(undecided="rest").predict(rows)) == [CLOSE, REST, REST, REST]
    assert list(fitted(undecided="hold").predict(rows[1:2], previous=GRASP)) == [GRASP]


def test_k_scales_the_thresholds() -> None:
    small = row([0.15] * 4, [0.15] * 2)  # above 1 x max (0.1), below 2 x max
    assert fitted(k=1.0).decide(small[None])[0] == GRASP
    assert fitted(k=2.0).decide(small[None])[0] == REST


def test_misuse_raises_config_errors() -> None:
    with pytest.raises(ConfigError, match="not fitted"):
        ThresholdClassifier(wrist_channels=W, elbow_channels=E).rules(np.zeros((1, 6)))
    with pytest.raises(ConfigError, match="aggregation"):
        ThresholdClassifier(wrist_channels=W, elbow_channels=E, aggregation="median").fit(np.zeros((3, 6)))  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="at least 2"):
        ThresholdClassifier(wrist_channels=W, elbow_channels=E).fit(np.zeros((1, 6)))
    with pytest.raises(ConfigError, match="both bands"):
        ThresholdClassifier(wrist_channels=(0,), elbow_channels=(0, 1)).fit(np.zeros((3, 6)))
    with pytest.raises(ConfigError, match="shape"):
        fitted().rules(np.zeros((2, 3)))


def test_for_bands_reads_a_device_layout() -> None:
    clf = ThresholdClassifier.for_bands([0, 0, 1, 0, 1], ("SBe", "SBw"), k=1.2)
    assert tuple(clf.elbow_channels) == (0, 1, 3) and tuple(clf.wrist_channels) == (2, 4) and clf.k == 1.2


@settings(max_examples=200, deadline=None)
@given(rest=arrays(np.float64, (5, 6), elements=st.floats(-2, 2)), live=arrays(np.float64, (8, 6), elements=st.floats(-3, 3)),
       k=st.floats(0.1, 3.0), aggregation=st.sampled_from(["all", "majority", "mean"]))
def test_rules_are_mutually_exclusive_unless_any(rest: np.ndarray, live: np.ndarray, k: float, aggregation: str) -> None:
    clf = ThresholdClassifier(wrist_channels=W, elbow_channels=E, k=k, aggregation=aggregation).fit(rest)  # type: ignore[arg-type]
    assert np.all(clf.rules(live).sum(axis=1) <= 1)


# -- the improved rules (not in the paper): hysteresis, onset on either band, no regrasp --

def minimum_jerk_slopes(n: int, peak: float) -> np.ndarray:
    """Slope of a minimum-jerk move sampled at n window midpoints: 30 tau^2 (1 - tau)^2, scaled to ``peak``."""
    tau = (np.arange(n) + 0.5) / n
    return peak * (30 * tau**2 * (1 - tau) ** 2) / 1.875  # 1.875 = the profile's maximum, at tau = 0.5


def test_hysteresis_keeps_the_decelerating_tail_of_a_movement() -> None:
    # An opening: wrist rises, elbow falls with the minimum-jerk velocity profile, peak 5x the
    # rest extreme (0.1). The paper's rule (k = 1) holds only while the speed exceeds 1/5 of
    # its peak; with h = 0.6 the decision stays "open" down to 0.6/5 of the peak.
    v = minimum_jerk_slopes(20, 0.5)
    rows = np.column_stack([np.outer(-v, np.ones(4)), np.outer(v, np.ones(2))])
    paper = fitted(undecided="rest").predict(rows)
    improved = fitted(undecided="rest", stay_fraction=0.6).predict(rows)
    fast = v > 0.1
    assert np.array_equal(paper == OPEN, fast)
    first = int(np.argmax(fast))
    kept = np.zeros(v.size, dtype=bool)
    kept[first:] = True
    kept[first:] &= np.cumsum(v[first:] <= 0.06) == 0  # open until the speed first drops to h k xi
    assert np.array_equal(improved == OPEN, kept)
    assert (improved == OPEN).sum() > (paper == OPEN).sum()


def test_onset_on_either_band_needs_the_whole_pattern() -> None:
    clf = fitted(undecided="rest", stay_fraction=0.6, onset="either")
    weak_wrist = row([-0.2] * 4, [0.07] * 2)   # elbow past k xi_min, wrist past 0.6 k xi_max: open
    wrong_wrist = row([-0.2] * 4, [-0.07] * 2)  # elbow falls but the wrist falls too: no pattern
    too_weak = row([-0.2] * 4, [0.05] * 2)      # wrist below 0.6 k xi_max
    assert list(clf.predict(np.array([weak_wrist, wrong_wrist, too_weak]), previous=REST)) == [OPEN, REST, REST]
    assert list(fitted(undecided="rest").predict(weak_wrist[None])) == [REST]  # the paper waits for both bands


def test_no_new_grasp_while_holding_until_the_hand_moves() -> None:
    grasp, quiet = row([1.0] * 4, [1.0] * 2), row([0.0] * 4, [0.0] * 2)
    up, down = row([0.3] * 4, [0.3] * 2), row([-0.3] * 4, [-0.3] * 2)  # the held grip's wobble, both bands together
    opening, closing = row([-1.0] * 4, [1.0] * 2), row([1.0] * 4, [-1.0] * 2)
    rows = np.array([closing, grasp, quiet, up, down, up, quiet, opening, quiet, closing, grasp])
    paper = fitted(undecided="rest").predict(rows)
    improved = fitted(undecided="rest", regrasp="after_motion").predict(rows)
    assert list(paper) == [CLOSE, GRASP, REST, GRASP, REST, GRASP, REST, OPEN, REST, CLOSE, GRASP]
    assert list(improved) == [CLOSE, GRASP, REST, REST, REST, REST, REST, OPEN, REST, CLOSE, GRASP]
    # a live loop passes its last motion: a hold that started before this batch is still a hold
    assert list(fitted(regrasp="after_motion").predict(up[None], previous=REST, last_motion=GRASP)) == [REST]


@settings(max_examples=100, deadline=None)
@given(live=arrays(np.float64, (30, 6), elements=st.floats(-0.5, 0.5)), h=st.floats(0.2, 1.0),
       undecided=st.sampled_from(["hold", "rest"]), regrasp=st.sampled_from(["any", "after_motion"]),
       onset=st.sampled_from(["both", "either"]), grasp_exit=st.sampled_from([0.0, 0.15, 0.5]),
       elbow_stay=st.sampled_from([None, 0.5, 0.8]), elbow_onset=st.sampled_from([None, 1.0, 2.0]),
       grasp_turn=st.booleans())
def test_batch_prediction_equals_window_by_window(live: np.ndarray, h: float, undecided: str, regrasp: str,
                                                  onset: str, grasp_exit: float, elbow_stay: float | None,
                                                  elbow_onset: float | None, grasp_turn: bool) -> None:
    clf = fitted(undecided=undecided, stay_fraction=h, regrasp=regrasp, onset=onset, grasp_exit=grasp_exit,
                 elbow_stay=elbow_stay, elbow_onset=elbow_onset, grasp_turn=grasp_turn)
    batch = clf.predict(live)
    state = DecisionState()
    one = [int(clf.predict(r, state=state)[0]) for r in live]
    assert list(batch) == one
    if grasp_exit == 0.0:  # without the grasp's peak, the decisions themselves are the whole state
        previous, last_motion, old = REST, None, []
        for r in live:
            previous = int(clf.predict(r, previous=previous, last_motion=last_motion)[0])
            last_motion = previous if previous != REST else last_motion
            old.append(previous)
        assert old == one


def test_grasp_ends_where_its_rise_stops_not_where_it_sinks_into_the_rest_band() -> None:
    # An isometric rise of a heavy grip: both bands rise with the minimum-jerk speed profile,
    # peak 20x the rest extreme (0.1), then the hold (slopes 0). The rest-based rule (h = 0.6)
    # keeps "grasp" while the speed exceeds 0.06, i.e. 0.3 % of the peak: well into the
    # profile's last, nearly still, windows. Judged against the grasp's own peak (r = 0.15),
    # the grasp ends at the first window below 15 % of the largest speed seen so far.
    v = minimum_jerk_slopes(16, 2.0)
    rows = np.vstack([np.outer(v, np.ones(6)), np.zeros((3, 6))])
    closing = row([1.0] * 4, [-1.0] * 2)
    rows = np.vstack([closing, rows])
    kept = fitted(stay_fraction=0.6, regrasp="after_motion").predict(rows)
    ends = fitted(stay_fraction=0.6, regrasp="after_motion", grasp_exit=0.15).predict(rows)
    speed = np.concatenate([[np.nan], v, np.zeros(3)])
    grasp = speed > 0.1
    first = int(np.argmax(grasp))
    running_peak = np.fmax.accumulate(np.where(np.arange(speed.size) >= first, speed, np.nan))
    below = (np.arange(speed.size) > first) & (speed < 0.15 * running_peak)
    end = int(np.argmax(below))
    assert list(kept[first:]) == [GRASP] * int(np.sum(speed[first:] > 0.06)) + [REST] * int(np.sum(speed[first:] <= 0.06))
    assert list(ends[first:]) == [GRASP] * (end - first) + [REST] * (speed.size - end)
    assert end < first + int(np.sum(speed[first:] > 0.06))  # it ends earlier than the rest band says
    # the hold that follows is not a new grasp (regrasp after_motion), and a new open still is
    wobble = fitted(stay_fraction=0.6, regrasp="after_motion", grasp_exit=0.15).predict(
        np.vstack([rows, row([0.3] * 4, [0.3] * 2), row([-1.0] * 4, [1.0] * 2)]))
    assert list(wobble[-2:]) == [REST, OPEN]


def test_elbow_band_keeps_a_movement_whose_wrist_share_has_sunk_into_noise() -> None:
    # An opening seen mostly by SBe: elbow falls at up to 5x its rest extreme, the wrist rises
    # at only 1.5x its own. The two-band rule (h = 0.6) ends the opening where the wrist speed
    # drops to 0.06; elbow_stay 0.8 keeps it while the elbow still falls faster than 0.08 and
    # the wrist is not falling.
    el, wr = minimum_jerk_slopes(20, 0.5), minimum_jerk_slopes(20, 0.15)
    rows = np.column_stack([np.outer(-el, np.ones(4)), np.outer(wr, np.ones(2))])
    both = fitted(undecided="rest", stay_fraction=0.6).predict(rows)
    strong = fitted(undecided="rest", stay_fraction=0.6, elbow_stay=0.8).predict(rows)
    first = int(np.argmax((el > 0.1) & (wr > 0.1)))
    after = np.arange(el.size) >= first
    two_band = after & (np.cumsum(after & ((el <= 0.06) | (wr <= 0.06))) == 0)
    one_band = after & (np.cumsum(after & ~(((el > 0.06) & (wr > 0.06)) | ((el > 0.08) & (wr > 0)))) == 0)
    assert np.array_equal(both == OPEN, two_band)
    assert np.array_equal(strong == OPEN, one_band)
    assert one_band.sum() > two_band.sum()
    # the wrist moving against the movement ends it: elbow still falling, wrist falling too (a loosening)
    loosen = np.vstack([rows[: first + 2], row([-0.2] * 4, [-0.05] * 2)])
    assert fitted(undecided="rest", stay_fraction=0.6, elbow_stay=0.8).predict(loosen)[-1] == REST


def test_improved_parameters_are_checked() -> None:
    for bad in ({"stay_fraction": 0.0}, {"stay_fraction": 1.5}, {"rest_band": "wide"}, {"regrasp": "never"},
                {"onset": "one"}, {"grasp_exit": 1.0}, {"grasp_exit": -0.1}, {"elbow_stay": 0.0}, {"elbow_onset": -1.0},
                {"grasp_turn": "yes"}):
        with pytest.raises(ConfigError, match=next(iter(bad))):
            fitted(**bad)


def test_two_sided_rest_band_refuses_both_bands_falling() -> None:
    falling = row([-0.5] * 4, [-0.5] * 2)  # e.g. a grip being loosened
    assert fitted().rules(falling[None])[0, REST]
    assert not fitted(rest_band="two_sided").rules(falling[None])[0, REST]


def test_onset_lookback_catches_the_slow_start_of_a_movement() -> None:
    # An opening whose first window is too slow to cross the rest extreme (minimum jerk: the
    # first fifth of the move covers 6 % of the travel), then a hold, a grasp after one rest window.
    v = minimum_jerk_slopes(6, 0.5)
    assert v[0] < 0.1 < v[1]  # window 0 of the move is below the rest extreme, window 1 above it
    rows = np.column_stack([np.outer(-v, np.ones(4)), np.outer(v, np.ones(2))])
    live = fitted(undecided="rest").predict(rows)
    assert live[0] == REST and live[1] == OPEN
    relabelled = onset_lookback(live, 1)
    assert relabelled[0] == OPEN and np.array_equal(relabelled[1:], live[1:])
    # only rest decisions right before an onset change, never a motion, and never further back than asked
    seq = np.array([REST, REST, REST, CLOSE, CLOSE, REST, GRASP, REST, OPEN])
    assert list(onset_lookback(seq, 1)) == [REST, REST, CLOSE, CLOSE, CLOSE, GRASP, GRASP, OPEN, OPEN]
    assert list(onset_lookback(seq, 2)) == [REST, CLOSE, CLOSE, CLOSE, CLOSE, GRASP, GRASP, OPEN, OPEN]
    with pytest.raises(ConfigError, match="windows"):
        onset_lookback(seq, 0)


def test_confirmed_lookback_relabels_only_windows_that_already_show_the_pattern() -> None:
    clf = fitted(stay_fraction=0.6)
    early = row([-0.03] * 4, [0.03] * 2)   # an opening's first window: its pattern at 0.3 of the rest extremes
    fidget = row([0.03] * 4, [0.03] * 2)   # a rest window of another shape just before an opening
    opening, closing = row([-0.3] * 4, [0.3] * 2), row([0.3] * 4, [-0.3] * 2)
    turning = row([0.3] * 4, [0.03] * 2)   # a grasp's first window: elbow rising, the wrist no longer falling
    grasp = row([0.3] * 4, [0.3] * 2)
    quiet = row([0.0] * 4, [0.0] * 2)
    rows = np.array([early, opening, quiet, fidget, opening, quiet, closing, turning, grasp])
    live = clf.predict(rows)
    assert list(live) == [REST, OPEN, REST, REST, OPEN, REST, CLOSE, CLOSE, GRASP]
    confirm = clf.rules(rows, gain=0.2)
    assert list(onset_lookback(live, 1, confirm)) == [OPEN, OPEN, REST, REST, OPEN, REST, CLOSE, GRASP, GRASP]
    # unconfirmed, every rest right before an onset is relabelled, and no close before a grasp
    assert list(onset_lookback(live, 1)) == [OPEN, OPEN, REST, OPEN, OPEN, CLOSE, CLOSE, CLOSE, GRASP]


def test_elbow_band_alone_starts_a_movement_and_a_closing_hand_that_meets_an_object_grasps() -> None:
    clf = fitted(undecided="rest", stay_fraction=0.6, elbow_onset=2.0, grasp_turn=True)
    strong_open = row([-0.25] * 4, [0.01] * 2)    # elbow falls at 2.5x its rest extreme, wrist barely rising
    weak_open = row([-0.15] * 4, [0.01] * 2)      # 1.5x: inside what elbow_onset 2 accepts
    loosening = row([-0.25] * 4, [-0.01] * 2)     # both falling: the wrist is against an opening
    strong_close = row([0.25] * 4, [-0.01] * 2)
    for r, want in ((strong_open, OPEN), (weak_open, REST), (loosening, REST), (strong_close, CLOSE)):
        assert clf.predict(r[None], previous=REST)[0] == want
        assert fitted(undecided="rest", stay_fraction=0.6).predict(r[None], previous=REST)[0] == REST  # both bands needed
    # a closing, then the wrist stops falling while the elbow keeps rising: the object is met
    closing, met = row([0.4] * 4, [-0.3] * 2), row([0.3] * 4, [0.02] * 2)
    assert list(clf.predict(np.array([closing, met]))) == [CLOSE, GRASP]
    assert list(fitted(undecided="rest", stay_fraction=0.6).predict(np.array([closing, met]))) == [CLOSE, REST]
    # the same window after an opening or at rest is no grasp: only a closing hand meets an object
    assert clf.predict(met[None], previous=REST)[0] == REST
