"""The whole session on fakes, the demo / evaluate / bench commands and the example."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import handctl
from handctl.cli import main
from handctl.cli.bench_fmg import run_bench
from handctl.cli.experiments.fmg_trials import run_trial
from handctl.errors import ConfigError
from handctl.fmg import FMGCalibration, FMGSession
from handctl.fmg.session import RULE_SETS
from handctl.sim import SimWorld

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("rules", ["paper", "improved"])
def test_live_decisions_equal_offline_classification_of_the_logged_slopes(tmp_path: Path, rules: str) -> None:
    trial = run_trial(5, 0, "placement", repetitions=2, params=RULE_SETS[rules])
    live = np.asarray(trial.log.label)
    assert np.array_equal(live, trial.session.classifier.predict(np.asarray(trial.log.slope)))
    assert set(live.tolist()) == {0, 1, 2, 3}  # every motion was seen at least once
    cal = trial.session.calibration
    assert cal is not None and cal.xi_max is not None
    back = FMGCalibration.load(cal.save(tmp_path / "cal.json"))
    assert back.xi_max == cal.xi_max and back.classifier == cal.classifier
    assert all(r.reached for r in back.results.values())
    assert back.rest_posture == RULE_SETS[rules]["rest_posture"] == trial.session.rest_posture


def test_the_rest_cue_follows_the_rest_posture() -> None:
    from handctl.fmg import CueTiming, calibration_cues

    assert calibration_cues(CueTiming())[-1][:2] == ("rest", "rest")  # the paper's: relaxed on the table
    assert calibration_cues(CueTiming(), "lifted")[-1][:2] == ("rest", "rest_lifted")
    with pytest.raises(ConfigError, match="rest_posture"):
        calibration_cues(CueTiming(), "standing")  # type: ignore[arg-type]


def test_run_before_calibrate_is_refused() -> None:
    with handctl.open_fsr("sim://fsr", world=SimWorld(seed=0)) as fsr, pytest.raises(ConfigError, match="calibrate"):
        FMGSession(fsr).run(1.0)


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "handctl", *args], capture_output=True, text=True, timeout=300)


def test_demo_is_byte_identical_for_a_seed_and_assists_the_grasps() -> None:
    from handctl.cli.demo_fmg import run_demo

    a, b = run("demo", "fmg", "--seed", "2", "--json"), run("demo", "fmg", "--seed", "2", "--json")
    assert a.returncode == b.returncode == 0, a.stderr
    assert a.stdout == b.stdout and a.stdout.count("\n") == 1
    r = json.loads(a.stdout)
    other = run_demo(3, duration_s=5.0)
    assert other["calibration"] != r["calibration"]  # another seed, another subject
    assert r["identification"]["accuracy"] > 0.9
    assert "one-vs-rest" in r["identification"]["metric_definitions"]["accuracy"]
    assert 0 < r["identification"]["overall_accuracy"] <= r["identification"]["accuracy"]
    assert r["assistance"]["episodes"] >= 4  # six payload grasps in the script
    assert 0 < r["assistance"]["peak_level"] <= 1.0


def test_evaluate_prints_the_contract_keys(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["fmg", "evaluate", "--subjects", "1", "--repetitions", "1", "--placement-repetitions", "1", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    ident = r["identification"]
    assert 0 < ident["accuracy"] <= 1
    for c in ("rest", "open", "close", "grasp"):
        assert set(ident["per_class"][c]) >= {"precision", "recall", "f1", "accuracy"}
    assert all(0 < r["placement"][p]["accuracy"] <= 1 for p in "ABC")
    a = r["assistance"]
    assert a["force_rises_with_payload"] and a["grasps_detected"] > 0
    assert r["aggregation"]["chosen"] == "mean" and set(r["aggregation"]["comparison"]) == {"all", "any", "majority", "mean"}
    assert len(ident["per_subject"]) == 1
    # 'accuracy' is the paper's mean of one-vs-rest accuracies; the plain one sits next to it
    assert "one-vs-rest" in r["metric_definitions"]["accuracy"] and "multi-class" in r["metric_definitions"]["overall_accuracy"]
    assert 0 < ident["overall_accuracy"] <= ident["accuracy"]
    assert all(0 < v["overall_accuracy"] <= v["accuracy"] for v in r["aggregation"]["comparison"].values())
    # both rule sets side by side, every change measured on its own, recall per class
    assert r["rules"] == "improved" and set(r["rules_comparison"]) == {"paper", "improved"}
    assert r["rules_comparison"]["improved"]["params"]["rest_posture"] == "lifted"
    names = [a["name"] for a in r["ablation"]]
    assert names[0] == "paper" and "improved" in names and len(names) == len(set(names))
    assert all(set(a["recall"]) == {"rest", "open", "close", "grasp"} for a in r["ablation"])
    paper = next(a for a in r["ablation"] if a["name"] == "paper")
    assert paper["accuracy"] == r["rules_comparison"]["paper"]["accuracy"]
    # identification alone gives the same figures, bit for bit
    assert main(["fmg", "evaluate", "--subjects", "1", "--repetitions", "1", "--placement-repetitions", "1", "--json",
                 "--skip", "placement", "--skip", "assistance"]) == 0
    alone = json.loads(capsys.readouterr().out)
    assert alone["placement"] is None and alone["assistance"] is None and alone["skipped"] == ["assistance", "placement"]
    for key in ("identification", "rules_comparison", "ablation", "aggregation", "calibration"):
        assert json.dumps(alone[key], sort_keys=True) == json.dumps(r[key], sort_keys=True)  # NaN-safe


def test_bench_checks_identity_and_counts_windows() -> None:
    r = run_bench(0, seconds=5.0, repeats=1)
    assert r["identical_to_batch"] and r["windows"] == (5000 - 150) // 100 + 1
    assert r["windows_per_s"] > 0 and r["baseline_batch_windows_per_s"] > 0 and r["batch_vs_baseline"] > 0
    assert r["timer"] == "process_time" and r["baseline_streaming_windows_per_s"] > 0


def test_example_runs_on_fakes() -> None:
    out = subprocess.run([sys.executable, str(ROOT / "examples" / "fmg_glove_session.py"), "--seed", "1"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "SBw: Vin" in out.stdout and "grasp" in out.stdout and "peak assistance level" in out.stdout


class _Unplugging:
    """An FSRBand that stops delivering frames after ``fail_s`` of device time (a cable pulled)."""

    def __init__(self, fsr: handctl.FSRBand, fail_s: float) -> None:
        self._fsr, self._fail_s = fsr, fail_s

    def __getattr__(self, name: str) -> object:
        return getattr(self._fsr, name)

    def read(self, timeout: float | None = None) -> handctl.FSRFrame:
        from handctl.errors import DeviceTimeoutError

        frame = self._fsr.read(timeout)
        if frame.timestamp >= self._fail_s:
            raise DeviceTimeoutError("bands unplugged")
        return frame


def test_a_band_lost_mid_grasp_stops_the_glove_before_the_error_propagates() -> None:
    from handctl.errors import DeviceTimeoutError
    from handctl.fmg import CueTiming, calibration_cues
    from handctl.sim.forearm import OBJECTS, Forearm, ForearmSubject, TaskScript, attach

    world, subject = SimWorld(seed=3), ForearmSubject()
    script = TaskScript()
    for _, posture, d in calibration_cues(CueTiming()):
        script.cue(posture, d, subject, tone=1.0 if posture == "rest" else 1.4)
    script.cue("open", 1.5, subject)
    start = script.end_s
    obj = OBJECTS["3.4kg"]
    script.hold(1.0).move(obj.closure, 0.5).grasp(obj, subject.grip_effort(obj.mass_kg), 0.6).hold(5.0)
    attach(world, Forearm(subject, script, world.rng("donning")))
    fsr = handctl.open_fsr("sim://fsr", world=world)
    glove = handctl.open_hand("sim://hand/glove", world=world)
    session = FMGSession(_Unplugging(fsr, start + 3.5), glove)  # type: ignore[arg-type]
    session.calibrate()
    glove.enable()
    levels: list[float] = []
    with pytest.raises(DeviceTimeoutError, match="unplugged"):
        session.run(10.0, on_window=lambda t, label: levels.append(float(glove.read().assist_level or 0.0)))
    assert levels[-1] > 0.2  # the grasp was being assisted when the band went away
    world.advance(0.4)  # before the glove's own 0.5 s watchdog could act
    assert glove.read().assist_level < 0.1 * levels[-1]


def test_a_glove_unplugged_while_classifying_stops_the_session() -> None:
    # the real driver on its emulated bridge: a heartbeat into a lost port must not pass
    from handctl.drivers.semglove.driver import SEMGloveSerial
    from handctl.errors import DeviceError
    from handctl.fmg import CueTiming, calibration_cues
    from handctl.sim.forearm import Forearm, ForearmSubject, TaskScript, attach
    from handctl.sim.semglove.emulator import make_semglove_port

    world, subject = SimWorld(seed=4), ForearmSubject()
    script = TaskScript()
    for _, posture, d in calibration_cues(CueTiming()):
        script.cue(posture, d, subject, tone=1.0 if posture == "rest" else 1.4)
    script.cue("open", 1.5, subject).hold(10.0)
    start = script.end_s - 10.0
    attach(world, Forearm(subject, script, world.rng("donning")))
    fsr = handctl.open_fsr("sim://fsr", world=world)
    port = make_semglove_port(world, seed=4)
    glove = SEMGloveSerial(port=port, clock=world.clock)
    glove.open()
    session = FMGSession(fsr, glove)
    session.calibrate()
    glove.enable()
    windows: list[float] = []

    def on_window(t: float, label: int) -> None:
        windows.append(t)
        if t >= start + 1.0 and port.plugged:
            port.unplug()
            glove.read()  # a display loop reading the state: the driver sees the port lost first

    with pytest.raises(DeviceError):
        session.run(8.0, on_window=on_window)
    assert windows[-1] < start + 1.5  # it stopped at once, not after the whole run
    glove.close()
    fsr.close()


class _FaultOnce:
    """A hand whose 5th state reports a watchdog fault (as a tripped bridge would)."""

    def __init__(self, hand: handctl.Hand) -> None:
        self._hand, self._reads = hand, 0

    def __getattr__(self, name: str) -> object:
        return getattr(self._hand, name)

    def read(self, timeout: float | None = None) -> handctl.HandState:
        import dataclasses

        from handctl.types import FaultKind, HandFault

        state = self._hand.read(timeout)
        self._reads += 1
        if self._reads == 5:
            state = dataclasses.replace(state, faults=(HandFault(FaultKind.WATCHDOG, state.timestamp, None, "tripped"),))
        return state


def test_the_session_log_keeps_every_fault_the_glove_reported() -> None:
    from handctl.types import FaultKind

    world = SimWorld(seed=6)
    fsr = handctl.open_fsr("sim://fsr", world=world)
    glove = handctl.open_hand("sim://hand/glove", world=world)
    session = FMGSession(fsr, _FaultOnce(glove))  # type: ignore[arg-type]
    session.calibrate()
    glove.enable()
    log = session.run(2.0)
    assert [f.kind for f in log.faults] == [FaultKind.WATCHDOG]
    glove.close()
    fsr.close()


def test_a_run_whose_glove_was_disabled_meanwhile_still_returns_its_log() -> None:
    from handctl.fmg import CueTiming, calibration_cues
    from handctl.sim.forearm import Forearm, ForearmSubject, TaskScript, attach

    world, subject = SimWorld(seed=8), ForearmSubject()
    script = TaskScript()
    for _, posture, d in calibration_cues(CueTiming()):
        script.cue(posture, d, subject, tone=1.0 if posture == "rest" else 1.4)
    script.cue("open", 1.5, subject).hold(5.0)
    attach(world, Forearm(subject, script, world.rng("donning")))
    fsr = handctl.open_fsr("sim://fsr", world=world)
    glove = handctl.open_hand("sim://hand/glove", world=world)
    session = FMGSession(fsr, glove)
    session.calibrate()
    glove.enable()
    # e.g. a bridge that rebooted: the hand is disabled under the session's feet
    log = session.run(2.0, on_window=lambda t, label: glove.disable())
    assert len(log.t) > 10 and not glove.is_enabled
    glove.close()
    fsr.close()
