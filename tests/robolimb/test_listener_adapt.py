"""The listener's optional online re-estimation of full-travel times (``adapt_rate``)."""

from __future__ import annotations

import pytest

from handctl.listener import CurrentListener, ListenerCalibration

P = 0.02  # feedback period, s


def feed(listener: CurrentListener, t: float, moving: int, stall: int, status: int, stall_status: int) -> float:
    """``moving`` samples driving freely, ``stall`` samples pushing on an end stop, then rest; returns the time after."""
    for k in range(moving):
        listener.update("index", t + k * P, status, 0.03)
    t += moving * P
    for k in range(stall):
        listener.update("index", t + k * P, stall_status, 0.15)
    t += stall * P
    for k in range(5):
        listener.update("index", t + k * P, 0, 0.0)
    return t + 5 * P


def test_partial_closes_from_the_open_stop_into_the_closed_stop_measure_the_close_time() -> None:
    cal = ListenerCalibration.nominal()  # index close 1.02 s (Table 3.2)
    listener = CurrentListener(cal, adapt_rate=0.5)
    t = 0.0
    # starts open (anchored at 0); 0.4 s + 0.56 s of free closing then a stall: 0.96 s in all
    t = feed(listener, t, 20, 0, 1, 1)
    t = feed(listener, t, 28, 10, 1, 3)
    open_s, close_s = listener.times["index"]
    assert close_s == pytest.approx(1.02 + 0.5 * (0.96 - 1.02), abs=1e-6)
    assert open_s == cal.digits["index"].open_s
    # the same from an unknown start (a non-stalled open in between) is not a measurement
    t = feed(listener, t, 10, 0, 2, 2)
    t = feed(listener, t, 40, 10, 1, 3)
    assert listener.times["index"][1] == pytest.approx(close_s)


def test_a_measurement_far_from_the_current_time_is_ignored_and_rate_zero_never_adapts() -> None:
    cal = ListenerCalibration.nominal()
    for rate in (0.0, 0.5):
        listener = CurrentListener(cal, adapt_rate=rate)
        feed(listener, 0.0, 30, 10, 1, 3)  # 0.6 s to a closing stall: an obstacle, not a 40 % speed change
        assert listener.times["index"] == (cal.digits["index"].open_s, cal.digits["index"].close_s)
