"""The bench's wire figures: the real driver on the simulated bus, every procedure in one run."""

from __future__ import annotations

import pytest

from handctl.cli.experiments.vl6180x_wire import wire_bench_figures
from handctl.drivers.vl6180x.buscost import frame_cost


@pytest.fixture(scope="module")
def figures():
    return wire_bench_figures(seed=0)


def test_polled_and_interrupt_frames_meet_the_issue_targets(figures):
    r = figures
    # protocol notes' floors: 5.4 ms polled (0x04F + range + clear), 3.4 ms with GPIO1 ready
    assert r["wire_us_per_frame"] == pytest.approx(frame_cost("continuous_status_range_clear")["wire_us"])
    assert r["wire_us_per_frame_irq"] == pytest.approx(frame_cost("interrupt_pin_range_clear")["wire_us"])
    assert r["wire_us_per_frame"] <= r["wire_target_us_per_frame"] == 5400
    assert r["wire_us_per_frame_irq"] <= r["wire_target_us_per_frame_irq"] == 3700
    assert (r["transactions_per_frame"], r["transactions_per_frame_irq"]) == (48, 32)


def test_no_procedure_loses_samples_and_the_old_one_costs_more(figures):
    r = figures
    assert all(r[f"dropped_per_frame{k}"] == 0 for k in ("", "_irq", "_old", "_mux", "_mux_irq", "_mux_old"))
    split = frame_cost("handctl_split")["wire_us"]
    assert split <= r["wire_us_per_frame_old"] <= split + 4 * 165  # + a few re-polls
    assert r["wire_ratio_old_to_new"] > 1.1 and r["wire_ratio_old_to_irq"] > 1.7
    assert r["wire_us_per_frame_mux"] < r["wire_us_per_frame_mux_old"]


def test_single_shots_through_the_public_calls_cost_more_wire_and_time(figures):
    r = figures
    assert r["wire_us_per_frame"] < 0.6 * r["wire_us_per_frame_single_shot"]
    assert r["wire_us_per_frame"] < r["wire_us_per_frame_floor_adafruit"]
    # 16 measurements of ~8-12 ms in sequence vs all 16 in parallel every 20 ms
    assert r["wire_frame_period_ms_single_shot"] > 6 * r["wire_frame_period_ms"]
