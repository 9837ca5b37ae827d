"""The examples run as written against the fakes."""

import json
import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_custom_controller_runs_on_fakes_and_grasps() -> None:
    out = subprocess.run([sys.executable, str(EXAMPLES / "custom_controller.py"), "--seconds", "6", "--seed", "1"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert [e["event"] for e in result["events"]][:2] == ["close", "hold"]
    assert max(result["final_closure"][:5]) > 0.3  # the fingers closed on the contraction
    assert max(result["released_closure"]) < 0.05  # and the release at the end really opened them


def test_teleop_session_runs_on_fakes_grasps_and_keeps_the_limits() -> None:
    out = subprocess.run([sys.executable, str(EXAMPLES / "teleop_session.py"), "--seconds", "12", "--seed", "1"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert [e["event"] for e in result["events"]][:2] == ["grasp", "release"]  # the ball is picked up, then let go
    assert result["peak_speed_m_s"] <= 0.25 + 1e-9 and result["wall_violations"] == 0
