"""The tracking listener (``CurrentListener.tracking``): a hand whose speed changes after
calibration. Every check runs on feedback traces built here from a speed set by the test
(the digit moves for full-travel time / speed, then pushes on its end stop), so the
expected times and closures are the test's own set-up, not the listener's output."""

from __future__ import annotations

import numpy as np
import pytest

from handctl.listener import CurrentListener, ListenerCalibration
from handctl.robolimb_listener import SPEED_TRACKING, TravelTimeFilter
from handctl.robolimb_table import TRAVEL_S

from .traces import P, feed_motion

OTHERS = ("thumb", "middle", "ring", "little", "rotator")


def feed(listener: CurrentListener, t: float, digit: str, moving: int, stall: int, closing: bool) -> float:
    """``moving`` samples at running current, ``stall`` at blocked current, then 5 at rest."""
    status, stalled = (1, 3) if closing else (2, 4)
    return feed_motion(listener, t, digit, moving, stall, status, stalled)


def full_runs(listener: CurrentListener, t: float, speed: float, cycles: int, rng: np.random.Generator,
              jitter: float = 0.0) -> float:
    """Close and open every digit but the index end stop to end stop at ``speed`` x the
    Table 3.2 speed (each motion's speed also jittered by ``jitter`` relative s.d.)."""
    for _ in range(cycles):
        for d in OTHERS:
            open_s, close_s = TRAVEL_S[d]
            for closing, full in ((True, close_s), (False, open_s)):
                k = speed * (1.0 + jitter * float(rng.standard_normal()))
                t = feed(listener, t, d, round(full / k / P), 5, closing)
    return t


def test_a_fifteen_percent_slower_hand_is_followed_on_a_digit_that_never_reaches_a_stop() -> None:
    rng = np.random.default_rng(11)
    tracking = CurrentListener.tracking(ListenerCalibration.nominal())
    adaptive = CurrentListener.adaptive(ListenerCalibration.nominal())
    for listener in (tracking, adaptive):
        t = full_runs(listener, 0.0, 0.85, 4, rng)  # a weaker battery after calibration: 15 % slower
        # then the index, which has not moved since calibration, closes 0.4 s from the open stop
        feed(listener, t, "index", 20, 0, True)
    truth = 0.4 * 0.85 / TRAVEL_S["index"][1]  # 0.333: it covers 85 % of the calibrated distance
    assert tracking.closure("index") == pytest.approx(truth, abs=0.01)
    assert adaptive.closure("index") == pytest.approx(0.4 / TRAVEL_S["index"][1], abs=0.01)  # 0.392: 15 % long
    for d in OTHERS:
        assert tracking.times[d][1] == pytest.approx(TRAVEL_S[d][1] / 0.85, rel=0.02)


def test_run_to_run_speed_variation_alone_is_no_step_change() -> None:
    rng = np.random.default_rng(4)
    listener = CurrentListener.tracking(ListenerCalibration.nominal())
    full_runs(listener, 0.0, 1.0, 30, rng, jitter=0.06)  # 300 runs, 6 % s.d. each, no change
    assert listener._filter is not None and listener._filter.changes == []
    # the walk follows the last few runs' noise (the digits together: they share the walk), not away from the truth
    rel = [listener.times[d][k] / TRAVEL_S[d][k] - 1.0 for d in OTHERS for k in (0, 1)]
    assert abs(float(np.mean(rel))) < 0.04 and max(abs(r) for r in rel) < 0.08


def test_the_common_walk_carries_a_slow_battery_sag_to_a_digit_that_is_never_measured() -> None:
    times = {"thumb": (1.0, 1.0), "index": (1.0, 1.0)}
    f = TravelTimeFilter(times, **{**SPEED_TRACKING, "change_runs": 0})
    still = TravelTimeFilter(times)
    rng = np.random.default_rng(2)
    for k in range(300):  # one thumb run every 6 s for half an hour, speed sagging to -4 %
        t = 6.0 * k
        speed = 1.0 - 0.04 * t / 1800.0
        run = 1.0 / speed * (1.0 + 0.02 * float(rng.standard_normal()))
        for filt in (f, still):
            filt.observe("thumb", k % 2 == 0, run, 0, t=t)
    assert f.times("thumb")[1] == pytest.approx(1.0 / 0.96, abs=0.01)
    # the index moved with the thumb's times (same battery); without the walk it stays put
    assert f.times("index")[1] == pytest.approx(1.0 / 0.96, abs=0.015)
    assert still.times("index")[1] == pytest.approx(1.0, abs=1e-9)


def test_the_load_slowdown_is_learned_from_runs_made_while_other_digits_move() -> None:
    f = TravelTimeFilter({"ring": (0.9, 0.9)}, **{**SPEED_TRACKING, "change_runs": 0})
    rng = np.random.default_rng(9)
    k_true = 0.03  # 3 % slower per other digit drawing current
    for i in range(300):
        others = int(rng.integers(0, 5))
        run = 0.9 / (1.0 - k_true * others) * (1.0 + 0.01 * float(rng.standard_normal()))
        f.observe("ring", True, run, 0, t=2.0 * i, load_s=run * others)
    assert f.load_slowdown == pytest.approx(k_true, abs=0.004)
    assert f.times("ring")[1] == pytest.approx(0.9, rel=0.01)


def test_listener_load_is_the_mean_number_of_other_digits_drawing_current() -> None:
    listener = CurrentListener.tracking(ListenerCalibration.nominal())
    # the thumb draws current from 0 to 0.4 s, the index from 0.2 to 0.6 s: the index's
    # motion overlaps the thumb for half its length
    for k in range(40):
        t = k * P
        listener.update("thumb", t, 1 if t < 0.4 - 1e-9 else 0, 0.03 if t < 0.4 - 1e-9 else 0.0)
        on = 0.2 - 1e-9 <= t < 0.6 - 1e-9
        listener.update("index", t, 1 if on else 0, 0.03 if on else 0.0)
    index_motion = [e for e in listener.estimates if e.digit == "index"][-1].segment
    assert listener._load_of(index_motion) == pytest.approx(0.5, abs=1e-9)


def test_an_opening_into_the_open_stop_resets_the_estimate_whatever_it_drifted_to() -> None:
    rng = np.random.default_rng(1)
    listener = CurrentListener.tracking(ListenerCalibration.nominal())
    t = full_runs(listener, 0.0, 1.0, 1, rng)
    for _ in range(5):  # partial closes and opens of a digit 10 % faster than calibrated
        t = feed(listener, t, "middle", round(0.3 / 1.1 / P), 0, True)
        t = feed(listener, t, "middle", round(0.1 / 1.1 / P), 0, False)
    drifted = listener.closure("middle")
    assert drifted > 0.5
    feed(listener, t, "middle", round(1.0 / P), 5, False)  # an opening that pushes on the open stop
    assert listener.closure("middle") == 0.0
