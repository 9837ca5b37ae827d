"""The calibration's averaging of repeated motions and the evaluation's calibration-error report."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from handctl.cli.experiments.robolimb_listener import run_listener_experiment
from handctl.errors import ConfigError
from handctl.listener import calibrate_hand
from handctl.listener.calibration import _average


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.5, 2.0), min_size=1, max_size=40))
def test_trimmed_average_is_scipys_trim_mean_of_a_quarter(values: list[float]) -> None:
    # scipy cuts int(0.25 * n) values from each end, as the calibration means to
    assert _average(values, "trimmed") == pytest.approx(float(stats.trim_mean(values, 0.25)), rel=1e-12)
    assert _average(values, "median") == pytest.approx(float(np.median(values)), rel=1e-12)


def test_trimmed_average_ignores_one_outlier_in_eight() -> None:
    times = [1.00, 1.01, 0.99, 1.02, 0.98, 1.00, 1.01, 3.0]  # one motion whose stop was missed
    assert abs(_average(times, "trimmed") - 1.0) < 0.01


def test_unknown_average_is_refused() -> None:
    with pytest.raises(ConfigError, match="average"):
        calibrate_hand(object(), clock=object(), average="mode")  # type: ignore[arg-type]


def test_evaluation_reports_the_calibration_against_the_units_true_times() -> None:
    r = run_listener_experiment(2, seed=7, emulation="thesis", listener="adaptive", calibration_repeats=2,
                                calibration_average="trimmed")
    err = r["calibration_error"]
    assert err["repeats"] == 2 and err["average"] == "trimmed"
    cal, true = r["calibration"]["index"], r["true_travel_s"]["index"]
    assert err["index_rel"]["close"] == pytest.approx(cal["close_s"] / true["close_s"] - 1.0)
    assert err["index_rel"]["open"] == pytest.approx(cal["open_s"] / true["open_s"] - 1.0)
    assert err["max_abs_rel"] >= abs(err["index_rel"]["close"])
