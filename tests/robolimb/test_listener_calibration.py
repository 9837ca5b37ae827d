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


def test_calibration_survives_the_thumbs_bursts_at_rest() -> None:
    # seed 9 of the thesis profile: a burst on the resting thumb starts as an opening ends, so
    # with the current-only rule the motion did not end inside its window and nothing was measured
    from handctl.cli.experiments.robolimb_listener import _in_process
    from handctl.sim.robolimb.profile import profile

    prof = profile("thesis")
    host, firmware, clock, _ = _in_process(9, prof.unit_variation, prof.speed_jitter)
    firmware.faults.spurious_digits = set(prof.spurious_digits)
    firmware.faults.spurious_rate_hz = prof.spurious_rate_hz
    firmware.faults.delay_jitter_s, firmware.faults.drop_rate = prof.feedback_lag_s, prof.drop_rate
    firmware.battery_droop_per_h, firmware.load_slowdown, firmware.coast_s = (prof.battery_droop_per_h,
                                                                              prof.load_slowdown, prof.coast_s)
    firmware.contact_stall_s = prof.contact_stall_s
    cal = calibrate_hand(host, clock=clock, digits=["thumb"], repeats=3)
    open_s, close_s = firmware.travel_s["thumb"]
    # within the 5 % per-motion speed variation of the true times (plus the ~1 % end-of-travel delay)
    assert abs(cal.digits["thumb"].open_s / open_s - 1.0) < 0.12
    assert abs(cal.digits["thumb"].close_s / close_s - 1.0) < 0.12
