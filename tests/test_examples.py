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


def test_cursor_grasp_selects_with_one_emg_site_and_grasps() -> None:
    out = subprocess.run([sys.executable, str(EXAMPLES / "cursor_grasp.py"), "--seed", "1"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["confirmed"] and result["grip"]
    assert [i["action"] for i in result["inputs"]][-1] == "execute"
    assert min(result["final_closure"][:5]) > 0.5  # the confirmed grip closed the hand
