"""The bus-cost figures the proximity bench reports."""

from __future__ import annotations

from handctl.cli.experiments.vl6180x_wire import wire_bench_figures
from handctl.drivers.vl6180x.buscost import frame_cost


def test_continuous_frames_cost_far_less_wire_than_single_shots():
    r = wire_bench_figures(seed=0)
    # 16 x (status block, range, clear), plus a second status read for a sensor whose
    # sample completes just after its turn
    assert 48 <= r["transactions_per_frame"] <= 52
    split = frame_cost("handctl_split")["wire_us"]
    assert split <= r["wire_us_per_frame"] <= split + 4 * 165
    assert r["wire_us_per_frame"] < 0.6 * r["wire_us_per_frame_single_shot"]
    assert r["wire_us_per_frame"] < r["wire_us_per_frame_floor_adafruit"]
    # the sensor, not the bus, bounds the rate: 20 ms frames vs ~16 x 10 ms one by one
    assert abs(r["wire_frame_period_ms"] - 20.0) < 1e-6
    assert r["wire_frame_period_ms_single_shot"] > 16 * 8.0
    assert wire_bench_figures(seed=0) == r
