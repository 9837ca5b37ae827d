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


def test_p2gi_session_reaches_and_closes_on_fakes() -> None:
    out = subprocess.run([sys.executable, str(EXAMPLES / "p2gi_session.py"), "--object", "MC", "--posture", "power"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["phase"] == 1.0 and result["object_points"] > 10
    assert sum(result["decisions_while_moving"].values()) > 0
