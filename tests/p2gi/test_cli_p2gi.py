"""``handctl p2gi evaluate``: one JSON object, the same bytes per seed but for wall-clock keys."""

from __future__ import annotations

import json

import pytest

from handctl.cli import main

WALL = ("decision_latency_ms_p50", "decision_latency_ms_p99")


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> dict[str, object]:
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    data = json.loads(out)
    assert isinstance(data, dict)
    return data


def test_evaluate_json_keys_and_determinism(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["p2gi", "evaluate", "--object", "MS", "--posture", "power", "--trials", "1", "--seed", "3", "--json"]
    a, b = _run(argv, capsys), _run(argv, capsys)
    for key in ("posture_accuracy", "size_rmse_mm", "offset_rmse_mm", "task_success"):
        assert key in a["overall"]  # type: ignore[operator]
        assert key in a["tasks"]["MS/power"]  # type: ignore[index]
    assert all(k in a for k in WALL) and "task_success" in a["metric_definitions"]  # type: ignore[operator]
    for d in (a, b):
        for k in WALL:
            d.pop(k)
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def test_a_tilted_object_spec_is_accepted_and_a_bad_one_is_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    data = _run(["p2gi", "evaluate", "--object", "cylinder:d=30,h=100,tilt=10", "--posture", "precision",
                 "--trials", "1", "--json"], capsys)
    assert data["object"] == "cylinder:d=30,h=100,tilt=10"
    assert main(["p2gi", "evaluate", "--object", "cylinder:d=30,tilt=80", "--trials", "1", "--json"]) == 2
    assert "tilt" in capsys.readouterr().err
