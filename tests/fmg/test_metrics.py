"""Eq. 13-16 on hand-checked confusions."""

import math

import numpy as np
import pytest

from handctl.errors import ConfigError
from handctl.fmg.metrics import class_scores, confusion, scores


def test_one_vs_rest_counts_and_ratios() -> None:
    truth = [0, 0, 0, 0, 1, 1, 2, 2, 2, 3]
    pred = [0, 0, 0, 1, 1, 0, 2, 2, 3, 3]
    cm = confusion(truth, pred, 4)
    s0 = class_scores(cm, 0)  # TP 3, FP 1 (a 1 called 0), FN 1, TN 5
    assert (s0["tp"], s0["fp"], s0["fn"], s0["tn"]) == (3, 1, 1, 5)
    assert s0["precision"] == pytest.approx(0.75) and s0["recall"] == pytest.approx(0.75)
    assert s0["f1"] == pytest.approx(0.75) and s0["accuracy"] == pytest.approx(0.8)
    s3 = class_scores(cm, 3)  # TP 1, FP 1, FN 0
    assert s3["precision"] == pytest.approx(0.5) and s3["recall"] == 1.0 and s3["f1"] == pytest.approx(2 / 3)
    all_ = scores(truth, pred, ("rest", "open", "close", "grasp"))
    assert all_["overall_accuracy"] == pytest.approx(0.7)
    assert all_["accuracy"] == pytest.approx(np.mean([class_scores(cm, c)["accuracy"] for c in range(4)]))


def test_a_class_never_predicted_has_no_precision_and_zero_f1() -> None:
    s = class_scores(confusion([0, 1, 1], [0, 0, 0], 2), 1)
    assert math.isnan(s["precision"]) and s["recall"] == 0.0 and s["f1"] == 0.0


def test_bad_codes_are_refused() -> None:
    with pytest.raises(ConfigError):
        confusion([0, 4], [0, 1], 4)
    with pytest.raises(ConfigError):
        confusion([0, 1], [0], 4)


def test_mean_one_vs_rest_accuracy_is_one_minus_half_the_error_for_four_classes() -> None:
    # why the docs warn that the paper's 'accuracy' is not the multi-class one
    rng = np.random.default_rng(7)
    truth = rng.integers(0, 4, 500)
    predicted = np.where(rng.random(500) < 0.8, truth, rng.integers(0, 4, 500))
    s = scores(truth, predicted, ("rest", "open", "close", "grasp"))
    error = 1 - s["overall_accuracy"]
    assert 0.1 < error < 0.3
    assert s["accuracy"] == pytest.approx(1 - error / 2)
