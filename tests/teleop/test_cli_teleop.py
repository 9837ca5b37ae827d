"""The teleop commands: one JSON object, the keys the issue names, and the demo's safety figures."""

from __future__ import annotations

import json

import pytest

from handctl.cli import main

TARGETS = ("x", "y", "z", "alpha", "beta", "gamma", "force")
pytest.importorskip("sklearn")


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:
    assert main(list(argv)) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1  # exactly one JSON object
    return json.loads(out)


def test_demo_is_safe_and_grasps(capsys: pytest.CaptureFixture[str]) -> None:
    r = _json(capsys, "demo", "teleop", "--seed", "1", "--json")
    assert r["wall_violations"] == 0
    assert r["peak_speed_m_s"] <= 0.25 + 1e-9 and r["peak_rate_rad_s"] <= 0.3 + 1e-9
    assert r["arm_peak_speed_m_s"] <= 0.25 + 1e-6  # the arm follows without exceeding the set-point speed
    assert r["grasps"] >= 1 and r["releases"] >= 1
    assert [e["event"] for e in r["events"]][:2] == ["grasp", "release"]
    assert r["subject_mode"] == "closed_loop" and r["feedback"]["delay_s"] == 0.2
    # placed means: the hand closed within 6 cm of the ball and let it fall within 6 cm of the spot
    if r["ball_placed"]:
        assert r["placement_error_m"] <= 0.06 and r["time_to_place_s"] <= r["duration_s"]


@pytest.mark.slow
def test_demo_json_is_the_same_bytes_per_seed(capsys: pytest.CaptureFixture[str]) -> None:
    outs = []
    for _ in range(2):
        assert main(["demo", "teleop", "--seed", "2", "--hand", "allegro", "--json"]) == 0
        outs.append(capsys.readouterr().out)
    assert outs[0] == outs[1]
    assert json.loads(outs[0])["hand"] == "sim://hand/allegro"


def test_evaluate_reports_table_i_next_to_ours(capsys: pytest.CaptureFixture[str]) -> None:
    r = _json(capsys, "teleop", "evaluate", "--subjects", "1", "--models", "1", "--grid", "quick",
              "--session-s", "60", "--no-holdout", "--seed", "0", "--json")
    for m in ("NTA", "TA"):
        for t in TARGETS:
            assert 0.0 < r["nmse"][m][t] < 2.0
            assert "mean" in r["paper_table_i"][m][t]
    assert r["paper_table_i"]["NTA"]["x"]["mean"] == 0.1101 and r["paper_table_i"]["TA"]["force"]["mean"] == 0.0223
    assert isinstance(r["ta_lt_nta_reproduced"], bool) and r["paper_ta_better_targets"] == 7
    for m in ("NTA", "TA"):  # the shared task-oriented test: a score per target, and a verdict on it
        assert all(0.0 < r["nmse_task"][m][t] < 5.0 for t in TARGETS)
    assert r["ta_better_task_targets"] == sum(r["ta_better_task"].values())


@pytest.mark.slow
def test_bench_compares_numpy_with_scikit_learn(capsys: pytest.CaptureFixture[str]) -> None:
    r = _json(capsys, "bench", "teleop", "--steps", "20", "--repeats", "1", "--json")
    assert r["max_abs_difference"] < 1e-9
    for key in ("predict_ms_per_step_numpy", "predict_ms_per_step_sklearn", "sklearn_over_numpy",
                "interpolator_steps_per_s", "interpolator_realtime_factor"):
        assert r[key] > 0


@pytest.mark.slow
def test_train_writes_a_loadable_model(capsys: pytest.CaptureFixture[str], tmp_path: object) -> None:
    from pathlib import Path

    from handctl.teleop import TeleopModel

    stem = Path(str(tmp_path)) / "subject0"
    r = _json(capsys, "teleop", "train", "--out", str(stem), "--grid", "quick", "--json")
    model = TeleopModel.load(r["json"])
    assert model.targets_ == list(TARGETS) and len(model.features_) == 9
