"""The four rules of Eq. 7-10, the aggregation of per-sensor comparisons, undecided windows."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from handctl.errors import ConfigError
from handctl.fmg.classifier import CLOSE, GRASP, OPEN, REST, UNDECIDED, ThresholdClassifier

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
