"""The plot and bench commands of the scene."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from handctl.cli import main


def test_plot_scene_writes_a_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / "scene.png"
    assert main(["plot", "scene", "--object", "cylinder:d=50,h=120", "--posture", "power", "--seed", "1",
                 "--out", str(out), "--json"]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    report = json.loads(capsys.readouterr().out)
    assert len(report["contacts"]) >= 2


def test_bench_proximity_prints_its_figures(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "proximity", "--frames", "30", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["raycast_frames_per_s"] > 0 and r["fk_frames_per_s"] > 0 and r["sensors"] == 16
    # the driver's bus cost sits beside the scene's figures: continuous beats single shot
    assert 0 < r["wire_us_per_frame"] < r["wire_us_per_frame_single_shot"]
    assert 0 < r["transactions_per_frame"] < r["transactions_per_frame_single_shot"]


def test_bad_object_spec_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plot", "scene", "--object", "cone:d=5", "--out", str(tmp_path / "x.png")]) == 2
    assert "unknown object" in capsys.readouterr().err
