"""The examples run as written on every ``sim://`` backend of the interfaces they claim.

A velocity-mode controller written on ``sim://hand`` must run unchanged on ``sim://robolimb``
(the real Robo-Limb driver on its firmware emulator): before the Hand fault contract,
``custom_controller.py --hand sim://robolimb`` died with SafetyFaultError on seeds 0-3,
because it read the stall from the status byte (the fake kept STALLED_CLOSED, the driver
reports it for one frame) and drove the stalled digit again.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: the sim:// Hand URLs in DIGIT_VELOCITY mode (the examples drive digits with move_digit)
VELOCITY_HANDS = ["sim://hand", "sim://robolimb"]


def _run(script: str, *args: str, timeout: float = 180) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(EXAMPLES / script), *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("hand,seed", [("sim://hand", 1), ("sim://robolimb", 0), ("sim://robolimb", 1),
                                       *(pytest.param(h, s, marks=pytest.mark.slow) for h in VELOCITY_HANDS for s in (2, 3)),
                                       pytest.param("sim://hand", 0, marks=pytest.mark.slow)])
def test_custom_controller_grasps_and_releases_on_every_velocity_hand(hand: str, seed: int) -> None:
    out = _run("custom_controller.py", "--hand", hand, "--seconds", "6", "--seed", str(seed))
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert [e["event"] for e in result["events"]][:2] == ["close", "hold"]
    assert max(result["final_closure"][:5]) > 0.3  # the fingers closed on the contraction
    assert max(result["released_closure"]) < 0.05  # and the release at the end really opened them


@pytest.mark.parametrize("hand", VELOCITY_HANDS)
def test_qr_preshape_session_runs_on_every_velocity_hand(hand: str) -> None:
    out = _run("qr_preshape_session.py", "--hand", hand, "--seconds", "6")
    assert out.returncode == 0, out.stderr
    events = [e["event"] for e in json.loads(out.stdout[: out.stdout.rindex("}") + 1])["events"]]
    assert "recognised" in events and "preshaped" in events and "failed" not in events


@pytest.mark.parametrize("fsr,glove", [
    ("sim://fsr", "sim://hand/glove"),
    ("sim://fsr", "sim://semglove"),
    pytest.param("sim://fsrband", "sim://hand/glove", marks=pytest.mark.slow),  # ~45 s: calibration over the bridge
    pytest.param("sim://fsrband", "sim://semglove", marks=pytest.mark.slow),
])
def test_fmg_glove_session_runs_on_every_sim_fsr_and_glove(fsr: str, glove: str) -> None:
    out = _run("fmg_glove_session.py", "--fsr", fsr, "--glove", glove, "--duration", "3", timeout=300)
    assert out.returncode == 0, out.stderr
    assert "peak assistance level" in out.stdout


@pytest.mark.parametrize("hand", VELOCITY_HANDS)
def test_cursor_grasp_selects_with_one_emg_site_and_grasps(hand: str) -> None:
    out = subprocess.run([sys.executable, str(EXAMPLES / "cursor_grasp.py"), "--seed", "1", "--hand", hand],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["confirmed"] and result["grip"]
    assert [i["action"] for i in result["inputs"]][-1] == "execute"
    assert min(result["final_closure"][:5]) > 0.5  # the confirmed grip closed the hand


def test_p2gi_session_reaches_and_closes_on_fakes() -> None:
    out = subprocess.run([sys.executable, str(EXAMPLES / "p2gi_session.py"), "--object", "MC", "--posture", "power"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["phase"] == 1.0 and result["object_points"] > 10
    assert sum(result["decisions_while_moving"].values()) > 0


def test_teleop_session_runs_on_fakes_grasps_and_keeps_the_limits() -> None:
    out = subprocess.run([sys.executable, str(EXAMPLES / "teleop_session.py"), "--seconds", "12", "--seed", "1"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert [e["event"] for e in result["events"]][:2] == ["grasp", "release"]  # the ball is picked up, then let go
    assert result["peak_speed_m_s"] <= 0.25 + 1e-9 and result["wall_violations"] == 0
