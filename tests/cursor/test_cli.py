"""The cursor commands keep the CLI contract: one JSON object, the named keys, same bytes per seed."""

from __future__ import annotations

import json

import pytest

from handctl.cli import main


def _json(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[dict, str]:
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    return json.loads(out), out


def test_bench_cursor_reports_the_issue_keys(capsys: pytest.CaptureFixture[str]) -> None:
    r, _ = _json(capsys, ["bench", "cursor", "--seed", "0", "--json", "--seconds", "1", "--repeats", "1"])
    assert r["chunked_equals_batch"] is True and set(r["chunk_identical"]) == {"1", "32", "1024"}
    assert r["realtime_factor"] > 0 and r["baseline_sosfilt_realtime_factor"] > 0
    assert r["updates"] == 4  # 1 s at 4 Hz


@pytest.mark.slow
def test_evaluate_json_has_table_i_columns_and_is_repeatable(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["cursor", "evaluate", "--seed", "2", "--grasps", "1", "--targets", "1", "--json"]
    r, first = _json(capsys, argv)
    (g,) = r["grasps"]
    assert {"time_s", "inputs", "timeouts", "mistaken_selections", "success"} <= set(g)
    assert set(r["selection_time_s"]) == set(r["accuracy"]) == {"1", "2", "3", "4"}
    assert r["seed_paper"]["table_i"]["detergent_1"]["time_s"] == 564
    _, second = _json(capsys, argv)
    assert first == second


@pytest.mark.slow
def test_demo_cursor_reaches_a_grasp_on_the_simulated_hand(capsys: pytest.CaptureFixture[str]) -> None:
    r, first = _json(capsys, ["demo", "cursor", "--seed", "1", "--json"])
    assert r["timeline"][-1]["stage"] == "execute" and r["grasp"]["success"]
    assert max(r["hand_closure"].values()) > 0.5
    _, second = _json(capsys, ["demo", "cursor", "--seed", "1", "--json"])
    assert first == second
